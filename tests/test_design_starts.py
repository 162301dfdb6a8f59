"""Latin-hypercube starts: strata, bounds, the best start kept, all reported, one compilation."""

import jax.numpy as jnp
import numpy as np
import pytest

from jaxdeploy import design as D


def two_wells(v):
    """Two minima along x (near x = -1: J ~ 0.4; x = +1: J = 0): the start decides which is found."""
    x, y = v["x/a"], v["x/b"]
    return {"r": jnp.stack([(x**2 - 1.0) * 2.0, y - 0.5, jnp.sqrt(0.1) * (x - 1.0)])}


def _problem(start=(-1.5, 0.0)):
    space = D.DesignSpace((D.Param("x/a", start[0], -2.0, 2.0), D.Param("x/b", start[1], -1.0, 1.0),
                           D.Param("x/c", 7.0, lower=0.0)))
    return D.Problem(space, D.FunctionEvaluator(two_wells), D.Objective({"fit": D.TargetValue("r", [0.0, 0.0, 0.0])}))


def test_latin_hypercube_strata_and_bounds():
    space = _problem().space
    starts = D.latin_hypercube(space, 9, seed=3, include_initial=False)
    assert len(starts) == 9
    for key, (lo, hi) in {"x/a": (-2.0, 2.0), "x/b": (-1.0, 1.0)}.items():
        x = np.array([s[key] for s in starts])
        assert np.all((x > lo) & (x < hi))
        strata = np.floor((x - lo) / (hi - lo) * 9).astype(int)
        assert sorted(strata) == list(range(9))  # one value per stratum
    assert all(s["x/c"] == 7.0 for s in starts)  # one-sided bound: kept at its initial value
    again = D.latin_hypercube(space, 9, seed=3, include_initial=False)
    assert again == starts
    with_initial = D.latin_hypercube(space, 4, seed=3)
    assert with_initial[0] == {"x/a": -1.5, "x/b": 0.0, "x/c": 7.0}
    with pytest.raises(ValueError, match="starts must be an integer >= 1"):
        D.latin_hypercube(space, 0)


def test_multistart_keeps_the_best_and_reports_all_with_one_trace():
    prob = _problem()

    def run(space):
        return D.optimize(prob.with_space(space), steps=60, progress=False)

    run(prob.space)  # compile once
    before = D.compiled_steps()
    best, runs, i = D.multistart(run, prob.space, 6, seed=0, progress=False)
    assert D.compiled_steps() == before  # new starts reuse the compiled step
    assert len(runs) == 6 and runs[0]["initial"]["x/a"] == -1.5
    losses = [r["loss"] for r in runs]
    assert best.final["loss"] == min(losses) == runs[i]["loss"]
    assert best.values["x/a"] == pytest.approx(1.0, abs=1e-6)  # some start finds the better well
    assert runs[0]["values"]["x/a"] < -0.9  # the given start does not


def test_screen_is_one_vmapped_call_matching_each_start_and_skips_unsolvable():
    prob = _problem()
    starts = D.latin_hypercube(prob.space, 5, seed=2)
    scr = D.screen_starts(prob, starts)
    for s, J in zip(starts, scr["loss"]):
        one = D.optimize(prob.with_space(prob.space.with_values(s)), steps=0, progress=False)
        assert J == pytest.approx(one.final["loss"], rel=1e-12)
    assert scr["ok"].all()

    def cliff(v):
        return {"r": jnp.where(v["x/a"] > 0.0, jnp.nan, v["x/a"])[None]}

    bad = D.Problem(prob.space, D.FunctionEvaluator(cliff), D.Objective({"fit": D.TargetValue("r", 0.0)}))
    flags = D.screen_starts(bad, starts)["ok"]
    assert list(flags) == [s["x/a"] <= 0.0 for s in starts]
    best, runs, _ = D.multistart(lambda sp: D.optimize(bad.with_space(sp), steps=5, progress=False), prob.space, 5,
                                 seed=2, progress=False, screen=bad)
    assert [r["status"] == "failed" for r in runs] == [not f for f in flags]
    assert all(r["iterations"] == 0 for r, f in zip(runs, flags) if not f)  # skipped, not run
