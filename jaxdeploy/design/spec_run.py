"""Running a design spec (:mod:`jaxdeploy.design.spec`): the optimisation and its report."""

from __future__ import annotations

import math
import os

import numpy as np

from jaxdeploy.design.spec import DesignSpec

__all__ = ["run_spec", "spec_report"]


def run_spec(spec: DesignSpec, *, steps: int | None = None, progress=None, space=None, checkpoint=True,
             checkpoint_every: int | None = None):
    """Optimise ``spec``'s problem; returns a :class:`~jaxdeploy.design.result.DesignResult`
    whose ``report`` holds ``parameters`` (every key's final value), ``status``, ``iterations``,
    ``loss``, ``terms``, and with an outline objective ``rms_over_span`` (hard RMS outline
    distance over the target's span, :func:`~jaxdeploy.design.objectives.rms_outline_distance`,
    a mean over vertices), ``arclength_rms_over_span`` (the same distance as an arc-length mean,
    independent of sampling: the square root of the outline term) and ``start_rms_over_span``; with shells also ``deploy_ratio``, ``deployed`` and
    ``required_fluctuation`` per shell. ``steps`` overrides the spec's; ``space`` another
    start; ``checkpoint=False`` ignores the spec's checkpoint, a path replaces it (resumed when
    it exists); ``checkpoint_every`` overrides its interval (iterations)."""
    from jaxdeploy.design.optimize import Optimizer, optimize

    if steps is not None and not (isinstance(steps, int) and steps >= 0):
        raise ValueError(f"steps must be an integer >= 0, got {steps!r}")
    prob = spec.problem(space=space)
    o = spec.optimizer
    opt = Optimizer.create(o.get("method", "lbfgs"), o.get("learning_rate"), memory_size=o.get("memory_size", 10))
    kw = {k: o[k] for k in ("target_loss", "gtol", "ftol", "max_failures") if k in o}
    if checkpoint is True or checkpoint is False:
        ck = spec.checkpoint if checkpoint else None
    else:
        path = os.fspath(checkpoint)
        if not path.endswith(".npz"):
            raise ValueError(f"checkpoint must be a path ending in '.npz', got {path!r}")
        ck = {"path": path, "every": (spec.checkpoint or {}).get("every", 10), "resume": True}
    if ck:
        kw.update(checkpoint=ck["path"], checkpoint_every=checkpoint_every or ck["every"], resume=ck["resume"])
    res = optimize(prob, method=opt, steps=o.get("steps", 200) if steps is None else steps, progress=progress,
                   keep_outputs=True, **kw)
    res.report = spec_report(spec, prob, res)
    return res


def spec_report(spec: DesignSpec, prob, res) -> dict:
    """The JSON-ready report of a run (see :func:`run_spec`)."""
    rep = {"name": spec.name, "parameters": dict(res.values), "status": res.status, "iterations": res.iterations,
           "loss": res.final.get("loss"), "terms": res.final.get("terms"), "converged_solve": res.final.get("converged"),
           "elapsed_s": res.elapsed}
    i = spec.outline_term_index()
    if i is not None:
        term = prob.objective.terms[prob.objective.names.index(spec.data["objectives"][i]["name"])]
        rep["span_m"] = term.span
        if res.outputs is not None:
            rep["rms_over_span"] = float(term.rms(res.outputs["outline"]))
            if term.mode == "distance" and term.smoothing == 0:  # the term is the arc-length mean square / span^2
                rep["arclength_rms_over_span"] = math.sqrt(max(res.final["terms"][spec.data["objectives"][i]["name"]], 0.0))
        if res.start_outputs is not None:
            rep["start_rms_over_span"] = float(term.rms(res.start_outputs["outline"]))
    out = res.outputs or {}
    if "deploy_ratio" in out:
        els = [k.split("/", 1)[1] for k in prob.space.family("shell_ratio")]
        rep["deploy_ratio"] = dict(zip(els, np.asarray(out["deploy_ratio"]).tolist()))
        rep["p_prop_pa"] = dict(zip(els, np.asarray(out["p_prop_pa"]).tolist()))
        rep["deployed"] = dict(zip(els, [bool(x) for x in np.asarray(out["deployed"])]))
        rep["required_fluctuation"] = dict(zip(els, np.asarray(out["required_fluctuation"]).tolist()))
    return rep
