"""The wing network: outline matching (the README's main job) and its sensitivity study.

The main job, ``jaxdeploy design wing``, is :func:`wing_job`: the spec :data:`WING_SPEC`
(``design_examples/wing.json``, a template for one's own designs; :func:`wing_spec` builds the
same spec inline when the source tree is absent) run by :func:`jaxdeploy.design.spec_run.run_spec`
like any spec, checkpoints included, with the example's fields added to the report
(:func:`wing_report`). :func:`wing_problem` / :func:`wing_design` state the same problem in
Python.

Scene: :func:`jaxdeploy.rods.scenes.wing.wing_scene` (eight elements from a clamped root: spar
``s1, s2, s3``, veins ``v1, v2, v3``, trailing edge ``t1, t2``, two closed loops, rigid and
pinned joints, one supply ``P_<element>`` per element, ``B_eq = 1e-4 + 1e-8 P`` N m^2),
deployed in a vertical plane under its own weight :data:`WEIGHT` (N/m, along -y): the shape
depends on the lengths (geometry, loop closure) and on the pressures (sag through ``B_eq``).

Design: the 8 lengths ``length/<element>`` (m, bounds :data:`LENGTH_BOUNDS`) and the 8
pressures ``pressure/P_<element>`` (Pa, bounds :data:`PRESSURE_BOUNDS`), 16 parameters.

Outline: the wing's boundary as one connected path, root -> ``s1, s2, s3`` (leading edge) ->
``v3`` (tip) -> ``t2, t1`` reversed (trailing edge) -> ``v1`` reversed (inboard vein), see
:data:`OUTLINE`; every segment is genuine, so the curve-to-curve distance needs no
correspondences.

Target (documented choice): the outline of this model at the "true" design
:data:`TRUE_DESIGN` (the scene's default lengths; spar at 150 kPa, veins 100 kPa, trailing
edge 50 kPa) with :data:`N_SEGMENTS` segments per element, embedded below as
:data:`WING_TARGET` (nothing perturbed; ``tests/test_design_examples.py`` regenerates it).
The deliberately wrong start :data:`WRONG_START` changes every length by 10-20 % and sets
every pressure to 100 kPa.
"""

from __future__ import annotations

import os
import time

import equinox as eqx
import numpy as np

from jaxdeploy.design.objectives import Objective, OutlineTerm
from jaxdeploy.design.optimize import optimize
from jaxdeploy.design.params import DesignSpace, Param
from jaxdeploy.design.problem import Problem

__all__ = ["design_scene", "wing_problem", "wing_design", "wing_sensitivity", "TRUE_DESIGN", "WRONG_START",
           "WING_TARGET", "N_SEGMENTS", "OUTLINE", "generate_target", "WingOutputs", "wing_outputs", "WING_SPEC",
           "EXAMPLES_DIR", "GOAL_RMS_OVER_SPAN", "wing_spec", "wing_job", "wing_report", "tip_sweep"]

from jaxdeploy.rods.scenes.wing import WING_ELEMENTS  # noqa: E402

OUTLINE = ("s1", "s2", "s3", "v3", "-t2", "-t1", "-v1")
N_SEGMENTS = 8
WEIGHT = 0.01  # N/m
LENGTH_BOUNDS = (0.03, 0.5)
PRESSURE_BOUNDS = (1e4, 1e6)


def _true_design():
    from jaxdeploy.rods.scenes.wing import DEFAULT_WING_LENGTHS

    d = {f"length/{e}": float(L) for e, L in zip(WING_ELEMENTS, DEFAULT_WING_LENGTHS)}
    p = {"s": 1.5e5, "v": 1.0e5, "t": 0.5e5}
    d.update({f"pressure/P_{e}": p[e[0]] for e in WING_ELEMENTS})
    return d


TRUE_DESIGN = _true_design()
_SCALE = {"s1": 1.15, "s2": 0.85, "s3": 1.2, "v1": 0.85, "v2": 1.15, "v3": 0.85, "t1": 1.1, "t2": 0.9}
WRONG_START = {**{f"length/{e}": TRUE_DESIGN[f"length/{e}"] * _SCALE[e] for e in WING_ELEMENTS},
               **{f"pressure/P_{e}": 1.0e5 for e in WING_ELEMENTS}}


