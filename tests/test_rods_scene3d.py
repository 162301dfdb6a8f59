"""Spatial scenes: strict JSON round trip, validation messages, assembly = direct assembly."""

import json

import numpy as np
import pytest

from jaxdeploy.rods import assemble as assemble_scene
from jaxdeploy.rods.spatial.scene import Element, Joint, PointLoad, Scene3D, Supply, Support
from jaxdeploy.rods.spatial import Joint3, Load3, Rod3, Support3, assemble
from jaxdeploy.rods.core.stiffness import ConstantStiffness, LinearStiffness


def _scene():
    return Scene3D(
        elements=[Element("a", [[0, 0, 0], [0.5, 0, 0], [1, 0, 0]], "p", LinearStiffness(0.01, 1e-6)),
                  Element("b", [[0.5, -0.5, 0], [0.5, 0, 0], [0.5, 0.5, 0]], "p", ConstantStiffness(0.02),
                           normal=(0, 0, 1), weight=0.1)],
        supplies=[Supply("p", 2e4)],
        joints=[Joint("x", "scissor", [("a", 1), ("b", 1)])],
        supports=[Support("s0", "clamped", "a", 0, [0, 0, 0], tangent=[1, 0, 0]),
                  Support("s1", "pinned", "b", 0, [0.5, -0.5, 0]),
                  Support("s2", "roller", "a", 2, [1, 0, 0], axis=[1, 0, 0])],
        loads=[PointLoad("f", "b", 2, [0, 0, -0.1])],
    )


def test_json_round_trip(tmp_path):
    s = _scene()
    path = tmp_path / "s.json"
    s.save(path)
    t = Scene3D.load(path)
    assert json.dumps(t.to_dict(), sort_keys=True) == json.dumps(s.to_dict(), sort_keys=True)


def test_assembly_matches_direct_assembly():
    m = assemble_scene(_scene(), n_segments=3)
    B_a = 0.01 + 1e-6 * 2e4
    rods = [Rod3([[0, 0, 0], [0.5, 0, 0], [1, 0, 0]], B_a),
            Rod3([[0.5, -0.5, 0], [0.5, 0, 0], [0.5, 0.5, 0]], 0.02, weight=0.1)]
    d = assemble(rods, [Support3("clamped", 0, 0, np.zeros(3), tangent=np.array([1.0, 0, 0])),
                        Support3("pinned", 1, 0, np.array([0.5, -0.5, 0])),
                        Support3("roller", 0, 2, np.array([1.0, 0, 0]), axis=np.array([1.0, 0, 0]))],
                 [Joint3("scissor", ((0, 1), (1, 1)))], [Load3(1, 2, np.array([0, 0, -0.1]))], n_segments=3)
    for f in ("h", "q_ref", "pair_B", "pair_C", "pair_len", "fixed_q", "fix_dir", "fix_val", "weight", "load_force"):
        np.testing.assert_allclose(np.asarray(getattr(m, f)), np.asarray(getattr(d, f)), rtol=1e-15)
    assert m.share_a == d.share_a and m.match_a == d.match_a
    assert set(m.effects) == {"bending", "twist", "gravity", "point_loads"}
    # B from the law at the supply pressure; C = (2/3) B
    np.testing.assert_allclose(np.asarray(m.pair_C)[:5], 2 / 3 * B_a, rtol=1e-14)


@pytest.mark.parametrize(
    "edit, match",
    [
        (lambda d: d.update(extra=[]), "unknown sections"),
        (lambda d: d["elements"][0].update(colour="red"), "unknown fields"),
        (lambda d: d["elements"][0].pop("supply"), "missing fields"),
        (lambda d: d["elements"][1].update(name="a"), "duplicate element"),
        (lambda d: d["elements"][0].update(supply="q"), "supply 'q'"),
        (lambda d: d["joints"][0].update(kind="glue"), "kind"),
        (lambda d: d["joints"][0].update(members=[["a", 1], ["b", 1], ["b", 2]]), "scissor"),
        (lambda d: d["joints"][0].update(members=[["a", 1], ["c", 1]]), "unknown element 'c'"),
        (lambda d: d["supports"][1].update(node=7), "out of range"),
        (lambda d: d["supports"][0].pop("tangent"), "needs a tangent"),
        (lambda d: d["loads"][0].update(force=[0, 0]), "3-vector"),
        (lambda d: d["elements"][0].update(points=[[0, 0, 0], [0, 0, float("nan")]]), "finite"),
        (lambda d: (d.update(joints=[]), d.update(supports=d["supports"][:1])), "no support"),
    ],
)
def test_validation(edit, match):
    d = _scene().to_dict()
    edit(d)
    with pytest.raises(ValueError, match=match):
        Scene3D.from_dict(d)


