"""The small design examples beside the wing (:mod:`jaxdeploy.design.wing`), as problems and
runs that return results and write nothing (the apps layer's
:mod:`jaxdeploy.apps.examples.design` adds figures and files).

* :func:`demo_problem`: a two-element clamped beam with a tip load (lengths and pressures,
  every objective term): small and fast, the test bed of the gradient checks.
* :func:`loop_design`: pressure of the inner supply of the two-element loop
  (:func:`jaxdeploy.rods.scenes.loop.loop_scene`) for a target inner amplitude.
* :func:`shell_design`: one shell ratio ``R_s / R`` for the four-tube network of the paper
  (:func:`jaxdeploy.physics.inflation.paper.paper_tube`) such that the plateau fluctuation ``F``
  nucleates every tube with a margin: ``F - drop / (1 - drop) = margin``.

Each ``*_design`` returns ``(result, report)``; ``report`` is a JSON-ready dict of the
numbers that the example must show, also stored in ``result.report``.
"""

from __future__ import annotations

import numpy as np

from jaxdeploy.design.objectives import Margin, Objective, OutlineTerm, PointTargets, RangePenalty, Smoothness, TargetValue
from jaxdeploy.design.optimize import optimize
from jaxdeploy.design.params import DesignSpace, Param, length_params, pressure_params
from jaxdeploy.design.problem import BulgeEvaluator, Problem

__all__ = ["demo_scene", "demo_problem", "DEMO_TARGET", "loop_problem", "loop_design", "shell_problem",
           "shell_design", "paper_tube_and_fluctuation", "LOOP_TARGET", "SHELL_MARGIN"]


# -- demo: two-element clamped beam ----------------------------------------------------------
def demo_scene():
    """Element ``a`` (0.10 m, supply ``pa``) clamped at the origin along +x, rigidly joined to
    ``b`` (0.08 m, supply ``pb``), dead tip load (0, -0.05) N; ``B = 1e-4 + 1e-8 P`` N m^2."""
    from jaxdeploy.rods.planar.scene import Element, Joint, PointLoad, Scene, Supply, Support
    from jaxdeploy.rods.core.stiffness import LinearStiffness

    law = LinearStiffness(1e-4, 1e-8)
    return Scene(
        elements=[Element("a", 0.10, "pa", law), Element("b", 0.08, "pb", law, start=(0.10, 0.0))],
        supplies=[Supply("pa", 1e5), Supply("pb", 5e4)],
        joints=[Joint("J", "rigid", [("a", 1.0), ("b", 0.0)])],
        supports=[Support("clamp", "clamped", "a", 0.0, (0.0, 0.0), 0.0)],
        loads=[PointLoad("tip", "b", 1.0, (0.0, -0.05))],
    )


DEMO_TARGET = np.array([[0.0, 0.0], [0.1, -0.02], [0.17, -0.06]])


def demo_problem(n_segments: int = 8, adjoint: str = "implicit", terms=None, guess=None):
    """The demo scene as a :class:`Problem` over both lengths and both pressures.

    ``terms``: names among ``outline``, ``chamfer``, ``tip``, ``amp``, ``range``, ``smooth``
    (default all). ``guess``: first-solve guess function (default the layout)."""
    from jaxdeploy.rods.planar.discrete import assemble

    from jaxdeploy.design.scene_eval import SceneEvaluator

    sc = demo_scene()
    ev = SceneEvaluator(assemble(sc, n_segments), points=(("tip", "b", 1.0),), outline=("a", "b"),
                        amplitudes=("b",), adjoint=adjoint, guess=guess)
    space = DesignSpace(tuple(length_params(sc, bounds=(0.02, 0.3)) + pressure_params(sc, bounds=(1e3, 1e6))))
    all_terms = {
        "outline": (1.0, OutlineTerm(DEMO_TARGET, smoothing=0.05)),
        "chamfer": (1.0, OutlineTerm(DEMO_TARGET, mode="chamfer", smoothing=0.05)),
        "tip": (1.0, PointTargets({"tip": (0.16, -0.07)}, 0.18)),
        "amp": (1.0, TargetValue("amplitude/b", 0.005, 0.18)),
        "range": (1.0, RangePenalty("length", 0.05, 0.09, 0.18)),
        "smooth": (0.1, Smoothness(("length/a", "length/b"), 0.18)),
    }
    chosen = tuple(all_terms) if terms is None else tuple(terms)
    return Problem(space, ev, Objective({k: all_terms[k] for k in chosen}))


# -- loop reconfiguration --------------------------------------------------------------------
#: Target inner amplitude over ``l_o`` (the start, ``P_i = P_o``, gives 0.1233 at 16 segments).
LOOP_TARGET = 0.13


