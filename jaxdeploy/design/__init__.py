"""Inverse design and sensitivity studies (see each module's docstring).

* :mod:`~jaxdeploy.design.params`: design parameters, bounds by transforms, freezing;
* :mod:`~jaxdeploy.design.objectives`: outline distances and composable weighted terms;
* :mod:`~jaxdeploy.design.problem`: evaluators (physics) and the design problem;
* :mod:`~jaxdeploy.design.optimize`: Adam / L-BFGS loops, history, checkpoints;
* :mod:`~jaxdeploy.design.result`: results as JSON;
* :mod:`~jaxdeploy.design.sensitivity`, :mod:`~jaxdeploy.design.sweeps`: Jacobians and sweeps.
"""

from jaxdeploy.design.objectives import (Margin, Objective, OutlineTerm, PointTargets, RangePenalty, Smoothness, TargetValue, Term,
                         chamfer, check_target, curve_distance, outline_span, resample_polyline,
                         rms_outline_distance)
from jaxdeploy.design.optimize import Optimizer, load_checkpoint, optimize, trace_count
from jaxdeploy.design.params import DesignSpace, Param, apply_to_scene, length_params, pressure_params
from jaxdeploy.design.problem import AbstractEvaluator, BulgeEvaluator, FunctionEvaluator, Problem
from jaxdeploy.design.result import DesignResult
