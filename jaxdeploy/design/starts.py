"""Several starts of one design problem: Latin-hypercube starts in the bounded parameters.

:func:`latin_hypercube` draws ``K`` designs: each free parameter with two finite bounds gets
one value in each of ``K`` equal strata of its range (McKay, Beckman & Conover,
Technometrics 21, 239, 1979), the strata shuffled independently per parameter (a seeded
``numpy`` generator), and kept strictly inside the bounds (the bounding transforms of
:mod:`jaxdeploy.design.params` reach a bound only at infinity); parameters without two finite
bounds, and frozen ones, keep their initial value.

:func:`screen_starts` evaluates the loss at every start in one call of the sweep machinery
(:func:`jaxdeploy.design.sweeps.sweep`, ``vmap``; or :func:`~jaxdeploy.design.sweeps.sharded_sweep`
across devices), each from its own cold start (the evaluator's ``init_carry`` at that design):
one compiled, batched evaluation that reports every start's loss and which starts cannot be
solved at all, before any optimiser time is spent on them.

:func:`multistart` runs the optimiser from each start (optionally screened first). All starts share one compiled
loss-and-gradient step (a :class:`~jaxdeploy.design.problem.Problem` ignores the initial
values of free parameters in its compile key), so ``K`` starts cost ``K`` runs and one
compilation; they run one after the other (the L-BFGS line search is a Python loop, which
does not vmap), with a progress bar over the starts. The best result (lowest final loss
among runs whose solves converged) is returned with every run's summary.
"""

from __future__ import annotations

import math
import sys

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from jaxdeploy.design.params import DesignSpace

__all__ = ["latin_hypercube", "multistart", "screen_starts", "StartLoss"]


def latin_hypercube(space: DesignSpace, k: int, *, seed: int = 0, include_initial: bool = True) -> list:
    """``k`` value dicts ``{key: float}`` (module docstring); with ``include_initial`` the first
    is the space's own initial design."""
    if not (isinstance(k, int) and k >= 1):
        raise ValueError(f"starts must be an integer >= 1, got {k!r}")
    rng = np.random.default_rng(seed)
    base = {p.key: p.value for p in space.params}
    bounded = [p for p in space.params if not p.frozen and math.isfinite(p.lower) and math.isfinite(p.upper)]
    n = k - 1 if include_initial else k
    out = [dict(base)] if include_initial else []
    if n == 0:
        return out
    cols = {}
    for p in bounded:
        u = (rng.permutation(n) + rng.uniform(0.0, 1.0, n)) / n
        u = np.clip(u, 1e-3, 1.0 - 1e-3)
        cols[p.key] = p.lower + (p.upper - p.lower) * u
    for i in range(n):
        d = dict(base)
        d.update({key: float(c[i]) for key, c in cols.items()})
        out.append(d)
    return out


class StartLoss(eqx.Module):
    """``values -> {"loss", "ok"}`` of a problem from a cold start at ``values`` (a stable
    callable for the sweep machinery: compiled once per problem structure and grid size)."""

    problem: eqx.Module

    def __call__(self, values):
        prob = self.problem
        u = prob.space.unconstrain(values)
        carry = prob.evaluator.init_carry(prob.space.values(u))
        J, (_, _, _, diag) = prob.loss(u, carry)
        return {"loss": J, "ok": diag["converged"] & jnp.isfinite(J)}


def screen_starts(problem, starts: list, *, sharded: bool = False) -> dict:
    """Loss (``"loss"``, (K,)) and solvability (``"ok"``, (K,) bool) of ``problem`` at each
    start (value dicts over the problem's keys), in one batched call (module docstring)."""
    from jaxdeploy.design.sweeps import sharded_sweep, sweep

    if not starts:
        raise ValueError("starts must hold at least one design, got none")
    keys = list(problem.space.free_keys)
    grid = {k: np.asarray([s[k] for s in starts], float) for k in keys}
    base = {k: jnp.asarray(v, float) for k, v in starts[0].items()}
    out = (sharded_sweep if sharded else sweep)(StartLoss(problem), base, grid)
    return {"loss": np.asarray(out["loss"], float), "ok": np.asarray(out["ok"], bool)}


def multistart(run, space: DesignSpace, k: int, *, seed: int = 0, progress=None, screen=None, throw: bool = False):
    """``(best_result, runs, best_index)``: ``run(space_i) -> DesignResult`` for each
    Latin-hypercube start; ``runs`` lists ``{start, initial, values, loss, status, iterations,
    converged}`` (a start that raises ``ValueError`` is reported with ``status = "failed"``
    and its ``error``; all failing raises). ``screen``: a Problem over ``space``'s keys; its
    :func:`screen_starts` losses are reported as ``screened_loss`` and starts it finds
    unsolvable are reported as failed without running. The best result's ``result`` (a
    :class:`jaxdeploy.results.RESULTS` member) says whether it converged; ``throw=True`` raises
    ``RuntimeError`` when it did not."""
    starts = latin_hypercube(space, k, seed=seed)
    screened = screen_starts(screen, starts) if screen is not None else None
    if progress is None:
        progress = sys.stderr.isatty()
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=len(starts), desc="starts", unit="start", leave=False)
    results, runs = [], []
    try:
        for i, s in enumerate(starts):
            if screened is not None and not screened["ok"][i]:
                results.append(None)
                runs.append({"start": i, "initial": s, "values": None, "loss": None, "status": "failed",
                             "iterations": 0, "converged": False, "screened_loss": None,
                             "error": "the screen could not solve this start"})
                if bar is not None:
                    bar.update(1)
                continue
            try:
                res = run(space.with_values(s))
            except ValueError as err:  # e.g. a start whose first solve fails: reported, not fatal
                results.append(None)
                runs.append({"start": i, "initial": s, "values": None, "loss": None, "status": "failed",
                             "iterations": 0, "converged": False, "error": str(err)})
                continue
            results.append(res)
            runs.append({"start": i, "initial": s, "values": dict(res.values), "loss": res.final.get("loss"),
                         "status": res.status, "iterations": res.iterations,
                         "converged": bool(res.final.get("converged", False))})
            if screened is not None:
                runs[-1]["screened_loss"] = float(screened["loss"][i])
            if bar is not None:
                bar.update(1)
                done = [r["loss"] for r in runs if r["loss"] is not None]
                if done:
                    bar.set_postfix(best=f"{min(done):.3e}")
    finally:
        if bar is not None:
            bar.close()
    ran = [i for i, r in enumerate(runs) if r["loss"] is not None and math.isfinite(r["loss"])]
    if not ran:
        raise ValueError(f"every one of the {len(runs)} starts failed; first error: {runs[0].get('error')}")
    ok = [i for i in ran if runs[i]["converged"]]
    best = min(ok or ran, key=lambda i: runs[i]["loss"])
    from jaxdeploy.design.result import raise_if_unconverged

    return raise_if_unconverged(results[best], throw, "multistart"), runs, best
