"""The wing design example: a thin re-export of :mod:`jaxdeploy.design.wing`, where the wing's
problem, target, sensitivity study and the main job (:func:`~jaxdeploy.design.wing.wing_job`)
now live."""

from jaxdeploy.design import wing as _wing
from jaxdeploy.design.wing import *  # noqa: F401,F403

__all__ = list(_wing.__all__)
