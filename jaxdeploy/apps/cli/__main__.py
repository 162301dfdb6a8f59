"""``python -m jaxdeploy.apps.cli ...`` is the ``jaxdeploy`` command."""

import sys

from jaxdeploy.apps.cli import main

sys.exit(main())
