"""One command reproduces the paper: every figure the library can make, and a validation table.

``jaxdeploy reproduce --out DIR [--quick] [--only KEY ...]`` runs the sections of
:data:`~jaxdeploy.apps.reproduce.registry.SECTIONS` (one per figure family or closed-form check),
each writing its figures (PNG and SVG) with their data (CSV) into ``DIR``, and then
``DIR/report.md`` and a self-contained ``DIR/report.html``: the validation table (each claim of
the paper or classical closed form, its source, the model's value, the tolerance, the
verdict), the virtual experiment, the panels not yet available and why, the environment and
the time each section took. Python: :func:`~jaxdeploy.apps.reproduce.runner.reproduce`.
"""

from jaxdeploy.apps.reproduce.registry import SECTIONS, Section, select
from jaxdeploy.apps.reproduce.runner import reproduce

__all__ = ["SECTIONS", "Section", "reproduce", "select"]