def test_load_rejects_bad_files(tmp_path):
    p = tmp_path / "bad.json"
    p.write_text("{not json")
    with pytest.raises(ValueError, match="not valid JSON"):
        Scene3D.load(p)
    with pytest.raises(ValueError, match="does not exist"):
        Scene3D.load(tmp_path / "missing.json")
    with pytest.raises(ValueError, match="is a folder"):
        Scene3D.load(tmp_path)
    p.write_text(json.dumps(_scene().to_dict())[:-1] + ', "extra": NaN}')  # refused while parsing
    with pytest.raises(ValueError, match="NaN is not allowed"):
        Scene3D.load(p)


def _cantilever(F=1e-3):
    """A straight clamped rod along x (B = 1 N m^2, L = 1 m) under a small tip load along -z."""
    return Scene3D(elements=[Element("rod", [[0, 0, 0], [1, 0, 0]], "p", ConstantStiffness(1.0), normal=(0, 0, 1))],
                   supplies=[Supply("p", 0.0)],
                   supports=[Support("clamp", "clamped", "rod", 0, [0, 0, 0], tangent=[1, 0, 0], normal=[0, 0, 1])],
                   loads=[PointLoad("tip", "rod", 1, [0, 0, -F])])


#: The keys of the planar ``rod-scene`` report (``jaxdeploy.apps.cli.rods``): a 3D file gets the same.
PLANAR_REPORT_KEYS = {"converged", "stable", "iterations", "residual_norm", "min_eigenvalue", "effects", "elements"}


@pytest.mark.slow
def test_rod_scene_cli_solves_a_3d_file(tmp_path, capsys):
    """``jaxdeploy rod-scene`` detects a 3D scene by its content and reports the planar report's
    keys; the tip deflection is the linear cantilever's ``F L^3 / (3 B)`` (small load: the
    geometric nonlinearity is ~1e-6 relative, the discretisation error O(n^-2))."""
    from jaxdeploy.apps.cli import main

    F = 1e-3
    _cantilever(F).save(tmp_path / "c.json")
    rc = main(["rod-scene", str(tmp_path / "c.json"), "--n-segments", "8", "--no-plot", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0 and out["converged"] and out["stable"] and out["min_eigenvalue"] > 0
    assert PLANAR_REPORT_KEYS <= set(out) and out["schema"].startswith("jaxdeploy.rod-scene/")
    X = np.asarray(out["elements"][0]["nodes_m"])
    assert X.shape == (9, 3) and out["elements"][0]["name"] == "rod"
    assert -X[-1, 2] == pytest.approx(F / 3.0, rel=2e-2)
    assert abs(X[-1, 1]) < 1e-12  # the load's plane


def test_rod_scene_cli_refuses_a_bad_3d_file(tmp_path, capsys):
    from _invalid_inputs import assert_cli_refused

    d = _cantilever().to_dict()
    d["supports"][0]["element"] = "beam"
    (tmp_path / "bad.json").write_text(json.dumps(d))
    assert_cli_refused(["rod-scene", str(tmp_path / "bad.json"), "--no-plot"], capsys, "beam")
    (tmp_path / "c.json").write_text(json.dumps(_cantilever().to_dict()))
    assert_cli_refused(["rod-scene", str(tmp_path / "c.json"), "--load-steps", "3", "--no-plot"], capsys,
                       "planar scenes only")
