"""``jaxdeploy reproduce``: the registry, the report, the plateau reading, and the quick run end to end."""

import json
import os
import pathlib
import re
import subprocess
import sys
import types

import numpy as np
import pytest

from jaxdeploy.apps.cli import build_parser
from jaxdeploy.apps.reproduce import SECTIONS, reproduce, select
from jaxdeploy.apps.reproduce import registry
from jaxdeploy.apps.reproduce._common import Row
from jaxdeploy.apps.reproduce.inflation import read_plateau

ROOT = pathlib.Path(__file__).resolve().parents[1]


def test_registry_entries_and_missing_panels():
    keys = [s.key for s in SECTIONS]
    assert len(keys) == len(set(keys))
    missing = {s.key: s.missing for s in SECTIONS if not s.available}
    assert missing == {}
    assert {s.key: s.builder for s in SECTIONS if s.quick_skip} == {"fig4": "gridshells:fig4",  # full run only
                                                                      "greenhill": "closed_forms:greenhill"}
    for s in SECTIONS:
        if s.available:  # every builder resolves to a function of the package
            module, func = s.builder.split(":")
            mod = __import__(f"jaxdeploy.apps.reproduce.{module}", fromlist=[func])
            assert callable(getattr(mod, func))
    with pytest.raises(ValueError, match="exactly one of builder or missing"):
        registry.Section("x", "t", "p")
    with pytest.raises(ValueError, match=r"unknown section\(s\) \['nope'\]; allowed"):
        select(["nope"])
    assert [s.key for s in select(["fig2c", "closed-end"])] == ["closed-end", "fig2c"]


def test_row_verdicts_are_checked():
    with pytest.raises(ValueError, match="verdict must be one of"):
        Row("c", "s", "v", "t", "ok")
    with pytest.raises(ValueError, match="needs an explanation"):
        Row("c", "s", "v", "t", "explained")


def test_cli_only_choices():
    parser = build_parser()
    args = parser.parse_args(["reproduce", "--out", "x", "--quick", "--only", "fig2c", "fig2d"])
    assert args.quick and args.only == ["fig2c", "fig2d"]
    with pytest.raises(SystemExit):
        parser.parse_args(["reproduce", "--only", "fig9"])


def test_read_plateau_on_a_known_trace():
    # a sawtooth plateau between nucleation at V = 1 and the cap at V = 9 (steps of 0.01)
    v = np.arange(0.0, 10.0 + 1e-9, 0.01)
    p = np.where(v < 1, 110.0 * v, 90.0 + 10.0 * ((v * 4) % 1.0))
    seq = types.SimpleNamespace(pressure=p[:, None], injected=v[:, None], nucleation_volume=np.array([1.0]),
                                cap_volume=np.array([9.0]))
    m = read_plateau(seq)
    w = p[(v > 1.01) & (v < 8.99)]
    assert m["mean"] == pytest.approx(w.mean()) and m["min"] == pytest.approx(w.min())
    assert m["max"] == pytest.approx(w.max()) and 99.0 < m["peaks"] <= 100.0
    seq.cap_volume = np.array([1.015])
    with pytest.raises(ValueError, match="plateau window holds"):
        read_plateau(seq)


def test_one_small_section_writes_files_and_a_self_contained_report(tmp_path):
    rep = reproduce(tmp_path, quick=True, only=["closed-end"], progress=False)
    run = [e for e in rep["sections"] if e["key"] == "closed-end"][0]
    assert run["error"] is None and run["seconds"] > 0
    for f in ("closed_end_tube.png", "closed_end_tube.svg", "closed_end_tube.csv", "report.md", "report.html",
              "report.json"):
        assert (tmp_path / f).stat().st_size > 0, f
    header = (tmp_path / "closed_end_tube.csv").read_text().splitlines()[0]
    assert header.split(",")[:2] == ["lambda1", "lambda2_closed_form"]
    assert rep["rows"] and all(r.verdict == "pass" for r in rep["rows"])
    md = (tmp_path / "report.md").read_text()
    html = (tmp_path / "report.html").read_text()
    for text in (md, html):
        assert "float64" in text and "jax" in text
    assert re.search(r'<img [^>]*src="data:image/png;base64,[A-Za-z0-9+/]{1000}', html)
    assert 'src="closed' not in html  # no external image
    assert f"{len(rep['rows'])} rows" in md
    assert json.loads((tmp_path / "report.json").read_text())["counts"]["pass"] == len(rep["rows"])


def test_a_failing_section_is_reported_not_skipped(tmp_path, monkeypatch):
    broken = registry.Section("broken", "Broken", "none", "closed_forms:does_not_exist")
    monkeypatch.setattr(registry, "SECTIONS", (broken,) + registry.SECTIONS)
    rep = reproduce(tmp_path, only=["broken"], progress=False)
    entry = rep["sections"][0]
    assert entry["key"] == "broken" and "AttributeError" in entry["error"]
    assert [r.verdict for r in rep["rows"]] == ["fail"]
    assert "**FAIL**" in (tmp_path / "report.md").read_text()


@pytest.mark.slow
def test_quick_run_passes_or_explains_every_row(tmp_path):
    # the command line, in its own process (as a user runs it: float64 on, standard dtype promotion)
    code = ("import sys; from jaxdeploy.apps.cli import main; "
            f"sys.exit(main(['reproduce', '--out', {str(tmp_path)!r}, '--quick', '--no-progress']))")
    env = dict(os.environ, PYTHONPATH=str(ROOT))  # the user's compilation cache: reruns are faster
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stdout + proc.stderr[-3000:]
    rep = json.loads((tmp_path / "report.json").read_text())
    assert not [e["key"] for e in rep["sections"] if e["error"]]
    assert not [(r["claim"], r["value"]) for r in rep["rows"] if r["verdict"] == "fail"]
    assert all(r["explanation"] for r in rep["rows"] if r["verdict"] == "explained")
    assert rep["counts"]["pass"] >= 25 and rep["counts"]["fail"] == 0
    expected = {"report.md", "report.html", "report.json"}
    for stem in ("closed_end_tube", "elastica", "fig1_wing", "fig2a_pv_shell_ratios", "fig2b_equal_areas",
                 "fig2c_master_curve", "fig2c_virtual_experiment", "fig2d_deployment", "fig3ab_three_point",
                 "fig3c_loop_shapes", "fig3d_loop_amplitude", "fig1_path_frames"):
        expected |= {f"{stem}.png", f"{stem}.svg", f"{stem}.csv"}
    assert expected <= {f for e in rep["sections"] for f in e["files"]} | {"report.md", "report.html", "report.json"}
    for f in expected:
        assert (tmp_path / f).stat().st_size > 0, f
    claims = " ".join(r["claim"] for r in rep["rows"])
    for needle in ("hoop stretch about 5.8", "about zero near R_s/R = 2", "about 100 kPa", "only one bare tube",
                   "all shelled tubes deploy", "B_eq linear in P", "longer inner element", "Euler load",
                   "closed-end tube", "independent equal-area", "Euler load located on a path"):
        assert needle in claims, needle
    assert "validation: " in proc.stdout and "missing: Fig. 4a-b" in proc.stdout
