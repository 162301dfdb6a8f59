"""Scene description: validation before tracing, JSON round trip, declared effects."""


import numpy as np
import pytest

from jaxdeploy.rods.planar.discrete import assemble
from jaxdeploy.rods.planar.scene import Element, Joint, PointLoad, Scene, Supply, Support, Tie, Torque
from jaxdeploy.rods.core.stiffness import ConstantStiffness, LinearStiffness


def law():
    return LinearStiffness(1e-4, 1e-8)


def two_element_scene(**kw):
    els = [Element("a", 0.2, "p", law()), Element("b", 0.1, "p", law(), start=(0.2, 0.0), weight=kw.pop("weight", None))]
    return Scene(
        els, [Supply("p", 5e4)],
        joints=[Joint("j", kw.pop("kind", "rigid"), [("a", 1.0), ("b", 0.0)])],
        supports=[Support("c", "clamped", "a", 0.0, (0.0, 0.0))],
        loads=[PointLoad("f", "b", 1.0, (0.0, -0.01))],
        torques=[Torque("t", "a", 0.5, 1e-4)],
        ties=[Tie("m", ("a", 0.5), ("b", 1.0), 0.2)],
        **kw,
    )


def test_valid_scene_and_lookups():
    s = two_element_scene()
    assert s.element_names == ("a", "b")
    np.testing.assert_allclose(s.stiffness(), [1e-4 + 5e-4] * 2)
    assert s.element("b").length == pytest.approx(0.1)
    assert float(s.joints[0].offsets[1]) == 0.0  # default rigid offsets from the layout


def test_json_roundtrip(tmp_path):
    s = two_element_scene(weight=0.3)
    p = tmp_path / "scene.json"
    s.save(p)
    back = Scene.load(p)
    assert back.to_dict() == s.to_dict()
    assert back.elements[1].weight == pytest.approx(0.3)


@pytest.mark.parametrize(
    "text, match",
    [
        ("{not json", "not valid JSON"),
        ("[1, 2]", "JSON object"),
        ('{"elements": []}', "supplies"),
        ('{"elements": [], "supplies": [], "bogus": []}', "unknown sections"),
        ('{"elements": [{"name": "a"}], "supplies": []}', r"elements\[0\] is missing"),
        ('{"elements": [{"name": "a", "length": 1, "supply": "p", "law": {"kind": "nope"}}], "supplies": []}', "kind"),
        ('{"elements": [{"name": "a", "length": -1, "supply": "p", "law": {"kind": "constant", "value": 1}}],'
         ' "supplies": [{"name": "p", "pressure": 0}]}', "length"),
    ],
)
def test_malformed_json(tmp_path, text, match):
    p = tmp_path / "bad.json"
    p.write_text(text)
    with pytest.raises(ValueError, match=match):
        Scene.load(p)


def test_missing_file():
    with pytest.raises(ValueError, match="does not exist"):
        Scene.load("/nonexistent/scene.json")


def base(**over):
    d = dict(
        elements=[Element("a", 1.0, "p", ConstantStiffness(1.0))],
        supplies=[Supply("p", 0.0)],
        supports=[Support("c", "clamped", "a", 0.0, (0.0, 0.0))],
    )
    d.update(over)
    return d


@pytest.mark.parametrize(
    "build, match",
    [
        (lambda: Element("a", 0.0, "p", ConstantStiffness(1.0)), "length must be > 0"),
        (lambda: Element("a", 1.0, "p", ConstantStiffness(-1.0)), "value must be > 0"),
        (lambda: Scene(**base(elements=[Element("a", 1.0, "p", LinearStiffness(-1.0, 1e-5))],
                              supplies=[Supply("p", 1e4)])), r"stiffness B_eq\(P=10000.0 Pa\) must be > 0"),
        (lambda: Support("s", "clamped", "a", 1.5, (0, 0)), r"fraction must lie in \[0.0, 1.0\], got 1.5"),
        (lambda: Joint("j", "pinned", [("a", -0.1), ("b", 0.0)]), "fraction"),
        (lambda: Joint("j", "welded", [("a", 0.0), ("b", 0.0)]), "kind must be one of"),
        (lambda: Support("s", "sliding", "a", 0.0, (0, 0)), "kind must be one of"),
        (lambda: Scene(**base(joints=[Joint("j", "pinned", [("a", 1.0), ("zz", 0.0)])])), "element 'zz'"),
        (lambda: Scene(**base(elements=[Element("a", 1.0, "p", ConstantStiffness(1.0))] * 2)), "duplicate element"),
        (lambda: Scene(**base(loads=[PointLoad("c", "a", 1.0, (0, 1))])), "duplicate joint/support"),
        (lambda: Scene(**base(supplies=[Supply("q", 0.0)])), "supply 'p'"),
        (lambda: Scene(**base(elements=[Element("a", 1.0, "p", ConstantStiffness(1.0)),
                                        Element("b", 1.0, "p", ConstantStiffness(1.0))])), "disconnected"),
        (lambda: Scene(**base(supports=[Support("s", "pinned", "a", 0.0, (0, 0))])), "under-supported"),
        (lambda: Scene(**base(supports=[])), "under-supported: supports remove 0"),
        (lambda: Scene(**base(supports=[Support("s", "pinned", "a", 0.0, (0, 0)),
                                        Support("r", "roller", "a", 0.0, (0, 0))])), "under-supported"),
        (lambda: Tie("t", ("a", 0.0), ("b", 1.0), 0.0), "length must be > 0"),
        (lambda: PointLoad("f", "a", 1.0, (1.0, 2.0, 3.0)), "pair"),
        (lambda: assemble(Scene(**base()), 1), "n_segments"),
    ],
)
def test_bad_input_raises(build, match):
    with pytest.raises(ValueError, match=match):
        build()