def design_scene(design: dict | None = None):
    """:func:`jaxdeploy.rods.scenes.wing.wing_scene` at ``design`` (keys as :data:`TRUE_DESIGN`;
    default the true design) with weight :data:`WEIGHT`."""
    from jaxdeploy.rods.scenes.wing import wing_scene as build

    d = dict(TRUE_DESIGN)
    if design:
        unknown = sorted(set(design) - set(TRUE_DESIGN))
        if unknown:
            raise ValueError(f"wing design has unknown keys {unknown}; keys are {sorted(TRUE_DESIGN)}")
        d.update({k: float(v) for k, v in design.items()})
    return build([d[f"length/{e}"] for e in WING_ELEMENTS], [d[f"pressure/P_{e}"] for e in WING_ELEMENTS], weight=WEIGHT)


def _space(start):
    params = [Param(k, start[k], *(LENGTH_BOUNDS if k.startswith("length") else PRESSURE_BOUNDS))
              for k in TRUE_DESIGN]
    return DesignSpace(tuple(params))


def _evaluator(scene, n_segments=N_SEGMENTS, **kw):
    from jaxdeploy.rods.planar.discrete import assemble

    from jaxdeploy.design.scene_eval import SceneEvaluator

    return SceneEvaluator(assemble(scene, n_segments), outline=OUTLINE,
                          points=(("tip", "s3", 1.0), ("T1", "v1", 1.0), ("T2", "v2", 1.0),
                                  ("T3", "v3", 1.0)), **kw)


def generate_target(design=None, n_segments=N_SEGMENTS):
    """Outline (M, 2) of the wing at ``design`` (default :data:`TRUE_DESIGN`) by this model."""

    from jaxdeploy.rods.planar.discrete import assemble, initial_guess
    from jaxdeploy.rods.planar.solve import solve

    sc = design_scene(design)
    model = assemble(sc, n_segments)
    eq = solve(model, initial_guess(model), stability=False)
    if not bool(eq.converged):
        raise ValueError("the wing equilibrium at the given design did not converge")
    ev = _evaluator(sc, n_segments)
    return np.asarray(ev._outputs(model, eq.y, eq.nodes)["outline"]), eq


def wing_problem(target=None, start=None, smoothing=0.0):
    """The outline-matching problem: 16 parameters (8 lengths, 8 pressures) from ``start``
    (default :data:`WRONG_START`) to match ``target`` (default :data:`WING_TARGET`)."""
    start = dict(WRONG_START if start is None else start)
    target = WING_TARGET if target is None else target
    sc = design_scene(start)
    obj = Objective({"outline": OutlineTerm(target, smoothing=smoothing)})
    return Problem(_space(start), _evaluator(sc), obj)


def wing_design(*, target=None, start=None, steps=200, rms_goal=0.01, progress=None, **kw):
    """Run the wing match; stops when the RMS outline distance is below ``rms_goal`` x span
    squared-wise (``J <= (rms_goal/2)^2``, a quarter of the goal), or after ``steps``.

    Report: ``rms_over_span`` (hard RMS outline distance over the span at the result),
    ``start_rms_over_span``, ``iterations``, ``seconds`` (wall, compilation included),
    the designs and the relative errors of the recovered parameters."""
    t0 = time.perf_counter()
    prob = wing_problem(target, start)
    term = prob.objective.terms[0]
    res = optimize(prob, method="lbfgs", steps=steps, target_loss=(0.25 * rms_goal) ** 2, progress=progress,
                   keep_outputs=True, **kw)
    seconds = time.perf_counter() - t0
    out = res.outputs["outline"]
    rms = float(term.rms(out))
    true = TRUE_DESIGN if target is None else None
    report = {
        "example": "wing", "span_m": term.span, "rms_over_span": rms, "rms_m": rms * term.span,
        "goal_rms_over_span": rms_goal, "meets_goal": rms < rms_goal,
        "iterations": res.iterations, "seconds_incl_compile": seconds, "status": res.status,
        "evaluations": int(sum(res.history["evaluations"])),
        "start": dict(WRONG_START if start is None else start), "result": res.values,
        "target": "embedded: outline of the wing model at TRUE_DESIGN (jaxdeploy.design.wing)",
    }
    if true is not None:
        report["true_design"] = dict(true)
        report["relative_parameter_error"] = {k: abs(res.values[k] / true[k] - 1.0) for k in true}
    res.report = report
    return res, report


def start_outline(start=None, n_segments=N_SEGMENTS):
    """Outline of the wing at the start design (for figures)."""
    return generate_target(dict(WRONG_START if start is None else start), n_segments)[0]


