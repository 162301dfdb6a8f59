"""The design examples end to end: wing outline match (CLI), loop reconfiguration (CLI), the
embedded wing target, and the wing sensitivity Jacobian against finite differences."""

import json
import os

import jax.numpy as jnp
import numpy as np
import pytest

from jaxdeploy.apps.cli import main
from jaxdeploy.apps.examples import design as X
from jaxdeploy.design import sensitivity as S
from jaxdeploy.apps.examples import wing as W


@pytest.fixture(scope="module")
def wing_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("wing")
    rc = main(["design", "wing", "--out", str(out), "--no-progress"])
    with open(out / "wing.json") as fh:
        return rc, out, json.load(fh)


def test_wing_cli_matches_outline_below_one_percent(wing_run):
    rc, out, data = wing_run
    assert rc == 0
    rep = data["report"]
    assert rep["rms_over_span"] < 0.01 and rep["meets_goal"]
    assert 1 <= rep["iterations"] <= 200 and data["iterations"] == rep["iterations"]
    assert os.path.getsize(out / "wing.png") > 10_000
    # the start was wrong: far from the target
    assert data["history"]["loss"][0] > 100 * data["history"]["loss"][-1]
    # the JSON carries the designed scene
    lengths = {e["name"]: e["length"] for e in data["scene"]["elements"]}
    assert lengths["s1"] == pytest.approx(data["values"]["length/s1"])
    assert all(data["history"]["converged"])


def test_design_wing_checkpoint_resumes_like_any_spec(wing_run, tmp_path, capsys):
    """``jaxdeploy design wing --checkpoint`` (the wing spec run like any other spec): stopped
    after 1 iteration and resumed to 2, it follows the uninterrupted run (``wing_run``) exactly;
    the example's report keys are kept (the SIGKILL version: tests/test_design_kill_resume.py)."""
    ckpt = tmp_path / "wing.npz"
    args = ["design", "wing", "--no-progress", "--checkpoint", str(ckpt), "--checkpoint-every", "1"]
    assert main(args + ["--steps", "1", "--out", str(tmp_path / "a")]) in (0, 1)  # 1: goal not met yet
    capsys.readouterr()
    with np.load(ckpt) as data:
        assert json.loads(str(data["meta"]))["iteration"] == 1
    code = main(args + ["--steps", "2", "--out", str(tmp_path / "b")])
    rep = json.loads(capsys.readouterr().out)
    assert code == (0 if rep["meets_goal"] else 1)
    assert rep["schema"] == "jaxdeploy.design.example/1" and rep["example"] == "wing" and rep["iterations"] == 2
    with open(tmp_path / "b" / "wing.json") as fh:
        resumed = json.load(fh)
    ref = wing_run[2]["history"]
    for key in ("loss", "grad_norm", "iteration", "accepted", "evaluations", "term/outline"):
        assert resumed["history"][key] == ref[key][:3], key
    assert resumed["report"]["start"] == wing_run[2]["report"]["start"] and "relative_parameter_error" in resumed["report"]


@pytest.mark.slow
def test_embedded_wing_target_is_the_model_at_the_true_design():
    prob = W.wing_problem(start=W.TRUE_DESIGN)
    from jaxdeploy.design import optimize

    res = optimize(prob, steps=0, progress=False, keep_outputs=True)
    np.testing.assert_allclose(res.start_outputs["outline"], W.WING_TARGET, atol=1e-9)
    assert res.final["loss"] < 1e-10
    assert W.WING_TARGET.shape == (len(W.OUTLINE) * (W.N_SEGMENTS + 1), 2)


@pytest.mark.slow
def test_loop_cli_reaches_target_amplitude(tmp_path):
    rc = main(["design", "loop", "--out", str(tmp_path), "--no-progress"])
    assert rc == 0
    with open(tmp_path / "loop.json") as fh:
        rep = json.load(fh)["report"]
    assert rep["amplitude_error_over_lo"] <= 1e-4
    assert rep["reconfiguration_over_lo"] > 1e-3  # the designed state differs from the reference state
    assert rep["P_i_pa"] < rep["P_o_pa"]  # a softer inner element bulges more
    assert os.path.exists(tmp_path / "loop.png")


@pytest.mark.slow
def test_wing_sensitivity_matches_finite_differences_and_ranks_spar_lengths_first():
    sens, ranking = W.wing_sensitivity()
    fn = W.wing_outputs()
    keys = list(W.TRUE_DESIGN)
    base = {k: jnp.asarray(v) for k, v in W.TRUE_DESIGN.items()}
    for j, k in enumerate(keys):
        h = 1e-6 * abs(W.TRUE_DESIGN[k])
        fp = S.evaluate(fn, dict(base, **{k: base[k] + h}))["tip"]
        fm = S.evaluate(fn, dict(base, **{k: base[k] - h}))["tip"]
        fd = (fp - fm) / (2 * h)
        g = np.asarray(sens.jac["tip"])[:, j]
        scale = np.linalg.norm(np.asarray(sens.jac["tip"]) * np.abs([W.TRUE_DESIGN[q] for q in keys]), axis=0).max()
        assert np.linalg.norm((g - fd) * abs(W.TRUE_DESIGN[k])) < 1e-5 * scale, (k, g, fd)
    order = [k for k, _, _ in ranking]
    # the spar's lengths move the tip most; some pressure least
    assert set(order[:3]) == {"length/s1", "length/s2", "length/s3"} and order[-1].startswith("pressure/")


def test_bad_cli_input_is_a_clean_error(capsys):
    assert main(["design", "wing", "--steps", "0", "--out", "unused"]) == 2
    assert "--steps" in capsys.readouterr().err


@pytest.mark.parametrize("name,runner", [("design_wing", "run_wing"), ("design_loop", "run_loop"),
                                         ("design_shell", "run_shell"), ("wing_sensitivity", "run_sensitivity")])
def test_example_scripts_run_their_runner(name, runner, monkeypatch, tmp_path, capsys):
    """Each script, run as ``python design_examples/NAME.py OUT``, calls its runner with OUT and
    prints the report as strict JSON (the runner is replaced by a recorder: no design is run)."""
    import runpy
    import sys

    path = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "design_examples", f"{name}.py")
    calls = []

    def recorder(out, *args, **kwargs):
        calls.append(out)
        return {"example": name, "value": float("nan"), "jacobian": [[1.0]]}, [str(tmp_path / "fig.png")]

    monkeypatch.setattr(X, runner, recorder)
    monkeypatch.setattr(sys, "argv", [path, str(tmp_path)])
    runpy.run_path(path, run_name="__main__")
    assert calls == [str(tmp_path)]
    printed = capsys.readouterr().out
    report = json.loads(printed[: printed.rindex("}") + 1])
    assert report["example"] == name and report["value"] is None and "jacobian" not in report


@pytest.mark.slow
def test_shell_and_sensitivity_cli(tmp_path):
    assert main(["design", "shell", "--out", str(tmp_path), "--no-progress"]) == 0
    assert main(["design", "sensitivity", "--out", str(tmp_path)]) == 0
    with open(tmp_path / "sensitivity.json") as fh:
        rep = json.load(fh)
    assert rep["lengths_by_tip_motion"][0] in ("length/s1", "length/s2", "length/s3")
    assert os.path.exists(tmp_path / "shell.png") and os.path.exists(tmp_path / "sensitivity.png")
