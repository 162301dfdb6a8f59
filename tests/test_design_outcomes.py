"""Honest stop statuses: a run that reaches the optimum ends converged ("ftol" / "gtol"), not
"failed" or "max_steps"; a run whose steps fail away from a stationary point still says "failed"."""

import jax.numpy as jnp
import pytest

from jaxdeploy import design as D


def rosenbrock(v):
    x, y = v["x/a"], v["x/b"]
    return {"r": jnp.stack([1 - x, 10 * (y - x**2)])}


def cliff(v):
    """A quadratic bowl centred at x = 1 whose evaluation fails (NaN) for x > 0.5."""
    x = v["x/a"]
    return {"r": jnp.where(x > 0.5, jnp.nan, x - 1.0)[None]}


def _problem(fn, params):
    return D.Problem(D.DesignSpace(params), D.FunctionEvaluator(fn), D.Objective({"fit": D.TargetValue("r", 0.0)}))


def test_run_reaching_the_optimum_ends_converged():
    prob = _problem(rosenbrock, (D.Param("x/a", -1.0, -2, 2), D.Param("x/b", 1.5, lower=0.0)))
    res = D.optimize(prob, method="lbfgs", steps=500, progress=False)  # no gtol, no target loss
    assert res.status in ("ftol", "gtol") and res.iterations < 500
    assert res.values["x/a"] == pytest.approx(1.0, abs=1e-7) and res.final["loss"] < 1e-20
    assert res.final["loss"] >= 0.0


def test_failure_away_from_a_stationary_point_is_reported():
    prob = _problem(cliff, (D.Param("x/a", 0.0, -2.0, 2.0),))
    res = D.optimize(prob, method="lbfgs", steps=50, progress=False)
    # the best reachable point sits at the cliff edge with a large gradient: no convergence claimed
    assert res.status in ("failed", "max_steps") and res.status != "ftol"
    assert res.final["grad_norm"] > 1e-3
    with pytest.raises(ValueError, match="ftol must be a finite number >= 0"):
        D.optimize(prob, steps=1, progress=False, ftol=-1.0)