def loop_problem(target_over_lo=LOOP_TARGET, l_o=0.175, li_over_lo=0.5, n_segments=16, pressure=1e5):
    """Design ``pressure/P_i`` (``P_o`` frozen at ``pressure``) so that the inner amplitude is
    ``target_over_lo * l_o``; a second load state ``reference`` (``P_i = P_o``) gives the
    reconfiguration (amplitude change) between the two pressure states."""
    from jaxdeploy.rods.planar.discrete import assemble
    from jaxdeploy.rods.scenes.loop import loop_guess, loop_scene

    from jaxdeploy.design.scene_eval import SceneEvaluator

    sc = loop_scene(l_o, li_over_lo, 1.0, pressure)
    ev = SceneEvaluator(assemble(sc, n_segments), amplitudes=("inner",), guess=loop_guess,
                        states=(("design", {}), ("reference", {"pressure/P_i": pressure})))
    space = DesignSpace(tuple(pressure_params(sc, ["P_i", "P_o"], bounds=(1e3, 1e6), frozen=("P_o",))))
    obj = Objective({"amplitude": TargetValue("amplitude/inner", target_over_lo * l_o, l_o)})
    return Problem(space, ev, obj)


def loop_design(target_over_lo=LOOP_TARGET, *, steps=60, l_o=0.175, n_segments=16, progress=None, **kw):
    """Run the loop design; the report has ``amplitude_error_over_lo`` (must be <= 1e-4)."""
    prob = loop_problem(target_over_lo, l_o=l_o, n_segments=n_segments)
    res = optimize(prob, method="lbfgs", steps=steps, target_loss=1e-12, progress=progress, keep_outputs=True, **kw)
    out = res.outputs
    amp = float(out["amplitude/inner"])
    ref = float(out["amplitude/inner@reference"])
    report = {
        "example": "loop", "l_o_m": l_o, "target_amplitude_over_lo": target_over_lo,
        "amplitude_over_lo": amp / l_o, "amplitude_error_over_lo": abs(amp / l_o - target_over_lo),
        "reference_amplitude_over_lo": ref / l_o, "reconfiguration_over_lo": (amp - ref) / l_o,
        "P_i_pa": res.values["pressure/P_i"], "P_o_pa": res.values["pressure/P_o"],
        "stiffness_ratio_Bo_over_Bi": res.values["pressure/P_o"] / res.values["pressure/P_i"],
        "iterations": res.iterations, "elapsed_s": res.elapsed, "status": res.status,
        "meets_1e-4": abs(amp / l_o - target_over_lo) <= 1e-4,
    }
    res.report = report
    return res, report


# -- shell design for synchronised deployment -------------------------------------------------
#: Margin asked of the fluctuation over the overshoot needed to nucleate: ``F - drop/(1-drop)``.
SHELL_MARGIN = 0.05


def paper_tube_and_fluctuation():
    """The inflation layer's paper tube and fluctuation level (adapter; a local copy of the
    same numbers if that layer is unavailable)."""
    try:
        from jaxdeploy.physics.inflation.paper import FLUCTUATION, RADIUS, SHELL_RADIUS, paper_tube

        return paper_tube(), FLUCTUATION, SHELL_RADIUS / RADIUS
    except ImportError:  # pragma: no cover - the inflation layer ships with the package
        import warnings

        from jaxdeploy.physics.materials import latex
        from jaxdeploy.physics.tube import Tube

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return Tube(3.7e-3, 1.0e-3, 0.10, latex(0.54e6)), 0.15, 9.1 / 3.7


def shell_problem(margin=SHELL_MARGIN, fluctuation=None, start=4.5, bounds=(1.2, 5.8)):
    """One shell ratio for all four tubes: ``F - drop/(1 - drop) = margin`` exactly (the widest
    shell, hence the most deployed volume, that still nucleates every tube with the margin),
    with a one-sided :class:`Margin` term that penalises any shortfall."""
    tube, F, _ = paper_tube_and_fluctuation()
    F = F if fluctuation is None else float(fluctuation)
    if not (F > margin >= 0):
        raise ValueError(f"fluctuation must exceed margin >= 0, got fluctuation={F}, margin={margin}")
    space = DesignSpace((Param("shell_ratio/network", start, *bounds),))
    ev = BulgeEvaluator(tube, ("shell_ratio/network",))
    obj = Objective({
        "target": (1.0, TargetValue("required_fluctuation", F - margin, 0.01)),
        "margin": (1.0, Margin("required_fluctuation", F, margin, "below", width=1e-5, scale=0.01)),
    })
    return Problem(space, ev, obj), tube, F


def shell_design(margin=SHELL_MARGIN, *, fluctuation=None, start=4.5, steps=40, progress=None, **kw):
    """Run the shell design; the report has the achieved ``synchrony_margin`` (>= margin - 1e-6)."""
    prob, tube, F = shell_problem(margin, fluctuation, start)
    res = optimize(prob, method="lbfgs", steps=steps, gtol=1e-9, progress=progress, keep_outputs=True, **kw)
    out = res.outputs
    drop = float(np.asarray(out["drop"])[0])
    req = float(np.asarray(out["required_fluctuation"])[0])
    _, _, paper_ratio = paper_tube_and_fluctuation()
    report = {
        "example": "shell", "fluctuation": F, "margin_asked": margin, "shell_ratio": res.values["shell_ratio/network"],
        "shell_radius_m": res.values["shell_ratio/network"] * float(tube.radius), "drop": drop,
        "required_fluctuation": req, "synchrony_margin": F - req,
        "meets_margin": F - req >= margin - 1e-6, "start_shell_ratio": start,
        "paper_shell_ratio": paper_ratio, "iterations": res.iterations, "elapsed_s": res.elapsed,
        "status": res.status,
    }
    res.report = report
    return res, report
