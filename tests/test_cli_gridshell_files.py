"""``jaxdeploy gridshell --surface FILE``: bad files and options exit 2 with one line naming the
problem (fast), and the shipped mesh writes the fabrication files and the viewer (slow)."""

import json

import pytest

from jaxdeploy.apps.cli import main


def test_bad_surface_files_and_options_exit_2(tmp_path, capsys):
    empty = tmp_path / "empty.stl"
    empty.write_text("")
    for argv, word in (
        (["--surface", str(empty)], "empty"),
        (["--surface", str(tmp_path / "missing.obj")], "does not exist"),
        (["--surface", "torus"], "surface must be one of"),
        (["--surface", "hemisphere", "--units", "mm"], "--units applies to a surface file"),
        (["--surface", "hemisphere", "--step", "0.1", "--cells", "4"], "--step or --cells"),
        (["--surface", "design_examples/gridshell_dome.obj", "--units", "yd"], "units"),
    ):
        assert main(["gridshell", *argv, "--no-plot"]) == 2, argv
        err = capsys.readouterr().err.strip()
        assert word in err and len(err.splitlines()) == 1, (argv, err)


@pytest.mark.slow
def test_shipped_mesh_writes_fabrication_files_and_viewer(tmp_path, capsys):
    out = tmp_path / "dome"
    assert main(["gridshell", "--surface", "design_examples/gridshell_dome.obj", "--cells", "3", "--out", str(out),
                 "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["fit"]["max"] < 1e-5 and doc["net"]["degeneracy"]["margin_deg"] > 0
    for f in ("cut_list.csv", "rods.csv", "flat_pattern.svg", "anchors.csv", "deployed.obj", "deployed.json",
              "viewer.html", "gridshell.json"):
        assert (out / f).stat().st_size > 0, f
    assert doc["deployed"]["converged"]
