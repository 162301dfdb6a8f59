"""Optimisation loops: analytic problems, the bulging layer, compile counts, checkpoints, JSON."""

import json
import math

import jax.numpy as jnp
import numpy as np
import pytest

from jaxdeploy import design as D
from jaxdeploy.apps.examples import design as X


def rosenbrock(v):
    x, y = v["x/a"], v["x/b"]
    return {"r": jnp.stack([1 - x, 10 * (y - x**2)])}


def quadratic(v):
    return {"r": jnp.stack([v["x/a"] - 3.0, v["x/b"] + 1.0])}


def _rosen_problem(start=(-1.0, 1.5)):
    space = D.DesignSpace((D.Param("x/a", start[0], -2, 2), D.Param("x/b", start[1], lower=0.0)))
    return D.Problem(space, D.FunctionEvaluator(rosenbrock), D.Objective({"fit": D.TargetValue("r", [0.0, 0.0])}))


def test_lbfgs_solves_rosenbrock_within_bounds():
    res = D.optimize(_rosen_problem(), method="lbfgs", steps=200, gtol=1e-12, progress=False)
    assert res.values["x/a"] == pytest.approx(1.0, abs=1e-6) and res.values["x/b"] == pytest.approx(1.0, abs=1e-6)
    assert res.status == "gtol" and res.iterations < 200
    loss = res.history_array("loss")
    assert loss[-1] < 1e-12 < loss[0]
    assert all(res.history["accepted"])


def test_adam_and_bounds_and_freezing():
    # unconstrained minimum x/a = 3 lies outside (0, 2): the sigmoid bound holds it inside
    space = D.DesignSpace((D.Param("x/a", 0.5, 0.0, 2.0), D.Param("x/b", -0.5, -2.0, 0.0, frozen=True)))
    prob = D.Problem(space, D.FunctionEvaluator(quadratic), D.Objective({"fit": D.TargetValue("r", [0.0, 0.0])}))
    res = D.optimize(prob, method="adam", learning_rate=0.2, steps=150, progress=False)
    assert 1.95 < res.values["x/a"] < 2.0
    assert res.values["x/b"] == -0.5  # frozen
    with pytest.raises(ValueError, match="method"):
        D.optimize(prob, method="sgd")
    with pytest.raises(ValueError, match="every design parameter is frozen"):
        D.Problem(space.freeze(["x/a"]), D.FunctionEvaluator(quadratic), prob.objective)


def test_no_recompilation_across_iterations_and_starts(count_compiles):
    prob = _rosen_problem()
    D.optimize(prob, method="lbfgs", steps=2, progress=False)
    traces = D.compiled_steps()
    with count_compiles() as cc:
        res = D.optimize(prob, method="lbfgs", steps=30, progress=False)
        D.optimize(_rosen_problem(start=(0.5, 0.2)), method="lbfgs", steps=10, progress=False)
    assert res.iterations == 30
    assert D.compiled_steps() == traces
    assert cc["n"] == 0


def test_progress_bar_on_request(monkeypatch):
    """``progress=True`` opens one bar of ``steps`` iterations, advances it once per iteration
    with the loss shown, and closes it; ``progress=False`` opens none."""
    import tqdm.auto

    bars = []

    class Recorder:
        def __init__(self, total, initial, **kwargs):
            self.total, self.n, self.postfix, self.closed = total, initial, {}, False
            bars.append(self)

        def update(self, k):
            self.n += k

        def set_postfix(self, **kwargs):
            self.postfix = kwargs

        def close(self):
            self.closed = True

    monkeypatch.setattr(tqdm.auto, "tqdm", Recorder)
    D.optimize(_rosen_problem(), method="adam", steps=3, progress=False)
    assert bars == []
    res = D.optimize(_rosen_problem(), method="adam", steps=3, progress=True)
    assert len(bars) == 1 and bars[0].total == 3 and bars[0].n == res.iterations == 3
    assert "loss" in bars[0].postfix and bars[0].closed


