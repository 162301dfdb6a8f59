"""``jaxdeploy deploy-path``: the frames JSON, the figure and the animation; invalid input."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from jaxdeploy.apps.cli import main
from jaxdeploy.rods.planar.scene import Element, PointLoad, Scene, Supply, Support
from jaxdeploy.rods.scenes.three_point import DEFAULT_LAW


def _column_file(tmp_path):
    L = 0.175
    sc = Scene([Element("c", L, "P", DEFAULT_LAW)], [Supply("P", 0.0)],
               supports=[Support("A", "pinned", "c", 0.0, (0.0, 0.0)), Support("B", "roller", "c", 1.0, (L, 0.0), 0.0)],
               loads=[PointLoad("F", "c", 1.0, (-0.05, 0.0))])
    path = tmp_path / "column.json"
    sc.save(path)
    return path


@pytest.mark.slow  # 10 s: the path itself is covered by tests/test_rods_path.py in the default run
def test_deploy_path_scene_file_writes_frames_figure_and_gif(tmp_path, capsys):
    scene = _column_file(tmp_path)
    out = tmp_path / "path"
    code = main(["deploy-path", str(scene), "--frames", "4", "--n-segments", "16", "--inflation-steps", "60",
                 "--fluctuation", "0", "--out", str(out), "--json"])
    assert code == 0
    printed = json.loads(capsys.readouterr().out)
    saved = json.loads((out / "path_frames.json").read_text())
    assert printed["schema"] == saved["schema"] == "jaxdeploy.deploy-path/1"
    assert len(saved["frames"]) == 4 and "nodes_m" in saved["frames"][0] and "nodes_m" not in printed["frames"][0]
    fr = saved["frames"][-1]
    assert fr["converged"] and fr["stable"] and math.isclose(fr["lengths"]["c"], 0.175, rel_tol=1e-12)
    vols = [f["volume"] for f in saved["frames"]]
    assert vols[0] == 0.0 and np.all(np.diff(vols) > 0)
    assert isinstance(saved["bifurcations"], list) and isinstance(saved["snaps"], list)
    assert (out / "path_frames.png").stat().st_size > 10_000
    gif = out / "path.gif"
    assert gif.read_bytes()[:6] in (b"GIF89a", b"GIF87a")


def test_deploy_path_rejects_bad_input(tmp_path, capsys):
    assert main(["deploy-path", "wing", "--frames", "1"]) == 2
    err = capsys.readouterr().err
    assert "--frames must be an integer >= 2" in err and len(err.strip().splitlines()) == 1
    assert main(["deploy-path", str(tmp_path / "nope.json")]) == 2
    assert "SCENE must be 'wing' or a scene JSON file" in capsys.readouterr().err
    assert main(["deploy-path", "wing", "--weight", "-1"]) == 2
    assert "--weight must be >= 0" in capsys.readouterr().err
