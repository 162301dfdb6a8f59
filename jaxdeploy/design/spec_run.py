"""Running a design spec (:mod:`jaxdeploy.design.spec`): the optimisation and its report.

:func:`run_spec` is the one entry point of every spec run (``jaxdeploy design SPEC.json``,
``jaxdeploy design wing`` and Python alike): it returns a
:class:`~jaxdeploy.design.result.DesignResult` with its ``report`` and writes nothing but the
optimiser's checkpoint when one is asked for; the files and figures are the apps layer's
(:mod:`jaxdeploy.apps.design_files`)."""

from __future__ import annotations

import math
import os

import numpy as np

from jaxdeploy.design.spec import DesignSpec

__all__ = ["run_spec", "spec_report"]


def run_spec(spec, *, steps: int | None = None, progress=None, space=None, checkpoint=True,
             checkpoint_every: int | None = None, starts: int | None = None, seed: int = 0, screen: bool = False,
             throw: bool = False):
    """Optimise ``spec``'s problem (``spec``: a :class:`DesignSpec` or a spec file path);
    returns a :class:`~jaxdeploy.design.result.DesignResult` whose ``report`` holds
    ``parameters`` (every key's final value), ``status``, ``iterations``, ``loss``, ``terms``,
    and with an outline objective ``rms_over_span`` (hard RMS outline distance over the
    target's span, :func:`~jaxdeploy.design.objectives.rms_outline_distance`, a mean over
    vertices), ``arclength_rms_over_span`` (the same distance as an arc-length mean,
    independent of sampling: the square root of the outline term) and ``start_rms_over_span``;
    with shells also ``deploy_ratio``, ``deployed`` and ``required_fluctuation`` per shell.

    ``steps`` overrides the spec's; ``space`` another start; ``checkpoint=False`` ignores the
    spec's checkpoint, a path replaces it (resumed when it exists); ``checkpoint_every``
    overrides its interval (iterations). ``starts``: K Latin-hypercube starts
    (:func:`jaxdeploy.design.starts.multistart`), best kept, all reported under
    ``report["starts"]``; ``screen`` first evaluates every start in one vmapped call and skips
    those that cannot be solved (no checkpoint with starts). The outcome is the result's
    ``result`` (a :class:`jaxdeploy.results.RESULTS` member derived from ``status``);
    ``throw=True`` raises ``RuntimeError`` when it is not ``successful`` (by default the result
    says so)."""
    if not isinstance(spec, DesignSpec):
        from jaxdeploy.design.spec import load_spec

        spec = load_spec(spec)
    if steps is not None and not (isinstance(steps, int) and not isinstance(steps, bool) and steps >= 0):
        raise ValueError(f"steps must be an integer >= 0, got {steps!r}")
    if starts is not None:
        if isinstance(starts, bool) or not isinstance(starts, int) or starts < 1:
            raise ValueError(f"starts must be an integer >= 1, got {starts!r}")
        if checkpoint not in (True, False):
            raise ValueError("checkpoint applies to a single run, not with starts")
        from jaxdeploy.design.starts import multistart

        res, runs, best = multistart(lambda sp: _run_one(spec, steps, False, sp, False, None),
                                     spec.space, starts, seed=seed, progress=progress,
                                     screen=spec.problem() if screen else None)
        res.report["starts"] = {"k": starts, "seed": seed, "best": best, "screened": bool(screen), "runs": runs}
    elif screen:
        raise ValueError("screen applies with starts")
    else:
        res = _run_one(spec, steps, progress, space, checkpoint, checkpoint_every)
    from jaxdeploy.design.result import raise_if_unconverged

    return raise_if_unconverged(res, throw, f"design run {spec.name!r}")


def _run_one(spec: DesignSpec, steps, progress, space, checkpoint, checkpoint_every):
    from jaxdeploy.design.optimize import optimize

    prob = spec.problem(space=space)
    o = spec.optimizer
    kw = o.stop_options()
    if checkpoint is True or checkpoint is False:
        ck = spec.checkpoint if checkpoint else None
    else:
        path = os.fspath(checkpoint)
        if not path.endswith(".npz"):
            raise ValueError(f"checkpoint must be a path ending in '.npz', got {path!r}")
        if os.path.isdir(path):
            raise ValueError(f"checkpoint: {path!r} is a directory, expected a .npz file")
        from jaxdeploy.design.spec_model import CheckpointSettings

        ck = CheckpointSettings(path, spec.checkpoint.every if spec.checkpoint else 10, True)
    if ck:
        kw.update(checkpoint=ck.path, checkpoint_every=checkpoint_every or ck.every, resume=ck.resume)
    n = (200 if o.steps is None else o.steps) if steps is None else steps
    res = optimize(prob, method=o.optimizer(), steps=n, progress=progress, keep_outputs=True, **kw)
    res.report = spec_report(spec, prob, res)
    return res