def wing_sensitivity(design=None, n_segments=N_SEGMENTS):
    """Jacobian of the tip position (and the trailing-edge joints) w.r.t. the 8 lengths and 8 pressures.

    Returns ``(sensitivity, ranking)`` with ranking by ``|d tip / d ln x|`` (m per 100 %
    change of each parameter, first order): which lengths move the tip most."""
    import jax.numpy as jnp

    from jaxdeploy.design.sensitivity import jacobian, rank

    d = dict(TRUE_DESIGN if design is None else design)
    fn = wing_outputs(d, n_segments)
    sens = jacobian(fn, {k: jnp.asarray(v) for k, v in d.items()})
    return sens, rank(sens, "tip")


def wing_outputs(design=None, n_segments=N_SEGMENTS):
    """The stable callable ``values -> {tip, T1, T2, T3, converged}`` (:class:`WingOutputs`)
    at ``design`` (default :data:`TRUE_DESIGN`), warm-started from its equilibrium: the same
    object for the sensitivity Jacobian and for sweeps, so compiled code is shared."""
    from jaxdeploy.rods.planar.discrete import initial_guess
    from jaxdeploy.rods.planar.solve import solve

    ev = _evaluator(design_scene(dict(TRUE_DESIGN if design is None else design)), n_segments)
    y0 = solve(ev.model, initial_guess(ev.model), stability=False).y
    return WingOutputs(ev, y0)


def tip_sweep(key, grid):
    """Tip position (m) over ``grid`` values of ``key`` (the other parameters at
    :data:`TRUE_DESIGN`) by :func:`jaxdeploy.design.sweeps.sweep`, with the same stable callable
    (:func:`wing_outputs`) as the sensitivity study."""
    import jax.numpy as jnp

    from jaxdeploy.design.sweeps import sweep

    fn = wing_outputs()
    out = sweep(fn, {k: jnp.asarray(v) for k, v in TRUE_DESIGN.items()}, {key: grid})
    return out["tip"]


class WingOutputs(eqx.Module):
    """``values -> {tip, T1, T2, T3, converged}`` (m), warm-started from ``y0``:
    an ``equinox.Module`` so that compiled Jacobians and sweeps are keyed by its structure."""

    ev: eqx.Module
    y0: object

    def __call__(self, values):
        import jax

        outs, _, diag = self.ev(values, (jax.lax.stop_gradient(self.y0),))
        pts = outs["points"]
        return {"tip": pts["tip"], "T1": pts["T1"], "T2": pts["T2"], "T3": pts["T3"],
                "converged": diag["converged"].astype(float)}


# -- the main job: the wing spec run like any spec --------------------------------------------
#: The shipped spec files (templates): ``design_examples/`` of the source tree.
EXAMPLES_DIR = os.path.normpath(os.path.join(os.path.dirname(__file__), "..", "..", "design_examples"))
WING_SPEC = os.path.join(EXAMPLES_DIR, "wing.json")
#: The wing's goal: RMS outline distance below 1 % of the target's span.
GOAL_RMS_OVER_SPAN = 0.01


def wing_spec(*, inline: bool = False):
    """The wing's :class:`~jaxdeploy.design.spec.DesignSpec`: :data:`WING_SPEC` when the source
    tree is there (and ``inline`` is False), else the same spec built here (scene at
    :data:`WRONG_START`, target :data:`WING_TARGET` inline, same bounds and optimiser)."""
    from jaxdeploy.design.spec import load_spec, parse_spec

    if not inline and os.path.exists(WING_SPEC):
        return load_spec(WING_SPEC)
    d = {"name": "wing", "scene": design_scene(WRONG_START).to_dict(), "n_segments": N_SEGMENTS,
         "parameters": [{"key": "length/*", "lower": LENGTH_BOUNDS[0], "upper": LENGTH_BOUNDS[1]},
                        {"key": "pressure/*", "initial": 1.0e5, "lower": PRESSURE_BOUNDS[0],
                         "upper": PRESSURE_BOUNDS[1]}],
         "objectives": [{"kind": "outline", "weight": 1.0, "elements": list(OUTLINE),
                         "target": {"points": WING_TARGET.tolist()}}],
         "optimizer": {"method": "lbfgs", "steps": 200, "target_loss": (0.25 * GOAL_RMS_OVER_SPAN) ** 2}}
    return parse_spec(d, ".")


