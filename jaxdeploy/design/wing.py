"""The wing network: outline matching (the README's main job) and its sensitivity study.

Scene (an adapter in this module: ``jaxdeploy.scenes`` has no wing builder yet). A wing-like
vein network deployed in a vertical plane (x: span, y: up) and loaded by its own weight:

* a leading-edge spar of three elements ``le1, le2, le3`` (supply ``spar``), clamped at the
  root (origin, tangent angle ``0.12`` rad), rigidly joined end to end with layout angles
  ``0.12, 0.05, -0.10`` rad (the rigid joints keep these offsets);
* three veins ``v1, v2, v3`` (supply ``veins``) rigidly attached at the spar's joints and at
  its tip, swept back at ``-1.0, -0.8, -0.5`` rad, free at the trailing edge;
* stiffness ``B_eq(P) = 2e-4 N m^2 + 1e-8 m^3 * P`` (a linear three-point-bending law of the
  paper's form) and weight ``0.02 N/m`` for every element.

The outline is the connected path root -> ``le1`` -> out and back along ``v1`` -> ``le2`` ->
``v2`` ... -> tip -> out and back along ``v3`` (every segment genuine, so the curve-to-curve
distance needs no correspondences and no masking).

Target (documented choice): the outline of this network at the "true" design
:data:`TRUE_DESIGN` (lengths in m, pressures in Pa), computed by this model with
:data:`N_SEGMENTS` segments per element and embedded below as :data:`WING_TARGET` (nothing
perturbed; ``tests/test_design_wing.py`` regenerates it). The deliberately wrong start
:data:`WRONG_START` changes every length by 20-30 % and both pressures by a factor 2.
"""

from __future__ import annotations

import math
import time

import equinox as eqx
import numpy as np

from .objectives import Objective, OutlineTerm, rms_outline_distance
from .optimize import optimize
from .params import DesignSpace, Param
from .problem import Problem

__all__ = ["wing_scene", "wing_problem", "wing_design", "wing_sensitivity", "TRUE_DESIGN", "WRONG_START",
           "WING_TARGET", "N_SEGMENTS", "OUTLINE", "ELEMENTS", "generate_target"]

ELEMENTS = ("le1", "le2", "le3", "v1", "v2", "v3")
OUTLINE = ("le1", "v1", "-v1", "le2", "v2", "-v2", "le3", "v3", "-v3")
N_SEGMENTS = 8
WEIGHT = 0.02  # N/m
_ANGLES = {"le1": 0.12, "le2": 0.05, "le3": -0.10, "v1": -1.0, "v2": -0.8, "v3": -0.5}

TRUE_DESIGN = {
    "length/le1": 0.20, "length/le2": 0.18, "length/le3": 0.14,
    "length/v1": 0.18, "length/v2": 0.15, "length/v3": 0.10,
    "pressure/spar": 1.2e5, "pressure/veins": 0.6e5,
}
WRONG_START = {
    "length/le1": 0.26, "length/le2": 0.14, "length/le3": 0.18,
    "length/v1": 0.13, "length/v2": 0.19, "length/v3": 0.13,
    "pressure/spar": 0.6e5, "pressure/veins": 1.2e5,
}
LENGTH_BOUNDS = (0.03, 0.5)
PRESSURE_BOUNDS = (1e4, 1e6)


