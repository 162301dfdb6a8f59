"""Property-based checks of the 3D scenes (``rods.scene3d``) and the Chebyshev nets
(``rods.nets``). Quick hypothesis profile in the default run; ``JAXDEPLOY_FUZZ=thorough`` for
more examples.

Valid domain: a 3D scene survives its JSON exactly and assembles; a Chebyshev net on a cap or
paraboloid has every edge of length ``step`` (the net's defining property, measured from the
points, not taken from the construction), crossing angles inside (0, pi), points on the
surface. Invalid input: a ``ValueError`` naming the field, before any tracing; each table
entry is one class of bad input.
"""

import json
import math
import os
import sys
import types

import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

sys.path.insert(0, os.path.dirname(__file__))
from _invalid_inputs import assert_named_value_error, edited  # noqa: E402

from jaxdeploy.rods.gridshell import nets as NT  # noqa: E402
from jaxdeploy.rods.spatial.scene import (  # noqa: E402
    Element3, JointSpec3, LoadSpec3, Scene3D, SupportSpec3, Supply3, assemble_scene3d)
from jaxdeploy.rods.core.stiffness import ConstantStiffness, LinearStiffness  # noqa: E402

THOROUGH = os.environ.get("JAXDEPLOY_FUZZ") == "thorough"
PROFILE = settings(max_examples=100 if THOROUGH else 8, deadline=None, derandomize=not THOROUGH,
                   suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
NET_PROFILE = settings(max_examples=30 if THOROUGH else 3, deadline=None, derandomize=not THOROUGH,
                       suppress_health_check=[HealthCheck.too_slow])

vec = st.tuples(*[st.floats(-1.0, 1.0)] * 3)


@st.composite
def scenes3d(draw):
    """1-3 polyline elements from a common origin, joined there (ball or rigid), the first
    clamped, optional lengths, curvature, weight and a load: every valid field drawn."""
    n = draw(st.integers(1, 3))
    law = LinearStiffness(draw(st.floats(1e-4, 1e-2)), draw(st.floats(0.0, 1e-8)))
    els = []
    for i in range(n):
        k = draw(st.integers(1, 3))
        d = np.array(draw(st.tuples(st.floats(0.2, 1.0), st.floats(-1.0, 1.0), st.floats(-1.0, 1.0))))
        d = np.roll(d, i)
        pts = [tuple(float(x) for x in j * 0.1 * d) for j in range(k + 1)]
        els.append(Element3(f"e{i}", pts, "p", law,
                            lengths=draw(st.none() | st.floats(0.05, 0.3)),
                            curvature=draw(st.none() | vec), weight=draw(st.none() | st.floats(0.0, 1.0))))
    joints = [JointSpec3("j", draw(st.sampled_from(["ball", "rigid"])), [(f"e{i}", 0) for i in range(n)])] if n > 1 \
        else []
    t = np.asarray(els[0].points[1]) - np.asarray(els[0].points[0])
    supports = [SupportSpec3("c", "clamped", "e0", 0, (0.0, 0.0, 0.0), tangent=tuple(t))]
    loads = [LoadSpec3("f", f"e{n - 1}", int(els[-1].points.shape[0] - 1), draw(vec))]
    return Scene3D(els, [Supply3("p", draw(st.floats(0.0, 2e5)))], joints, supports, loads)


@PROFILE
@given(scene=scenes3d())
def test_scene3d_json_round_trip_is_exact_and_assembles(scene, tmp_path_factory):
    path = tmp_path_factory.mktemp("fuzz3d") / "s.json"
    scene.save(path)
    text = path.read_text()
    assert "NaN" not in text and "Infinity" not in text
    back = Scene3D.load(path)
    assert back.to_dict() == scene.to_dict()
    model = assemble_scene3d(back, segments=2)
    assert model is not None


_LAW = ConstantStiffness(1e-3)
_PTS = [(0.0, 0.0, 0.0), (0.1, 0.0, 0.0)]


def _el(**kw):
    base = dict(name="e", points=_PTS, supply="p", law=_LAW)
    base.update(kw)
    return lambda: Element3(**base)


def _sup(**kw):
    base = dict(name="c", kind="clamped", element="e", node=0, position=(0, 0, 0), tangent=(1, 0, 0))
    base.update(kw)
    return lambda: SupportSpec3(**base)


def _scene3d_dict(**change):
    d = {"elements": [{"name": "e", "points": [[0, 0, 0], [0.1, 0, 0]], "supply": "p",
                       "law": {"kind": "constant", "value": 1e-3}},
                      {"name": "g", "points": [[0, 0, 0], [0, 0.1, 0]], "supply": "p",
                       "law": {"kind": "constant", "value": 1e-3}}],
         "supplies": [{"name": "p", "pressure": 0.0}],
         "joints": [{"name": "j", "kind": "ball", "members": [["e", 0], ["g", 0]]}],
         "supports": [{"name": "c", "kind": "clamped", "element": "e", "node": 0, "position": [0, 0, 0],
                       "tangent": [1, 0, 0]}],
         "loads": [{"name": "f", "element": "g", "node": 1, "force": [0, 0, -1e-3]}]}
    d = edited(d, change)
    return lambda: Scene3D.from_dict(d)


SCENE3D_INVALID = [
    ("element name empty", _el(name=""), "Element.name"),
    ("element name number", _el(name=7), "Element.name"),
    ("element one point", _el(points=[(0, 0, 0)]), "points"),
    ("element planar points", _el(points=[(0, 0), (1, 0)]), "points"),
    ("element points nan", _el(points=[(0, 0, 0), (math.nan, 0, 0)]), "points"),
    ("element points strings", _el(points=[("0", "0", "0"), ("1", "0", "0")]), "points"),
    ("element coincident points", _el(points=[(0, 0, 0), (0, 0, 0)]), "distinct"),
    ("element law not a law", _el(law=1e-3), "law"),
    ("element supply empty", _el(supply=""), "supply"),
    ("element lengths zero", _el(lengths=0.0), "lengths"),
    ("element lengths wrong count", _el(lengths=[0.1, 0.1, 0.1]), "lengths"),
    ("element normal 2-vector", _el(normal=(0, 1)), "normal"),
    ("element normal zero", _el(normal=(0, 0, 0)), "normal"),
    ("element curvature inf", _el(curvature=(0, 0, math.inf)), "curvature"),
    ("element weight negative", _el(weight=-1.0), "weight"),
    ("supply pressure nan", lambda: Supply3("p", math.nan), "pressure"),
    ("supply pressure string", lambda: Supply3("p", "1e5"), "pressure"),
    ("joint kind unknown", lambda: JointSpec3("j", "weld", [("e", 0), ("g", 0)]), "kind"),
    ("joint one member", lambda: JointSpec3("j", "ball", [("e", 0)]), "members"),
    ("joint member not a pair", lambda: JointSpec3("j", "ball", ["e", "g"]), "member"),
    ("joint member node negative", lambda: JointSpec3("j", "ball", [("e", -1), ("g", 0)]), "node"),
    ("joint member node float", lambda: JointSpec3("j", "ball", [("e", 0.0), ("g", 0)]), "node"),
    ("joint member node bool", lambda: JointSpec3("j", "ball", [("e", True), ("g", 0)]), "node"),
    ("joint scissor on one element", lambda: JointSpec3("j", "scissor", [("e", 0), ("e", 1)]), "scissor"),
    ("support kind unknown", _sup(kind="slider"), "kind"),
    ("support clamped without tangent", _sup(tangent=None), "tangent"),
    ("support clamped zero tangent", _sup(tangent=(0, 0, 0)), "tangent"),
    ("support roller without axis", _sup(kind="roller", tangent=None), "axis"),
    ("support roller zero axis", _sup(kind="roller", tangent=None, axis=(0, 0, 0)), "axis"),
    ("support position nan", _sup(position=(0, math.nan, 0)), "position"),
    ("support node string", _sup(node="0"), "node"),
    ("load force 2-vector", lambda: LoadSpec3("f", "e", 1, (0, 1)), "force"),
    ("load force inf", lambda: LoadSpec3("f", "e", 1, (0, 0, math.inf)), "force"),
    ("json dangling supply", _scene3d_dict(elements__0__supply="q"), "supply 'q'"),
    ("json dangling joint element", _scene3d_dict(joints__0__members__1__0="z"), "'z'"),
    ("json node out of range", _scene3d_dict(loads__0__node=5), "out of range"),
    ("json duplicate element", _scene3d_dict(elements__1__name="e"), "duplicate element"),
    ("json unsupported group", _scene3d_dict(joints=[]), "no support"),
    ("json unknown field", _scene3d_dict(elements__0__colour="red"), "unknown fields"),
    ("json unknown section", _scene3d_dict(ties=[]), "unknown sections"),
    ("json nonpositive stiffness at assembly",
     lambda: assemble_scene3d(_scene3d_dict(elements__0__law={"kind": "linear", "offset": -1.0, "slope": 0.0})()),
     "stiffness"),
    ("assemble not a Scene3D", lambda: assemble_scene3d({"elements": []}), "scene"),
    ("assemble segments zero", lambda: assemble_scene3d(_scene3d_dict()(), segments=0), "segments"),
    ("assemble segments float", lambda: assemble_scene3d(_scene3d_dict()(), segments=2.0), "segments"),
]


# ---------------------------------------------------------------------------------------
# Chebyshev nets
@NET_PROFILE
@given(radius=st.floats(0.1, 2.0), cells=st.integers(2, 9) if THOROUGH else st.just(4),  # quick: test_rods_nets' compile
       kind=st.sampled_from(["hemisphere", "paraboloid"] if THOROUGH else ["hemisphere"]),  # one compile, quick
       aspect=st.floats(0.3, 1.0))
def test_chebyshev_net_edges_have_the_step_length(radius, cells, kind, aspect):
    surface = NT.hemisphere(radius) if kind == "hemisphere" else NT.paraboloid(radius, aspect * radius)
    step = NT.step_for_cells(surface, cells)
    assert math.isfinite(step) and step > 0
    net = NT.chebyshev_net(surface, step)
    P = np.asarray(net.points)
    assert np.isfinite(P).all() and net.n_joints >= 5
    lengths = np.linalg.norm(P[net.edges[:, 1]] - P[net.edges[:, 0]], axis=1)
    np.testing.assert_allclose(lengths, step, rtol=1e-9)
    ang = np.asarray(net.crossing_angle)
    assert np.all((ang > 0) & (ang < math.pi))
    level = np.asarray(NT._surfaces.levels(surface, jnp.asarray(net.uv)))
    assert np.all(level <= 1e-9)  # every joint inside the domain
    # points lie on the surface: the stored position is the surface at the stored parameters
    np.testing.assert_allclose(np.asarray(NT._surfaces.points(surface, jnp.asarray(net.uv))), P, atol=1e-12)


_HEMI = NT.hemisphere(0.25)
NETS_INVALID = [
    ("hemisphere radius zero", lambda: NT.hemisphere(0.0), "radius"),
    ("hemisphere radius nan", lambda: NT.hemisphere(math.nan), "radius"),
    ("hemisphere radius string", lambda: NT.hemisphere("0.25"), "radius"),
    ("spherical cap height zero", lambda: NT.spherical_cap(0.25, 0.0), "height"),
    ("spherical cap height above the sphere", lambda: NT.spherical_cap(0.25, 0.6), "height"),
    ("spherical cap radius negative", lambda: NT.spherical_cap(-0.25, 0.1), "radius"),
    ("ellipsoid axes two", lambda: NT.ellipsoid_cap((1.0, 1.0), 0.5), "axes"),
    ("ellipsoid axis zero", lambda: NT.ellipsoid_cap((1.0, 0.0, 1.0), 0.5), "axes"),
    ("ellipsoid height inf", lambda: NT.ellipsoid_cap((1.0, 1.0, 1.0), math.inf), "height"),
    ("paraboloid height negative", lambda: NT.paraboloid(0.25, -0.1), "height"),
    ("paraboloid radius inf", lambda: NT.paraboloid(math.inf, 0.1), "radius"),
    ("paraboloid radius bool", lambda: NT.paraboloid(True, 0.1), "radius"),
    ("cylinder radius zero", lambda: NT.cylinder(0.0, 0.1, 0.1), "radius"),
    ("cylinder half arc nan", lambda: NT.cylinder(0.2, math.nan, 0.1), "half_arc"),
    ("cylinder half length negative", lambda: NT.cylinder(0.2, 0.1, -0.1), "half_length"),
    ("height surface not callable", lambda: NT.HeightSurface(3.0, lambda x, y: x), "height"),
    ("height surface boundary not callable", lambda: NT.HeightSurface(lambda x, y: x, None), "boundary"),
    ("height surface apex nan", lambda: NT.HeightSurface(lambda x, y: x, lambda x, y: x, (math.nan, 0)), "apex"),
    ("parametric point not callable", lambda: NT.ParametricSurface("sphere", lambda u, v: u), "point"),
    ("parametric generators parallel",
     lambda: NT.ParametricSurface(lambda u, v: u, lambda u, v: u, generators=((1, 0), (2, 0))), "generators"),
    ("parametric generators nan",
     lambda: NT.ParametricSurface(lambda u, v: u, lambda u, v: u, generators=((math.nan, 0), (0, 1))), "generators"),
    ("net surface not a surface", lambda: NT.chebyshev_net("hemisphere", 0.05), "surface"),
    ("net step zero", lambda: NT.chebyshev_net(_HEMI, 0.0), "step"),
    ("net step nan", lambda: NT.chebyshev_net(_HEMI, math.nan), "step"),
    ("net step string", lambda: NT.chebyshev_net(_HEMI, "0.05"), "step"),
    ("net min angle negative", lambda: NT.chebyshev_net(_HEMI, 0.05, min_angle=-0.1), "min_angle"),
    ("net min angle right", lambda: NT.chebyshev_net(_HEMI, 0.05, min_angle=math.pi / 2), "min_angle"),
    ("net max steps one", lambda: NT.chebyshev_net(_HEMI, 0.05, max_steps=1), "max_steps"),
    ("net max steps float", lambda: NT.chebyshev_net(_HEMI, 0.05, max_steps=100.0), "max_steps"),
    ("net max steps bool", lambda: NT.chebyshev_net(_HEMI, 0.05, max_steps=True), "max_steps"),
    ("cells one", lambda: NT.step_for_cells(_HEMI, 1), "cells"),
    ("cells float", lambda: NT.step_for_cells(_HEMI, 4.0), "cells"),
    ("cells bool", lambda: NT.step_for_cells(_HEMI, True), "cells"),
    ("generator two", lambda: NT.step_for_cells(_HEMI, 4, generator=2), "generator"),
    ("step_for_cells not a surface", lambda: NT.step_for_cells(None, 4), "surface"),
]

# ---------------------------------------------------------------------------------------
# 3D contact: the scene's `contact` section, element radii, assembly options, report and refresh
_C3D = {"elements": [{"name": "e", "points": [[0, 0, 0], [0.1, 0, 0]], "supply": "p",
                      "law": {"kind": "constant", "value": 1e-3}, "radius": 0.005},
                     {"name": "g", "points": [[0.05, -0.05, 0.02], [0.05, 0.05, 0.02]], "supply": "p",
                      "law": {"kind": "constant", "value": 1e-3}, "radius": 0.005}],
        "supplies": [{"name": "p", "pressure": 0.0}],
        "supports": [{"name": "c", "kind": "clamped", "element": "e", "node": 0, "position": [0, 0, 0],
                      "tangent": [1, 0, 0]},
                     {"name": "d", "kind": "clamped", "element": "g", "node": 0, "position": [0.05, -0.05, 0.02],
                      "tangent": [0, 1, 0]}],
        "contact": [{"name": "touch", "kind": "elements"},
                    {"name": "floor", "kind": "plane", "point": [0, 0, -0.05], "normal": [0, 0, 1]}]}


def _c3d(edit=lambda d: None):
    def make():
        d = json.loads(json.dumps(_C3D))
        edit(d)
        return Scene3D.from_dict(d)
    return make


def _c3d_item(i, **change):
    return _c3d(lambda d: d["contact"][i].update(change))


def _c3d_pop(i, key):
    return _c3d(lambda d: d["contact"][i].pop(key))


def _c3d_element(**change):
    return _c3d(lambda d: d["elements"][0].update(change))


def _c3d_no_radius(d):
    for e in d["elements"]:
        e.pop("radius")


def _c3d_model(contact=True):
    d = json.loads(json.dumps(_C3D))
    if not contact:
        d.pop("contact")
    return assemble_scene3d(Scene3D.from_dict(d), 2)


def _c3d_eq(nodes=None, forces=None, model=None):
    """A stand-in for ``Equilibrium`` with the two fields the report reads (no solve compiled)."""
    m = model or _c3d_model()
    return types.SimpleNamespace(nodes=np.zeros((m.n_nodes, 3)) if nodes is None else nodes,
                                 contact_forces=np.zeros(m.n_contacts) if forces is None else forces)


def _report(eq_of_model):
    from jaxdeploy.rods.spatial import contact_report3
    return lambda: contact_report3(_c3d_model(), eq_of_model(_c3d_model()))


def _refresh(eq_of_model, margin=None):
    from jaxdeploy.rods.spatial import refresh_contact3
    return lambda: refresh_contact3(_c3d_model(), eq_of_model(_c3d_model()), margin=margin)


CONTACT3D_INVALID = [
    ("kind unknown", _c3d_item(0, kind="glue"), "kind"),
    ("name empty", _c3d_item(0, name=""), "name"),
    ("name a number", _c3d_item(0, name=3), "name"),
    ("elements a string", _c3d_item(0, elements="e"), "elements"),
    ("elements empty", _c3d_item(0, elements=[]), "elements"),
    ("elements repeated", _c3d_item(0, elements=["e", "e"]), "elements"),
    ("elements unknown", _c3d_item(0, elements=["e", "z"]), "'z'"),
    ("elements numbers", _c3d_item(0, elements=[0, 1]), "elements"),
    ("radius negative", _c3d_item(0, radius=-0.01), "radius"),
    ("radius zero", _c3d_item(0, radius=0.0), "radius"),
    ("radius nan", _c3d_item(0, radius=math.nan), "radius"),
    ("radius string", _c3d_item(0, radius="0.01"), "radius"),
    ("radius a vector", _c3d_item(0, radius=[0.01, 0.01]), "radius"),
    ("exclusion negative", _c3d_item(0, exclusion=-1.0), "exclusion"),
    ("exclusion nan", _c3d_item(0, exclusion=math.nan), "exclusion"),
    ("exclusion a vector", _c3d_item(0, exclusion=[1.0, 2.0]), "exclusion"),
    ("exclusion string", _c3d_item(0, exclusion="2"), "exclusion"),
    ("plane without point", _c3d_pop(1, "point"), "point"),
    ("plane without normal", _c3d_pop(1, "normal"), "normal"),
    ("plane point a 2-vector", _c3d_item(1, point=[0, 0], normal=[0, 1]), "3-vector"),
    ("plane point and normal of different sizes", _c3d_item(1, point=[0, 0, 0], normal=[0, 1]), "components"),
    ("plane normal zero", _c3d_item(1, normal=[0, 0, 0]), "normal"),
    ("plane normal nan", _c3d_item(1, normal=[0, 0, math.nan]), "normal"),
    ("plane point inf", _c3d_item(1, point=[0, 0, math.inf]), "point"),
    ("plane point strings", _c3d_item(1, point=["0", "0", "0"]), "point"),
    ("elements item with a plane point", _c3d_item(0, point=[0, 0, 0], normal=[0, 0, 1]), "plane"),
    ("element radius negative", _c3d_element(radius=-0.005), "radius"),
    ("element radius nan", _c3d_element(radius=math.nan), "radius"),
    ("element radius string", _c3d_element(radius="0.005"), "radius"),
    ("element radius bool", _c3d_element(radius=True), "radius"),
    ("no radius anywhere", _c3d(_c3d_no_radius), "needs a radius"),
    ("unknown field", _c3d_item(0, friction=0.3), "unknown fields"),
    ("missing kind", _c3d_pop(0, "kind"), "kind"),
    ("names repeated", _c3d_item(1, name="touch"), "duplicate contact"),
    ("item not an object", _c3d(lambda d: d["contact"].append("wall")), "contact[2]"),
    ("section not a list", _c3d(lambda d: d.__setitem__("contact", {"name": "x"})), "contact"),
    ("Scene3D item not a Contact", lambda: Scene3D(_c3d()().elements, _c3d()().supplies, supports=_c3d()().supports,
                                                  contact=["wall"]), "Scene3D.contact[0]"),
    ("shapes of the wrong shape",
     lambda: assemble_scene3d(_c3d()(), 2, contact_shapes=[np.zeros((3, 3))]), "contact_shapes[0]"),
    ("shapes nan", lambda: assemble_scene3d(_c3d()(), 2, contact_shapes=[np.full((6, 3), np.nan)]), "contact_shapes[0]"),
    ("shapes not numbers", lambda: assemble_scene3d(_c3d()(), 2, contact_shapes="x"), "contact_shapes[0]"),
    ("margin negative", lambda: assemble_scene3d(_c3d()(), 2, contact_margin=-1.0), "contact_margin"),
    ("margin nan", lambda: assemble_scene3d(_c3d()(), 2, contact_margin=math.nan), "contact_margin"),
    ("contact options without contact", lambda: assemble_scene3d(_c3d(lambda d: d.pop("contact"))(), 2,
                                                                 contact_margin=0.01), "declares no contact"),
    ("report on a model without contact",
     lambda: __import__("jaxdeploy.rods.spatial", fromlist=["x"]).contact_report3(
         _c3d_model(False), _c3d_eq(model=_c3d_model(False))), "declares no contact"),
    ("report on a non-model", lambda: __import__("jaxdeploy.rods.spatial", fromlist=["x"]).contact_report3(
        "m", _c3d_eq()), "SpatialModel"),
    ("report of a non-equilibrium", _report(lambda m: np.zeros(3)), "Equilibrium"),
    ("report of another model's state", _report(lambda m: _c3d_eq(nodes=np.zeros((4, 3)), forces=np.zeros(2),
                                                                  model=m)), "this model"),
    ("report of nan nodes", _report(lambda m: _c3d_eq(nodes=np.full((m.n_nodes, 3), np.nan), model=m)), "eq.nodes"),
    ("refresh margin negative", _refresh(lambda m: _c3d_eq(model=m), margin=-1.0), "contact_margin"),
    ("refresh of nan nodes", _refresh(lambda m: _c3d_eq(nodes=np.full((m.n_nodes, 3), np.inf), model=m)), "eq.nodes"),
    ("refresh of a non-equilibrium", _refresh(lambda m: {"nodes": 1}), "Equilibrium"),
]


TABLES = {"3D scenes": SCENE3D_INVALID, "nets": NETS_INVALID, "3D contact": CONTACT3D_INVALID}
ALL_INVALID = [(family, *case) for family, table in TABLES.items() for case in table]


@pytest.mark.parametrize("family,name,make,field", ALL_INVALID, ids=[f"{c[0]}: {c[1]}" for c in ALL_INVALID])
def test_invalid_input_is_a_named_value_error(family, name, make, field):
    assert_named_value_error(name, make, field)


def test_scene3d_file_faults(tmp_path):
    (tmp_path / "dir.json").mkdir()
    (tmp_path / "nan.json").write_text('{"elements": [], "supplies": [{"name": "p", "pressure": NaN}]}')
    (tmp_path / "bin.json").write_bytes(b"\xff\xfe")
    (tmp_path / "cut.json").write_text(json.dumps({"elements": [{"name": "e"}]})[:20])
    for name, words in (("none.json", "does not exist"), ("dir.json", "folder"), ("nan.json", "NaN"),
                        ("bin.json", "cannot be read"), ("cut.json", "not valid JSON")):
        with pytest.raises(ValueError, match=words):
            Scene3D.load(tmp_path / name)
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(ValueError, match="cannot write"):
        _scene3d_dict()().save(blocker / "s.json")
