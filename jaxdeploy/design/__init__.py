"""Inverse design and sensitivity studies (see each module's docstring).

* :mod:`~jaxdeploy.design.params`: design parameters, bounds by transforms, freezing;
* :mod:`~jaxdeploy.design.objectives`: outline distances and composable weighted terms;
* :mod:`~jaxdeploy.design.problem`: evaluators (physics) and the design problem;
* :mod:`~jaxdeploy.design.optimize`: Adam / L-BFGS loops, history, checkpoints;
* :mod:`~jaxdeploy.design.result`: results as JSON;
* :mod:`~jaxdeploy.design.sensitivity`, :mod:`~jaxdeploy.design.sweeps`: Jacobians and sweeps;
* :mod:`~jaxdeploy.design.spec`: design spec files (JSON) parsed once into the objects of
  :mod:`~jaxdeploy.design.spec_model` -> problems; :mod:`~jaxdeploy.design.spec_run`: ``run_spec``;
  :mod:`~jaxdeploy.design.wing`: the main job; :mod:`~jaxdeploy.design.targets`:
  target outlines from CSV / SVG; :mod:`~jaxdeploy.design.chain`: shell ratio -> P_p -> pressure -> shape;
  :mod:`~jaxdeploy.design.starts`: Latin-hypercube starts.
"""

from jaxdeploy.design.objectives import (Margin, Objective, OutlineTerm, OutputValue, PointTargets, RangePenalty, Smoothness, TargetValue, Term,
                         chamfer, check_target, curve_distance, outline_span, resample_polyline,
                         rms_outline_distance)
from jaxdeploy.design.optimize import Optimizer, compiled_steps, load_checkpoint, optimize
from jaxdeploy.design.params import DesignSpace, Param, apply_to_scene, length_params, pressure_params
from jaxdeploy.design.problem import AbstractEvaluator, BulgeEvaluator, FunctionEvaluator, Problem, evaluator_record
from jaxdeploy.design.result import DesignResult
from jaxdeploy.design.chain import ChainEvaluator
from jaxdeploy.design.spec import SPEC_KEYS, DesignSpec, load_spec, parse_spec
from jaxdeploy.design.spec_model import (CheckpointSettings, EvaluatorSpec, ObjectiveSpec, OptimizerSettings,
                                         OutlineObjective)
from jaxdeploy.design.spec_run import run_spec
from jaxdeploy.design.starts import latin_hypercube, multistart, screen_starts
from jaxdeploy.design.targets import load_csv, load_svg, load_target

__all__ = ["Margin", "Objective", "OutlineTerm", "PointTargets", "RangePenalty", "Smoothness",
           "TargetValue", "Term", "chamfer", "check_target", "curve_distance", "outline_span",
           "resample_polyline", "rms_outline_distance", "Optimizer", "compiled_steps", "load_checkpoint",
           "optimize", "DesignSpace", "Param", "apply_to_scene", "length_params", "pressure_params",
           "AbstractEvaluator", "BulgeEvaluator", "FunctionEvaluator", "Problem", "evaluator_record", "DesignResult",
           "ChainEvaluator", "OutputValue", "SPEC_KEYS", "CheckpointSettings", "EvaluatorSpec", "ObjectiveSpec",
           "OptimizerSettings", "OutlineObjective", "DesignSpec", "load_spec", "parse_spec", "run_spec", "latin_hypercube",
           "multistart", "screen_starts", "load_csv", "load_svg", "load_target"]