def wing_scene(design: dict | None = None):
    """The wing network (see the module docstring) at ``design`` (keys as :data:`TRUE_DESIGN`;
    default the true design). The layout places each element from its parent's end."""
    from jaxdeploy.scene import Element, Joint, Scene, Supply, Support
    from jaxdeploy.stiffness import LinearStiffness

    d = dict(TRUE_DESIGN)
    if design:
        unknown = sorted(set(design) - set(TRUE_DESIGN))
        if unknown:
            raise ValueError(f"wing design has unknown keys {unknown}; keys are {sorted(TRUE_DESIGN)}")
        d.update({k: float(v) for k, v in design.items()})
    law = LinearStiffness(2e-4, 1e-8)
    L = {e: d[f"length/{e}"] for e in ELEMENTS}
    starts, p = {}, np.zeros(2)
    joints_at = []
    for e in ("le1", "le2", "le3"):
        starts[e] = p.copy()
        p = p + L[e] * np.array([math.cos(_ANGLES[e]), math.sin(_ANGLES[e])])
        joints_at.append(p.copy())
    for v, j in zip(("v1", "v2", "v3"), joints_at):
        starts[v] = j
    els = [Element(e, L[e], "spar" if e.startswith("le") else "veins", law, start=tuple(starts[e]),
                   angle=_ANGLES[e], weight=WEIGHT) for e in ELEMENTS]
    joints = [Joint("J1", "rigid", [("le1", 1.0), ("le2", 0.0), ("v1", 0.0)]),
              Joint("J2", "rigid", [("le2", 1.0), ("le3", 0.0), ("v2", 0.0)]),
              Joint("tip", "rigid", [("le3", 1.0), ("v3", 0.0)])]
    return Scene(elements=els, supplies=[Supply("spar", d["pressure/spar"]), Supply("veins", d["pressure/veins"])],
                 joints=joints, supports=[Support("root", "clamped", "le1", 0.0, (0.0, 0.0), _ANGLES["le1"])])


def _space(start):
    params = [Param(k, start[k], *(LENGTH_BOUNDS if k.startswith("length") else PRESSURE_BOUNDS))
              for k in TRUE_DESIGN]
    return DesignSpace(tuple(params))


def _evaluator(scene, n_segments=N_SEGMENTS, **kw):
    from jaxdeploy.rods import assemble

    from .scene_eval import SceneEvaluator

    return SceneEvaluator(assemble(scene, n_segments), outline=OUTLINE,
                          points=(("tip", "le3", 1.0), ("v1_end", "v1", 1.0), ("v2_end", "v2", 1.0),
                                  ("v3_end", "v3", 1.0)), **kw)


def generate_target(design=None, n_segments=N_SEGMENTS):
    """Outline (M, 2) of the wing at ``design`` (default :data:`TRUE_DESIGN`) by this model."""
    import jax.numpy as jnp

    from jaxdeploy.rods import assemble, initial_guess
    from jaxdeploy.solve import solve

    sc = wing_scene(design)
    model = assemble(sc, n_segments)
    eq = solve(model, initial_guess(model), stability=False)
    if not bool(eq.converged):
        raise ValueError("the wing equilibrium at the given design did not converge")
    ev = _evaluator(sc, n_segments)
    return np.asarray(ev._outputs(model, eq.y, eq.nodes)["outline"]), eq


def wing_problem(target=None, start=None, smoothing=1e-3):
    """The outline-matching problem: 8 parameters (6 lengths, 2 pressures) from ``start``
    (default :data:`WRONG_START`) to match ``target`` (default :data:`WING_TARGET`)."""
    start = dict(WRONG_START if start is None else start)
    target = WING_TARGET if target is None else target
    sc = wing_scene(start)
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
    """Jacobian of the tip position (and every vein end) w.r.t. the 6 lengths and 2 pressures.

    Returns ``(sensitivity, ranking)`` with ranking by ``|d tip / d ln x|`` (m per 100 %
    change of each parameter, first order): which lengths move the tip most."""
    import jax
    import jax.numpy as jnp

    from jaxdeploy.rods import initial_guess
    from jaxdeploy.solve import solve

    from .params import apply_to_scene
    from .sensitivity import jacobian, rank

    d = dict(TRUE_DESIGN if design is None else design)
    sc = wing_scene(d)
    ev = _evaluator(sc, n_segments)
    y0 = initial_guess(ev.model)
    y0 = solve(ev.model, y0, stability=False).y

    fn = WingOutputs(ev, y0)
    sens = jacobian(fn, {k: jnp.asarray(v) for k, v in d.items()})
    wing_sensitivity.last_fn = fn
    return sens, rank(sens, "tip")


class WingOutputs(eqx.Module):
    """``values -> {tip, v1_end, v2_end, v3_end, converged}`` (m), warm-started from ``y0``:
    an ``equinox.Module`` so that compiled Jacobians and sweeps are keyed by its structure."""

    ev: eqx.Module
    y0: object

    def __call__(self, values):
        import jax

        outs, _, diag = self.ev(values, (jax.lax.stop_gradient(self.y0),))
        pts = outs["points"]
        return {"tip": pts["tip"], "v1_end": pts["v1_end"], "v2_end": pts["v2_end"], "v3_end": pts["v3_end"],
                "converged": diag["converged"].astype(float)}


