"""Runs that survive: ``jaxdeploy design SPEC --checkpoint PATH`` killed with SIGKILL at random
moments (during iterations or while writing the checkpoint) and resumed ends with the same
design and history as an uninterrupted run; a truncated or foreign checkpoint is refused with
exit 2 and left untouched."""

import json
import os
import random
import signal
import subprocess
import sys
import time

import pytest

sys.path.insert(0, os.path.dirname(__file__))
from _design_reference import cantilever_outline, cantilever_scene  # noqa: E402

import numpy as np  # noqa: E402

STEPS = 400


def _write_spec(folder):
    target = folder / "target.csv"
    np.savetxt(target, cantilever_outline(0.1, 1e-4 + 1e-8 * 5e4, 0.12), delimiter=",", header="x,y", comments="",
               fmt="%.17g")
    spec = {"name": "cantilever", "scene": cantilever_scene(0.12, 8e4, 0.12), "n_segments": 8,
            "parameters": [{"key": "length/a", "lower": 0.02, "upper": 0.5},
                           {"key": "pressure/pa", "lower": "1 kPa", "upper": "1 MPa"}],
            "objectives": [{"kind": "outline", "target": {"file": "target.csv"}}],
            "optimizer": {"method": "adam", "learning_rate": 0.02, "steps": STEPS}}
    path = folder / "spec.json"
    path.write_text(json.dumps(spec))
    return path


def _cmd(spec, out, ckpt):
    return [sys.executable, "-c", "import sys; from jaxdeploy.apps.cli import main; sys.exit(main(sys.argv[1:]))",
            "design", str(spec), "--out", str(out), "--json", "--no-progress", "--checkpoint", str(ckpt),
            "--checkpoint-every", "1"]


def _env(folder):
    return {**os.environ, "JAXDEPLOY_CACHE_DIR": str(folder / "cache"), "PYTHONPATH": os.getcwd()}


def _run(spec, out, ckpt, env):
    p = subprocess.run(_cmd(spec, out, ckpt), capture_output=True, text=True, env=env, timeout=600)
    assert p.returncode == 0, p.stderr[-2000:]
    rep = json.loads(p.stdout)
    with open(out / "cantilever.json") as fh:
        saved = json.load(fh)
    return rep, saved["history"]


def _kill_at_random(spec, out, ckpt, env, rng):
    """Start a run, wait until it has written a checkpoint, then SIGKILL it after a random delay."""
    proc = subprocess.Popen(_cmd(spec, out, ckpt), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    t0 = time.time()
    while not ckpt.exists() and proc.poll() is None and time.time() - t0 < 600:
        time.sleep(0.01)
    time.sleep(rng.uniform(0.0, 0.4))
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    return proc.returncode


@pytest.mark.slow
def test_killed_and_resumed_run_equals_the_uninterrupted_run(tmp_path):
    spec = _write_spec(tmp_path)
    env = _env(tmp_path)
    ref, ref_history = _run(spec, tmp_path / "ref", tmp_path / "ref.npz", env)
    rng = random.Random(7)
    ckpt = tmp_path / "run.npz"
    reached = []
    for _ in range(3):
        code = _kill_at_random(spec, tmp_path / "run", ckpt, env, rng)
        with np.load(ckpt) as data:  # whatever the moment of the kill, the checkpoint is whole
            reached.append(json.loads(str(data["meta"]))["iteration"])
        assert code in (-signal.SIGKILL, 0)
    assert any(0 < k < STEPS for k in reached), reached  # at least one kill interrupted the run
    rep, history = _run(spec, tmp_path / "run", ckpt, env)
    assert rep["parameters"] == ref["parameters"] and rep["iterations"] == ref["iterations"] == STEPS
    assert rep["status"] == ref["status"]
    for key in ref_history:
        if key not in ("time",):
            assert history[key] == ref_history[key], key
    assert not [p for p in tmp_path.joinpath().iterdir() if p.name.endswith(".tmp")]


def test_truncated_or_foreign_checkpoint_is_refused_and_kept(tmp_path, capsys):
    from jaxdeploy.apps.cli import main

    spec = _write_spec(tmp_path)
    for name, content in [("truncated.npz", b"PK\x03\x04 truncated"), ("foreign.npz", None)]:
        ckpt = tmp_path / name
        if content is None:
            np.savez(ckpt, meta=np.asarray(json.dumps({"format": "someone.else/1"})))
        else:
            ckpt.write_bytes(content)
        before = ckpt.read_bytes()
        code = main(["design", str(spec), "--out", str(tmp_path / "out"), "--checkpoint", str(ckpt), "--no-progress"])
        err = capsys.readouterr().err
        assert code == 2 and "checkpoint" in err and "left as it is" in err and len(err.strip().splitlines()) == 1
        assert ckpt.read_bytes() == before


@pytest.mark.slow
def test_killed_design_wing_resumes_to_the_uninterrupted_run(tmp_path):
    """The same with SIGKILL in the middle of the optimisation (``jaxdeploy design wing``, 10
    iterations; killed as soon as the checkpoint holds iteration 2)."""
    env = _env(tmp_path)
    steps = 10
    cmd = [sys.executable, "-c", "import sys; from jaxdeploy.apps.cli import main; sys.exit(main(sys.argv[1:]))",
           "design", "wing", "--steps", str(steps), "--no-progress", "--checkpoint-every", "1"]
    ref = subprocess.run(cmd + ["--out", str(tmp_path / "ref")], capture_output=True, text=True, env=env, timeout=900)
    assert ref.returncode in (0, 1), ref.stderr[-2000:]  # 1: the goal is not met in 10 iterations
    assert ref.returncode == (0 if json.loads(ref.stdout)["meets_goal"] else 1)
    ckpt = tmp_path / "run.npz"
    proc = subprocess.Popen(cmd + ["--out", str(tmp_path / "run"), "--checkpoint", str(ckpt)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    t0 = time.time()
    while proc.poll() is None and time.time() - t0 < 900:
        if ckpt.exists():  # replaced atomically: always a whole file
            with np.load(ckpt) as data:
                if json.loads(str(data["meta"]))["iteration"] >= 2:
                    break
        time.sleep(0.002)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    with np.load(ckpt) as data:  # killed mid-run: a whole checkpoint of an earlier iteration
        assert proc.returncode == -signal.SIGKILL and 2 <= json.loads(str(data["meta"]))["iteration"] < steps
    p = subprocess.run(cmd + ["--out", str(tmp_path / "run"), "--checkpoint", str(ckpt)], capture_output=True,
                       text=True, env=env, timeout=900)
    assert p.returncode == ref.returncode, p.stderr[-2000:]
    assert json.loads(p.stdout)["parameters"] == json.loads(ref.stdout)["parameters"]
    with open(tmp_path / "run" / "wing.json") as a, open(tmp_path / "ref" / "wing.json") as b:
        ha, hb = json.load(a)["history"], json.load(b)["history"]
    assert ha["loss"] == hb["loss"] and ha["iteration"] == hb["iteration"]
