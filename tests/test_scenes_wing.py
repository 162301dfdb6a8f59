"""Wing network (Fig. 1 analogue), three-point-bending scene and their CLI subcommands."""

import json

import numpy as np
import pytest

from jaxdeploy.apps.cli import main
from jaxdeploy.rods.planar.discrete import assemble
from jaxdeploy.rods.scenes.wing import DEFAULT_WING_LENGTHS, WING_ELEMENTS, wing_scene, wing_shapes


def test_wing_topology():
    s = wing_scene()
    assert len(s.elements) >= 8 and {j.kind for j in s.joints} == {"pinned", "rigid"}
    m = assemble(s, 4)
    assert "gravity" in m.effects and "ties" not in m.effects
    assert "ties" in assemble(wing_scene(membrane=True), 4).effects
    # a closed loop: more joint links than a tree of 8 elements would need
    links = sum(len(j.members) - 1 for j in s.joints)
    assert links > len(s.elements) - 1


@pytest.fixture(scope="module")
def shapes():
    return wing_shapes([2e4, 2e5], n_segments=8)


def test_wing_rises_with_pressure(shapes):
    nodes, ok, stable = shapes
    assert ok.all() and stable.all()
    tip_low, tip_high = nodes[0, 2, -1], nodes[1, 2, -1]
    assert tip_low[1] < tip_high[1] < 0  # sags under its weight, less when stiffer
    # inextensible: every element keeps its length
    seg = np.linalg.norm(np.diff(nodes, axis=2), axis=-1).sum(axis=-1)
    np.testing.assert_allclose(seg, np.broadcast_to(DEFAULT_WING_LENGTHS, seg.shape), rtol=1e-12)


def test_wing_lengths_are_arguments():
    L = np.array(DEFAULT_WING_LENGTHS) * 1.1
    s = wing_scene(lengths=L, pressures=np.linspace(1e4, 8e4, 8))
    np.testing.assert_allclose([float(e.length) for e in s.elements], L)
    assert [e.name for e in s.elements] == list(WING_ELEMENTS)
    with pytest.raises(ValueError, match="8 values"):
        wing_scene(lengths=[0.1] * 7)


@pytest.mark.slow
def test_wing_and_three_point_cli(capsys, tmp_path):
    rc = main(["wing", "--pressure", "5e4", "--n-segments", "8", "--json", "--out", str(tmp_path)])
    out = json.loads(capsys.readouterr().out)
    assert out["schema"] == "jaxdeploy.wing/1"
    assert rc == 0 and out["rows"][0]["converged"] and (tmp_path / "wing_network.png").exists()
    rc = main(["three-point", "--pressure", "5e4", "1e5", "--n-forces", "8", "--n-segments", "16",
               "--json", "--out", str(tmp_path)])
    out = json.loads(capsys.readouterr().out)
    assert out["schema"] == "jaxdeploy.three-point/1"
    assert rc == 0 and (tmp_path / "three_point_bending.png").exists()
    assert out["fit"]["slope_Nm2_per_Pa"] == pytest.approx(1e-8, rel=2e-2)