def test_result_json_round_trip(tmp_path):
    res = D.optimize(_rosen_problem(), method="lbfgs", steps=5, progress=False)
    path = tmp_path / "r" / "result.json"
    res.save(path)
    text = path.read_text()
    assert "NaN" not in text and "Infinity" not in text
    again = D.DesignResult.load(path)
    assert again.values == res.values and again.history == json.loads(json.dumps(res.history))
    assert again.space == res.space and again.status == res.status
    with pytest.raises(ValueError, match="does not exist"):
        D.DesignResult.load(tmp_path / "nope.json")
    (tmp_path / "bad.json").write_text(json.dumps({"format": "other"}))
    with pytest.raises(ValueError, match="not a jaxdeploy design result"):
        D.DesignResult.load(tmp_path / "bad.json")


# -- checkpoints (a scene problem: the carry must be restored too) -------------------------
@pytest.fixture(scope="module")
def demo_runs(tmp_path_factory):
    prob = X.demo_problem()
    full = D.optimize(prob, method="lbfgs", steps=8, progress=False)
    path = str(tmp_path_factory.mktemp("ck") / "demo.npz")

    def interrupt(it, record):
        if it == 5:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        D.optimize(prob, method="lbfgs", steps=8, checkpoint=path, checkpoint_every=3, callback=interrupt,
                   progress=False)
    return prob, full, path


def test_resumed_run_ends_where_uninterrupted_run_ends(demo_runs):
    prob, full, path = demo_runs
    with np.load(path) as data:
        assert json.loads(str(data["meta"]))["iteration"] == 3
    traces = D.compiled_steps()
    resumed = D.optimize(prob, method="lbfgs", steps=8, checkpoint=path, checkpoint_every=3, progress=False)
    assert D.compiled_steps() == traces  # a scene problem: resuming reuses the compiled step
    assert resumed.iterations == full.iterations == 8
    assert resumed.values == full.values
    assert resumed.history["loss"] == full.history["loss"]
    assert full.history["loss"][-1] < 0.75 * full.history["loss"][0]
    assert all(full.history["converged"])


def test_checkpoint_from_another_scene_or_optimizer_raises(demo_runs, tmp_path):
    prob, _, path = demo_runs
    import equinox as eqx

    other_scene = eqx.tree_at(lambda p: p.evaluator.model.scene.loads[0].force, prob, jnp.array([0.0, -0.04]))
    with pytest.raises(ValueError, match="another problem"):
        D.optimize(other_scene, method="lbfgs", steps=8, checkpoint=path, progress=False)
    other_space = prob.with_space(prob.space.freeze(["pressure/pa"]))
    with pytest.raises(ValueError, match="another problem"):
        D.optimize(other_space, method="lbfgs", steps=8, checkpoint=path, progress=False)
    with pytest.raises(ValueError, match="optimizer"):
        D.optimize(prob, method="adam", steps=8, checkpoint=path, progress=False)
    (tmp_path / "junk.npz").write_bytes(b"not a checkpoint")
    with pytest.raises(ValueError, match="not a jaxdeploy design checkpoint"):
        D.optimize(prob, method="lbfgs", steps=8, checkpoint=str(tmp_path / "junk.npz"), progress=False)


# -- the bulging layer: shell radius for a target margin ---------------------------------
@pytest.mark.slow
def test_shell_design_meets_margin():
    res, rep = X.shell_design()
    assert rep["meets_margin"] and abs(rep["synchrony_margin"] - X.SHELL_MARGIN) < 1e-4
    assert res.iterations <= 40 and rep["drop"] > 0
    # consistent with the inflation layer's own definition of the margin
    from jaxdeploy.physics.inflation.analysis import synchrony_margin
    from jaxdeploy.physics.inflation.paper import paper_tube

    m = float(synchrony_margin(paper_tube(), rep["shell_ratio"], rep["fluctuation"]))
    assert m == pytest.approx(rep["synchrony_margin"], abs=1e-9)
    assert math.isclose(res.values["shell_ratio/network"], rep["shell_ratio"])
