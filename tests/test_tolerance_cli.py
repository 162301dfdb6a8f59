"""``jaxdeploy tolerance``: the report and figures, refused input (exit 2 naming the option), a
bounded wait for an unreachable coordinator, and 1 against 2 local processes (jax.distributed
on 127.0.0.1)."""

import json
import math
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
                     ({"key": "pressure/q*", "sigma": "1 kPa"},
                      "spec.tolerances[0].key 'pressure/q*' matches nothing")):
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


@pytest.mark.slow
def test_the_design_report_gains_the_first_order_tolerance_table(spec_file, tmp_path, capsys):
    # the cantilever's tip: std of tip.y from delta = c F L^3 / B (test_tolerance's closed form; c = 1/3 in the
    # continuum, and the discrete deflection at a fixed segment count scales the same way in L, B, F), and
    # the same numbers in the printed report, the written report and the text summary
    from test_tolerance import B0, B1, P, SIG_L, SIG_MU, SIG_P, SIG_S

    out = tmp_path / "d"
    assert main(["design", spec_file, "--steps", "1", "--json", "--no-progress", "--out", str(out)]) in (0, 1)
    rep = loads_strict(capsys.readouterr().out)
    table = rep["tolerance"]
    assert table["tolerances"] == ["length/rod", "pressure/p", "stiffness/rod", "material/mu"]
    tip = {o["name"]: o for o in table["outputs"]}["tip.y"]
    L = rep["parameters"]["length/rod"]
    B = B0 + B1 * P
    delta = abs(tip["nominal"])
    parts = {"length/rod": 3 * delta / L * SIG_L, "pressure/p": delta * B1 / B * SIG_P, "stiffness/rod": delta * SIG_S,
             "material/mu": delta * B0 / B * SIG_MU}
    total = sum(v**2 for v in parts.values())
    assert tip["std_linear"] == pytest.approx(math.sqrt(total), rel=1e-6)
    assert [c["tolerance"] for c in tip["largest"]] == sorted(parts, key=parts.get, reverse=True)[:3]
    for c in tip["largest"]:
        assert c["share"] == pytest.approx(parts[c["tolerance"]] ** 2 / total, rel=1e-6)
    saved = loads_strict(open(rep["files"]["json"]).read())
    assert saved["report"]["tolerance"] == table
    assert main(["design", spec_file, "--steps", "1", "--json", "--no-progress", "--no-tolerances",
                 "--out", str(out)]) in (0, 1)
    assert "tolerance" not in loads_strict(capsys.readouterr().out)


def test_a_design_with_a_bad_tolerance_section_is_refused_before_it_runs(tmp_path, capsys):
    d = spec_dict([{"key": "length/*", "sigma": "-1 mm"}], n=4)
    p = tmp_path / "bad.json"
    p.write_text(json.dumps(d))
    t0 = time.monotonic()
    assert main(["design", str(p), "--no-progress", "--out", str(tmp_path)]) == 2
    assert "spec.tolerances[0].sigma must be >= 0" in capsys.readouterr().err and time.monotonic() - t0 < 5