def wing_report(rep: dict, spec_file=None) -> dict:
    """The example's fields added to a spec report ``rep`` (in place; returned): ``example``,
    ``goal_rms_over_span``, ``meets_goal``, ``spec``, ``start``, ``true_design`` and
    ``relative_parameter_error`` (|x / x_true - 1| per key)."""
    rep.update({"example": "wing", "goal_rms_over_span": GOAL_RMS_OVER_SPAN,
                "meets_goal": rep["rms_over_span"] < GOAL_RMS_OVER_SPAN, "spec": spec_file,
                "start": dict(WRONG_START), "true_design": dict(TRUE_DESIGN),
                "relative_parameter_error": {k: abs(rep["parameters"][k] / TRUE_DESIGN[k] - 1.0) for k in TRUE_DESIGN}})
    return rep


def wing_job(*, steps=None, progress=None, checkpoint=True, checkpoint_every=None, throw=False):
    """The main job: :func:`wing_spec` run by :func:`~jaxdeploy.design.spec_run.run_spec`
    (``steps`` default the spec's 200; ``checkpoint``: a ``.npz`` path, resumed when it exists,
    True: the spec's, none in the shipped one; False: none), report completed by
    :func:`wing_report` (``spec``: the file read, None for the inline spec). Returns
    ``(spec, result)``; writes no file but the checkpoint (figures and JSON:
    :func:`jaxdeploy.apps.design_files.write_spec_run`)."""
    from jaxdeploy.design.spec_run import run_spec

    from_file = os.path.exists(WING_SPEC)
    spec = wing_spec(inline=not from_file)
    res = run_spec(spec, steps=steps, progress=progress, checkpoint=checkpoint, checkpoint_every=checkpoint_every,
                   throw=throw)
    wing_report(res.report, WING_SPEC if from_file else None)
    return spec, res


# Embedded target: generate_target() at TRUE_DESIGN with N_SEGMENTS = 8 (see the module doc).
WING_TARGET = np.array([
    [0.000000000000, -0.000000000000],
    [0.021868134445, -0.000548015433],
    [0.043687233179, -0.002110883130],
    [0.065419312783, -0.004607348846],
    [0.087036319157, -0.007957074272],
    [0.108519003401, -0.012081380599],
    [0.129855828580, -0.016903777956],
    [0.151041929404, -0.022350314183],
    [0.172078138678, -0.028349774523],
    [0.172078138678, -0.028349774523],
    [0.192999819082, -0.034737177287],
    [0.213845156563, -0.041369486862],
    [0.234625410456, -0.048202983271],
    [0.255352531526, -0.055195985283],
    [0.276038880642, -0.062308691185],
    [0.296696983210, -0.069503023904],
    [0.317339314790, -0.076742483272],
    [0.337978113796, -0.083992007437],
    [0.337978113796, -0.083992007437],
    [0.358612494144, -0.091254098916],
    [0.379236222549, -0.098546386052],
    [0.399855389836, -0.105851559929],
    [0.420475665482, -0.113153604663],
    [0.441102263330, -0.120437771479],
    [0.461739916083, -0.127690558106],
    [0.482392857681, -0.134899693167],
    [0.503064812779, -0.142054125183],
    [0.503064812779, -0.142054125183],
    [0.498203116008, -0.156244400180],
    [0.493379573300, -0.170447689790],
    [0.488588331136, -0.184661907972],
    [0.483823670091, -0.198885058296],
    [0.479080004720, -0.213115224804],
    [0.474351883676, -0.227350563626],
    [0.469633990084, -0.241589295314],
    [0.464921142195, -0.255829697863],
    [0.464921142195, -0.255829697863],
    [0.452745829159, -0.252740306683],
    [0.440570863226, -0.249649547892],
    [0.428396492769, -0.246556444378],
    [0.416222867345, -0.243460409914],
    [0.404050037400, -0.240361249302],
    [0.391877953894, -0.237259158316],
    [0.379706467967, -0.234154723473],
    [0.367535330767, -0.231048921701],
    [0.367535330767, -0.231048921701],
    [0.347405215024, -0.227214822697],
    [0.327277022607, -0.223370639426],
    [0.307152142486, -0.219509153298],
    [0.287031425996, -0.215626030465],
    [0.266915176825, -0.211719830996],
    [0.246803138367, -0.207792009200],
    [0.226694482587, -0.203846906197],
    [0.206587804519, -0.199891735901],
    [0.206587804519, -0.199891735901],
    [0.202643754081, -0.178375228491],
    [0.198664960497, -0.156865118621],
    [0.194616346927, -0.135368040839],
    [0.190462531225, -0.113891042908],
    [0.186167849092, -0.092441769485],
    [0.181696373884, -0.071028653541],
    [0.177011935213, -0.049661116028],
    [0.172078138678, -0.028349774523],
])