# Embedded target: generate_target() at TRUE_DESIGN with N_SEGMENTS = 8 (see the module doc).
WING_TARGET = np.array([
    [-0.000000000000, 0.000000000000],
    [0.024933127924, 0.001827329183],
    [0.049931274568, 0.001522921020],
    [0.074831514815, -0.000708230176],
    [0.099517508824, -0.004658128882],
    [0.123913020705, -0.010122467825],
    [0.147975365812, -0.016905059359],
    [0.171689212086, -0.024820455426],
    [0.195060971839, -0.033695186186],
    [0.195060971839, -0.033695186186],
    [0.196643382829, -0.056139472218],
    [0.198214927913, -0.078584521695],
    [0.199778508595, -0.101030127400],
    [0.201336567708, -0.123476117060],
    [0.202891096960, -0.145922351461],
    [0.204443641990, -0.168368723193],
    [0.205995305436, -0.190815155884],
    [0.207546748508, -0.213261603808],
    [0.207546748508, -0.213261603808],
    [0.205995305436, -0.190815155884],
    [0.204443641990, -0.168368723193],
    [0.202891096960, -0.145922351461],
    [0.201336567708, -0.123476117060],
    [0.199778508595, -0.101030127400],
    [0.198214927913, -0.078584521695],
    [0.196643382829, -0.056139472218],
    [0.195060971839, -0.033695186186],
    [0.195060971839, -0.033695186186],
    [0.215168114897, -0.043792354009],
    [0.234995692475, -0.054428009483],
    [0.254567334899, -0.065527595639],
    [0.273909440801, -0.077022504917],
    [0.293050237179, -0.088849588834],
    [0.312018997549, -0.100950668539],
    [0.330845394097, -0.113272064282],
    [0.349558962457, -0.125764156149],
    [0.349558962457, -0.125764156149],
    [0.351961932438, -0.144359538244],
    [0.354355354565, -0.162956151659],
    [0.356741771135, -0.181553665363],
    [0.359123327286, -0.200151802106],
    [0.361501774708, -0.218750336668],
    [0.363878474121, -0.237349094688],
    [0.366254396785, -0.255947951951],
    [0.368630125272, -0.274546834019],
    [0.368630125272, -0.274546834019],
    [0.366254396785, -0.255947951951],
    [0.363878474121, -0.237349094688],
    [0.361501774708, -0.218750336668],
    [0.359123327286, -0.200151802106],
    [0.356741771135, -0.181553665363],
    [0.354355354565, -0.162956151659],
    [0.351961932438, -0.144359538244],
    [0.349558962457, -0.125764156149],
    [0.349558962457, -0.125764156149],
    [0.362430503904, -0.137620522404],
    [0.375253403746, -0.149529478683],
    [0.388035640312, -0.161482069547],
    [0.400784585702, -0.173470163284],
    [0.413506989256, -0.185486420929],
    [0.426208964302, -0.197524270818],
    [0.438895977716, -0.209577888143],
    [0.451572841894, -0.221642179031],
    [0.451572841894, -0.221642179031],
    [0.456550795493, -0.233108214874],
    [0.461523297694, -0.244576615890],
    [0.466491795573, -0.256046752281],
    [0.471457513062, -0.267518092648],
    [0.476421451266, -0.278990203069],
    [0.481384388677, -0.290462746478],
    [0.486346881301, -0.301935482287],
    [0.491309262731, -0.313408266193],
    [0.491309262731, -0.313408266193],
    [0.486346881301, -0.301935482287],
    [0.481384388677, -0.290462746478],
    [0.476421451266, -0.278990203069],
    [0.471457513062, -0.267518092648],
    [0.466491795573, -0.256046752281],
    [0.461523297694, -0.244576615890],
    [0.456550795493, -0.233108214874],
    [0.451572841894, -0.221642179031],
])
