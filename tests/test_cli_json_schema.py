"""Every JSON document the command line prints or writes is one strict JSON object whose first
key is ``"schema"`` (``"jaxdeploy.<name>/<version>"``): walked over every subcommand of the
parser, run in-process at the smallest useful size. A subcommand added without a case here
fails ``test_every_subcommand_is_walked``."""

import argparse
import json
import math

import pytest

from jaxdeploy.apps.cli import build_parser, main
from jaxdeploy.jsonio import loads_strict, schema_id, with_schema

SUBCOMMANDS = set(next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction)).choices)

#: subcommand -> (argv after the name, schema name); ``{tmp}`` is the test's folder.
CASES = {
    "bulge": (["--jm", "10", "--shell-ratio", "1.5", "2.46", "--json"], "bulge"),
    "deploy": (["--tubes", "2", "--steps", "20", "--json"], "deploy"),
    "three-point": (["--pressure", "5e4", "1e5", "--n-forces", "8", "--n-segments", "8", "--no-plot", "--json"],
                    "three-point"),
    "loop": (["--li-over-lo", "0.55", "--stiffness-ratio", "10", "--n-segments", "8", "--json"], "loop"),
    "wing": (["--pressure", "5e4", "--n-segments", "4", "--no-plot", "--json"], "wing"),
    "rod-scene": (["{tmp}/scene.json", "--n-segments", "32", "--no-plot", "--json"], "rod-scene"),  # test_rods_scene's
}
#: cheap enough for the default run (the others run under ``-m slow``; their default-run tests
#: in test_cli_bulge, test_inflation_cli, test_scenes_loop and test_scenes_wing check the stamp;
#: the rod-scene case shares test_rods_scene's compilation)
QUICK = {"rod-scene"}
#: subcommands whose JSON is checked in a slower or own test (a design run, the gridshell, the path) or that
#: write JSON files only (reproduce's report.json), or no JSON at all (figures).
SLOW = {"design", "gridshell", "deploy-path", "tolerance"}  # deploy-path: tests/test_cli_path.py; tolerance: tests/test_tolerance_cli.py
FILES_ONLY = {"reproduce"}
NO_JSON = {"master-curve", "pv"}


def test_every_subcommand_is_walked():
    assert SUBCOMMANDS == set(CASES) | SLOW | FILES_ONLY | NO_JSON


def _check_document(text, name):
    doc = loads_strict(text, name)  # refuses NaN / Infinity literals
    assert isinstance(doc, dict) and next(iter(doc)) == "schema", name
    assert doc["schema"] == schema_id(name) == f"jaxdeploy.{name}/1"
    json.loads(text, parse_float=lambda s: _finite(float(s)))
    return doc


def _finite(x):
    assert math.isfinite(x)
    return x


@pytest.fixture(scope="module")
def scene_file(tmp_path_factory):
    from jaxdeploy.rods.scenes import cantilever_scene

    tmp = tmp_path_factory.mktemp("schema")
    cantilever_scene((0.0, -1e-6), 0.5, 2e-3).save(tmp / "scene.json")
    return tmp


@pytest.mark.parametrize("command", [c if c in QUICK else pytest.param(c, marks=pytest.mark.slow)
                                     for c in sorted(CASES)])
def test_json_output_carries_its_schema_and_is_strict(command, scene_file, capsys):
    argv, name = CASES[command]
    argv = [a.replace("{tmp}", str(scene_file)) for a in argv]
    capsys.readouterr()
    assert main([command, *argv]) in (0, 1)
    doc = _check_document(capsys.readouterr().out, name)
    if command in ("loop", "wing"):
        assert set(doc) == {"schema", "rows"} and len(doc["rows"]) == 1
    if command == "bulge":  # Jm = 10 has no peak: the infinite pressures are null, documented
        assert doc["unconstrained"]["regime"] == "NO_PEAK" and doc["unconstrained"]["p_peak"] is None


def test_reproduce_report_json_carries_its_schema(tmp_path, monkeypatch, capsys):
    from jaxdeploy.apps.reproduce import registry

    broken = registry.Section("broken", "Broken", "none", "closed_forms:does_not_exist")
    monkeypatch.setattr(registry, "SECTIONS", (broken,) + registry.SECTIONS)
    assert main(["reproduce", "--out", str(tmp_path), "--only", "broken", "--no-progress"]) == 1
    doc = _check_document((tmp_path / "report.json").read_text(), "reproduce.report")
    assert doc["counts"]["fail"] == 1
    assert not list(tmp_path.glob(".*.tmp"))  # atomic writes leave no temporaries


def test_with_schema_is_the_one_stamp():
    assert with_schema("x", {"a": 1, "schema": "old"}) == {"schema": "jaxdeploy.x/1", "a": 1}
    assert list(with_schema("x", {"a": 1, "b": 2})) == ["schema", "a", "b"]
    assert with_schema("x", [1, 2]) == {"schema": "jaxdeploy.x/1", "rows": [1, 2]}
    for bad in ("", "a/b", 3):
        with pytest.raises(ValueError, match="schema name"):
            schema_id(bad)
    with pytest.raises(ValueError, match="dict or a list"):
        with_schema("x", 3.0)


@pytest.mark.slow
def test_gridshell_and_design_json_carry_their_schema(tmp_path, capsys):
    capsys.readouterr()
    assert main(["gridshell", "--cells", "2", "--json", "--out", str(tmp_path / "g")]) in (0, 1)
    _check_document(capsys.readouterr().out, "gridshell")
    _check_document((tmp_path / "g" / "gridshell.json").read_text(), "gridshell")
    assert main(["design", "design_examples/wing.json", "--steps", "1", "--json", "--no-progress",
                 "--out", str(tmp_path / "d")]) in (0, 1)
    rep = _check_document(capsys.readouterr().out, "design.report")
    _check_document(open(rep["files"]["json"]).read(), "design.result")
