"""Design example: see :func:`jaxdeploy.apps.examples.design.run_wing` (also ``jaxdeploy design wing``).

Usage: ``python design_examples/design_wing.py [OUT_DIR]`` (default ``out/design``).
"""

import sys

import jax

jax.config.update("jax_enable_x64", True)

from jaxdeploy.jsonio import dump_json  # noqa: E402
from jaxdeploy.apps.examples.design import run_wing  # noqa: E402

if __name__ == "__main__":
    report, paths = run_wing(sys.argv[1] if len(sys.argv) > 1 else "out/design")
    print(dump_json({k: v for k, v in report.items() if k not in ("jacobian",)}))
    print(paths)
