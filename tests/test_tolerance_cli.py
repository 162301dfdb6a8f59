"""``jaxdeploy tolerance``: the report and figures, refused input (exit 2 naming the option), a
bounded wait for an unreachable coordinator, and 1 against 2 local processes (jax.distributed
on 127.0.0.1)."""

import json
import os
import subprocess
import sys
import time

import pytest

from jaxdeploy.apps.cli import main
from jaxdeploy.jsonio import loads_strict

sys.path.insert(0, os.path.dirname(__file__))
from test_tolerance import spec_dict  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@pytest.fixture
def spec_file(tmp_path):
    path = tmp_path / "cantilever.json"
    d = spec_dict(n=4)
    d["name"] = "cantilever"
    path.write_text(json.dumps(d))
    return str(path)


def test_report_and_figures(spec_file, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["tolerance", spec_file, "--samples", "6", "--batch-size", "4", "--out", str(out), "--json",
                 "--keep-shapes", "3"]) == 0
    doc = loads_strict(capsys.readouterr().out)
    assert doc["schema"] == "jaxdeploy.tolerance/1"
    assert [o["name"] for o in doc["outputs"]] == ["tip.x", "tip.y"]
    assert set(doc["outputs"][1]) >= {"name", "nominal", "mean", "std_linear", "std_mc", "stderr_mc", "q05", "q95"}
    assert doc["samples"] == 6 and doc["failed"] == 0 and doc["seconds"] > 0
    assert sum(doc["contributions"]["tip.y"].values()) == pytest.approx(1.0, abs=1e-12)
    for tag in ("json", "tornado", "histograms", "shapes"):
        assert os.path.getsize(doc["files"][tag]) > 0
    assert loads_strict((out / "cantilever.tolerance.json").read_text())["outputs"] == doc["outputs"]


@pytest.mark.parametrize("argv, match", [
    (["--samples", "1"], "--samples must be an integer >= 2"),
    (["--processes", "0"], "--processes must be an integer >= 1"),
    (["--batch-size", "0"], "--batch-size must be"),
    (["--coordinator", "127.0.0.1:1"], "go together"),
    (["--coordinator", "nowhere", "--process-id", "0", "--num-processes", "2"], "--coordinator must read HOST:PORT"),
    (["--coordinator", "127.0.0.1:5", "--process-id", "2", "--num-processes", "2"], r"--process-id must be .* \[0, 2\)"),
    (["--samples", "3", "--processes", "4"], r"--samples \(3\) must be >= the number of processes \(4\)"),
])
def test_bad_options_exit_2_naming_the_option(spec_file, argv, match, capsys):
    assert main(["tolerance", spec_file, "--no-figures"] + argv) == 2
    err = capsys.readouterr().err
    assert "jaxdeploy tolerance: error:" in err
    import re

    assert re.search(match, err), err


def test_bad_spec_sections_exit_2(tmp_path, capsys):
    p = tmp_path / "bad.json"
    for tol, msg in (({"key": "length/*", "sigma": "-1 mm"}, "spec.tolerances[0].sigma must be >= 0"),
                     ({"key": "length/*", "sigma": "1e999 mm"}, "spec.tolerances[0].sigma must be finite"),
                     ({"key": "pressure/q*", "sigma": "1 kPa"}, "spec.tolerances[0].key 'pressure/q*' matches nothing")):
        d = spec_dict([tol])
        p.write_text(json.dumps(d))
        assert main(["tolerance", str(p), "--samples", "4", "--processes", "2"]) == 2  # refused before any launch
        err = capsys.readouterr().err
        assert msg in err and err.count("\n") == 1, err
    d.pop("tolerances")
    p.write_text(json.dumps(d))
    assert main(["tolerance", str(p), "--samples", "4"]) == 2
    assert "spec.tolerances is required" in capsys.readouterr().err


def test_unreachable_coordinator_is_a_clear_error_after_a_bounded_wait(spec_file, capsys):
    from jaxdeploy.design.distributed import free_port

    port = free_port()
    t0 = time.monotonic()
    code = main(["tolerance", spec_file, "--samples", "4", "--coordinator", f"127.0.0.1:{port}", "--process-id", "1",
                 "--num-processes", "2", "--timeout", "1.5"])
    elapsed = time.monotonic() - t0
    assert code == 2 and 1.4 < elapsed < 10
    assert f"--coordinator 127.0.0.1:{port}: no coordinator answered within 1.5 s" in capsys.readouterr().err


def _cli(args, timeout):
    env = dict(os.environ, PYTHONPATH=ROOT, JAXDEPLOY_CACHE_DIR="off")
    r = subprocess.run([sys.executable, "-m", "jaxdeploy.apps.cli", "tolerance"] + args, capture_output=True,
                       text=True, timeout=timeout, env=env, cwd=ROOT)
    assert r.returncode == 0, r.stderr[-2000:]
    return loads_strict(r.stdout)


@pytest.mark.slow
def test_one_and_two_processes_give_the_same_statistics(spec_file, tmp_path):
    common = [spec_file, "--samples", "13", "--batch-size", "4", "--json", "--no-figures", "--no-progress",
              "--timeout", "60"]
    one = _cli(common + ["--out", str(tmp_path / "a")], timeout=240)
    two = _cli(common + ["--out", str(tmp_path / "b"), "--processes", "2"], timeout=240)
    assert one["processes"] == 1 and two["processes"] == 2
    for a, b in zip(one["outputs"], two["outputs"]):
        for k in ("nominal", "mean", "std_linear", "std_mc", "stderr_mc", "q05", "q95"):
            assert abs(a[k] - b[k]) <= 1e-12 * max(1.0, abs(a[k])), (a["name"], k)
    assert one["contributions"] == two["contributions"] and one["failed"] == two["failed"] == 0
