"""The wing design example: a thin re-export of :mod:`jaxdeploy.design.wing`, where the wing's
problem, target, sensitivity study and the main job (:func:`~jaxdeploy.design.wing.wing_job`)
now live."""

from jaxdeploy.design.wing import *  # noqa: F401,F403
from jaxdeploy.design.wing import __all__  # noqa: F401