def test_effects_declared_only():
    no_g = assemble(Scene(**base()), 4)
    assert no_g.effects == ("bending", "angle_springs", "supports")
    assert all(e.weight is None for e in no_g.scene.elements)
    s = two_element_scene(weight=0.1)
    m = assemble(s, 4)
    for name in ("gravity", "point_loads", "torques", "ties", "joints", "angle_springs"):
        assert name in m.effects
    assert "natural_curvature" not in m.effects
    curved = Scene(**base(elements=[Element("a", 1.0, "p", ConstantStiffness(1.0), curvature=0.5)]))
    assert "natural_curvature" in assemble(curved, 4).effects
    assert m.n_q == 2 * (4 + 2) + 1 and m.n_eq == 2 + 2 and m.n_y == m.n_q + m.n_eq + 1


def test_rigid_interior_joint_is_a_constraint():
    s = Scene([Element("a", 1.0, "p", ConstantStiffness(1.0)),
               Element("b", 0.5, "p", ConstantStiffness(1.0), start=(0.5, 0.0), angle=np.pi / 2)],
              [Supply("p", 0.0)], joints=[Joint("t", "rigid", [("a", 0.5), ("b", 0.0)])],
              supports=[Support("c", "clamped", "a", 0.0, (0.0, 0.0))])
    m = assemble(s, 4)
    assert "angle_constraints" in m.effects and len(m.hard) == 1 and len(m.springs) == 2
    assert float(s.joints[0].offsets[1]) == pytest.approx(np.pi / 2)


def test_rod_scene_cli(tmp_path, capsys):
    import json as _json

    from jaxdeploy.apps.cli import main
    from jaxdeploy.rods.scenes import cantilever_scene

    p = tmp_path / "cantilever.json"
    cantilever_scene((0.0, -1e-6), 0.5, 2e-3).save(p)
    rc = main(["rod-scene", str(p), "--n-segments", "32", "--json", "--no-plot"])
    out = _json.loads(capsys.readouterr().out)
    assert rc == 0 and out["converged"] and out["stable"]
    tip_y = out["elements"][0]["nodes_m"][-1][1]
    assert -tip_y == pytest.approx(1e-6 * 0.5**3 / (3 * 2e-3), rel=2e-3)
    bad = tmp_path / "bad.json"
    bad.write_text('{"elements": 3, "supplies": []}')
    assert main(["rod-scene", str(bad), "--json"]) == 2
    assert "must be a list" in capsys.readouterr().err


@pytest.mark.parametrize("literal", ["NaN", "Infinity", "-Infinity"])
def test_non_finite_literals_are_refused(tmp_path, literal):
    """Python's json accepts NaN/Infinity by default; a scene file may not carry them."""
    p = tmp_path / "nan.json"
    p.write_text('{"elements": [{"name": "a", "length": %s, "supply": "p", "law": {"kind": "constant", '
                 '"value": 1}}], "supplies": [{"name": "p", "pressure": 0}]}' % literal)
    with pytest.raises(ValueError, match=f"{literal} is not allowed"):
        Scene.load(p)


def test_folder_instead_of_file(tmp_path):
    with pytest.raises(ValueError, match="is a folder"):
        Scene.load(tmp_path)


def test_save_is_atomic_and_strict(tmp_path, monkeypatch):
    """A failing write leaves the old file intact and no temporary file behind."""
    import os

    from jaxdeploy.rods.scenes.elastica import cantilever_scene

    scene = cantilever_scene((0.0, -1.0))
    path = tmp_path / "scene.json"
    scene.save(path)
    before = path.read_text()

    def broken(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", broken)
    with pytest.raises(OSError, match="disk full"):
        scene.save(path)
    assert path.read_text() == before and sorted(p.name for p in tmp_path.iterdir()) == ["scene.json"]
    assert "NaN" not in before and Scene.load(path).to_dict() == scene.to_dict()