def spec_report(spec: DesignSpec, prob, res) -> dict:
    """The JSON-ready report of a run (see :func:`run_spec`)."""
    rep = {"name": spec.name, "parameters": dict(res.values), "status": res.status, "iterations": res.iterations,
           "loss": res.final.get("loss"), "terms": res.final.get("terms"), "converged_solve": res.final.get("converged"),
           "elapsed_s": res.elapsed}
    outline = spec.outline
    if outline is not None:
        term = prob.objective.terms[prob.objective.names.index(outline.name)]
        rep["span_m"] = term.span
        if res.outputs is not None:
            rep["rms_over_span"] = float(term.rms(res.outputs["outline"]))
            if term.mode == "distance" and term.smoothing == 0:  # the term is the arc-length mean square / span^2
                rep["arclength_rms_over_span"] = math.sqrt(max(res.final["terms"][outline.name], 0.0))
        if res.start_outputs is not None:
            rep["start_rms_over_span"] = float(term.rms(res.start_outputs["outline"]))
    out = res.outputs or {}
    if "deploy_ratio" in out:
        els = [k.split("/", 1)[1] for k in prob.space.family("shell_ratio")]
        rep["deploy_ratio"] = dict(zip(els, np.asarray(out["deploy_ratio"]).tolist()))
        rep["p_prop_pa"] = dict(zip(els, np.asarray(out["p_prop_pa"]).tolist()))
        rep["deployed"] = dict(zip(els, [bool(x) for x in np.asarray(out["deployed"])]))
        rep["required_fluctuation"] = dict(zip(els, np.asarray(out["required_fluctuation"]).tolist()))
    if spec.kind == "gridshell":
        rep.update(_gridshell_report(spec, prob, res))
    return rep


def _gridshell_report(spec, prob, res) -> dict:
    """A gridshell run's own fields: ``surface`` (m: RMS and largest distance of the deployed
    joints and element midpoints to the target, ``*_before`` the released net, ``*_after`` the
    design), ``apex_height`` (m, before/after), ``length_ratio`` (designed over net lengths,
    min/max), ``net`` (and ``fit`` for file targets), ``solves_per_iteration`` (mean
    evaluations, each one warm-started solve and its adjoint) and ``seconds_per_iteration``
    (median, compilation excluded)."""
    from jaxdeploy.design.gridshell_design import released_space
    from jaxdeploy.design.optimize import optimize

    start = res.start_outputs
    space = released_space(spec.scene, prob.space)
    if start is None or space is not None:  # resumed, or the spec starts elsewhere: evaluate the released net
        start = optimize(prob.with_space(space or prob.space), steps=0, keep_outputs=True, progress=False).start_outputs
    out = res.outputs if res.outputs is not None else start
    d0, d1 = (np.asarray(o["surface_sq_distance"], float) for o in (start, out))
    L0 = np.asarray(spec.scene.shell.element_lengths, float)
    ratio = np.asarray(out["lengths"], float) / L0
    h = res.history
    ev = np.asarray(h.get("evaluations", []), float)[1:]
    t = np.diff(np.asarray(h.get("time", []), float))[1:]
    rep = {"surface": {"rms_before": float(np.sqrt(d0.mean())), "rms_after": float(np.sqrt(d1.mean())),
                       "max_before": float(np.sqrt(d0.max())), "max_after": float(np.sqrt(d1.max())),
                       "points": int(d0.size)},
           "apex_height": {"before": float(start["apex_height"]), "after": float(out["apex_height"])},
           "length_ratio": {"min": float(ratio.min()), "max": float(ratio.max())},
           "solves_per_iteration": float(ev.mean()) if ev.size else None,
           "seconds_per_iteration": float(np.median(t)) if t.size else None}
    rep.update(spec.scene.summary)
    return rep
