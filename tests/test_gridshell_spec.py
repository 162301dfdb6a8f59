"""Gridshell design specs (``jaxdeploy.design.gridshell_spec``): the shipped example parses, every
bad field is refused naming it (fast); the example runs and writes its files (slow)."""

import json
import os

import pytest

from jaxdeploy.design.gridshell_spec import parse_gridshell_spec

HERE = os.path.join(os.path.dirname(__file__), "..", "design_examples")


def _doc():
    with open(os.path.join(HERE, "gridshell_mesh.json")) as fh:
        return json.load(fh)


def test_shipped_spec_parses():
    spec = parse_gridshell_spec(_doc(), HERE)
    assert os.path.exists(spec["target"]["file"]) and spec["cells"] == 5 and spec["step"] is None
    assert spec["supplies"] == "family" and spec["pressure"] == {"s0": 5e4, "s1": 5e4}
    assert spec["correction"] == {"iterations": 10} and spec["shell_ratio"] == 1.75


@pytest.mark.parametrize("edit, field", [
    ({"kind": "planar"}, "spec.kind"),
    ({"target": {"file": "nope.obj"}}, "spec.target.file"),
    ({"target": {"builtin": "torus"}}, "spec.target.builtin"),
    ({"target": {"file": "gridshell_dome.obj", "builtin": "hemisphere"}}, "spec.target"),
    ({"target": {"file": "gridshell_dome.obj", "colour": 1}}, "spec.target has unknown keys"),
    ({"net": {"cells": 6, "step": 0.1}}, "spec.net"),
    ({"net": {"cells": 1}}, "spec.net.cells"),
    ({"net": {"step": -0.1}}, "spec.net.step"),
    ({"supplies": "rod"}, "spec.supplies"),
    ({"pressure": {"s0": 1.0}}, "spec.pressure"),
    ({"shell": {"radius": 0}}, "spec.shell.radius"),
    ({"correction": {"iterations": 0}}, "spec.correction.iterations"),
    ({"apex": [0.0]}, "spec.apex"),
    ({"groups": {}}, "spec has unknown keys"),
])
def test_bad_fields_are_named(edit, field):
    doc = {**_doc(), **edit}
    with pytest.raises(ValueError, match=field.replace(".", r"\.")):
        parse_gridshell_spec(doc, HERE)


@pytest.mark.slow
def test_shipped_spec_runs_and_writes_its_files(tmp_path):
    from jaxdeploy.apps.examples.gridshell_spec import run_gridshell_spec

    doc = {**_doc(), "net": {"cells": 3}, "correction": {"iterations": 3}}
    rep = run_gridshell_spec(parse_gridshell_spec(doc, HERE), str(tmp_path))
    s = rep["surface"]
    assert rep["deployed"]["converged"] and s["rms_after"] <= s["rms_before"]
    for f in ("cut_list.csv", "rods.csv", "flat_pattern.svg", "anchors.csv", "deployed.obj", "deployed.json",
              "viewer.html"):
        assert (tmp_path / f).stat().st_size > 0, f
