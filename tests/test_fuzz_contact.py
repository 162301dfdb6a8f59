"""Property-based checks of the declared contact of planar scenes (``Scene.contact``,
``jaxdeploy.rods.planar.contact``, ``loop_sweep(contact_radius=...)``, ``jaxdeploy loop --contact``).
Quick hypothesis profile in the default run; ``JAXDEPLOY_FUZZ=thorough`` for more examples.

Valid domain: a scene with any contact items drawn survives its JSON exactly (strict) and
compiles the contact term exactly when it declares one; a cantilever pressed onto a ground
plane, reported converged, is re-checked independently of the solver: stationarity of the
Lagrangian from ``jax.grad`` of the energy and the Jacobians of the constraints and the
contact gaps, feasibility, unsmoothed complementarity, every node above the plane (from the
nodes themselves), and the plane's force against the linear closed form ``Q = F - 3 B h / L^3``
(tip held at the gap ``h``). Invalid input: a ``ValueError`` naming the field before any
tracing, or on the command line exit 2 with one line; each table entry is one class.
"""

import json
import math
import os
import sys

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

sys.path.insert(0, os.path.dirname(__file__))
from _invalid_inputs import (  # noqa: E402
    DELETE, assert_cli_refused, assert_named_value_error, edited)

from jaxdeploy.rods.planar import discrete as R  # noqa: E402
from jaxdeploy.rods.planar.contact import contact_report, element_gap, refresh_contact  # noqa: E402
from jaxdeploy.rods.planar.scene import Contact, Element, Joint, PointLoad, Scene, Supply, Support  # noqa: E402
from jaxdeploy.rods.scenes.loop import loop_scene, loop_sweep  # noqa: E402
from jaxdeploy.rods.planar.solve import solve  # noqa: E402
from jaxdeploy.rods.core.stiffness import ConstantStiffness  # noqa: E402

THOROUGH = os.environ.get("JAXDEPLOY_FUZZ") == "thorough"
PROFILE = settings(max_examples=100 if THOROUGH else 8, deadline=None, derandomize=not THOROUGH,
                   suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
SOLVE_PROFILE = settings(max_examples=60 if THOROUGH else 5, deadline=None, derandomize=not THOROUGH,
                         suppress_health_check=[HealthCheck.too_slow])

_LAW = ConstantStiffness(1e-3)
vec2 = st.tuples(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0))


@st.composite
def contact_scenes(draw):
    """Two jointed elements, each with or without its own radius, and 0 to 3 contact items of
    either kind (members, default radius, exclusion, plane point and normal drawn)."""
    radii = [draw(st.none() | st.floats(1e-4, 1e-2)) for _ in range(2)]
    els = [Element("a", 0.2, "p", _LAW, radius=radii[0]),
           Element("b", 0.1, "p", _LAW, start=(0.2, 0.0), radius=radii[1])]
    items = []
    for k in range(draw(st.integers(0, 3))):
        kind = draw(st.sampled_from(["elements", "plane"]))
        members = draw(st.none() | st.sampled_from([("a",), ("b",), ("a", "b"), ("b", "a")]))
        need = [r for e, r in zip("ab", radii) if members is None or e in members]
        radius = draw(st.floats(1e-4, 1e-2)) if any(r is None for r in need) else draw(st.none() | st.floats(1e-4, 1e-2))
        kw = dict(elements=members, radius=radius, exclusion=draw(st.floats(0.0, 5.0)))
        if kind == "plane":
            normal = draw(vec2.filter(lambda v: math.hypot(*v) > 1e-3))
            kw.update(point=(0.0, -0.5), normal=normal)
        items.append(Contact(f"c{k}", kind, **kw))
    return Scene(els, [Supply("p", 0.0)], joints=[Joint("j", "rigid", [("a", 1.0), ("b", 0.0)])],
                 supports=[Support("s", "clamped", "a", 0.0, (0.0, 0.0))], contact=items)


@PROFILE
@given(scene=contact_scenes())
def test_contact_scene_json_round_trip_is_exact_and_declares_only_what_it_says(scene, tmp_path_factory):
    path = tmp_path_factory.mktemp("fuzzc") / "s.json"
    scene.save(path)
    text = path.read_text()
    assert "NaN" not in text and "Infinity" not in text
    back = Scene.load(path)
    assert back.to_dict() == scene.to_dict()
    assert ("contact" in json.loads(text)) == bool(scene.contact)
    model = R.assemble(back, 4, contact_margin=1.0 if back.contact else None)
    assert ("contact" in model.effects) == bool(back.contact)
    assert model.n_contacts == len(model.contact_pairs) + len(model.contact_planes)
    if not back.contact:
        assert model.n_contacts == 0


L_, B_, R_ = 0.3, 1e-3, 0.01


def _ground(F, h):
    """Cantilever (length ``L_``, ``B_``, tube radius ``R_``) clamped at the origin, tip load
    ``F`` (N) down, a ground plane whose surface is ``h`` (m) below the centre line."""
    return Scene([Element("a", L_, "p", ConstantStiffness(B_), radius=R_)], [Supply("p", 0.0)],
                 supports=[Support("c", "clamped", "a", 0.0, (0.0, 0.0))],
                 loads=[PointLoad("f", "a", 1.0, jnp.stack([jnp.zeros(()), -jnp.asarray(F, float)]))],
                 contact=[Contact("ground", "plane", point=jnp.stack([jnp.zeros(()), -jnp.asarray(h + R_, float)]),
                                  normal=(0.0, 1.0))])


_GROUND = R.assemble(_ground(1e-3, 0.05), 8, contact_margin=1.0)  # every node a candidate


@eqx.filter_jit
def _kkt_with_contact(model, y):
    """Stationarity, feasibility, gap sign, multiplier sign and complementarity (max-norms)
    from the energy, the constraints and the contact gaps themselves."""
    q, lam, mu = R.split_state(model, y)
    grad = jax.grad(R.energy, argnums=1)(model, q)
    grad = grad + jax.jacfwd(lambda x: R.constraints(model, x))(q).T @ lam
    g = R.contact_gaps(model, q)
    grad = grad + jax.jacfwd(lambda x: R.contact_gaps(model, x))(q).T @ mu
    return (jnp.max(jnp.abs(grad)), jnp.max(jnp.abs(R.constraints(model, q))), jnp.max(g), jnp.max(-mu),
            jnp.max(jnp.abs(mu * g)))


@SOLVE_PROFILE
@given(load=st.floats(0.0, 0.4), gap=st.floats(0.01, 0.06))
def test_converged_contact_state_is_honest_and_matches_the_closed_form(load, gap):
    """``F L^2 / B`` up to 0.4 (the linear range of the closed form: at 0.625 with the tip just
    touching, the large-deflection shortening of the free tip already costs 3 % of ``F``), the ground ``h`` = 0.03 to 0.2 ``L`` below: a converged state is
    stationary, feasible and complementary to 1e-9 (dimensionless), no node sinks below the
    plane by more than 1e-9 m, and the plane's force is ``max(0, F - 3 B h / L^3)`` (linear
    closed form of a tip held at ``h``) to 3 % of ``F``."""
    F = load * B_ / L_**2
    model = _GROUND.with_scene(_ground(F, gap))
    eq = solve(model, stability=False)
    assert bool(eq.converged), "a cantilever onto a plane in this range must converge"
    assert np.isfinite(np.asarray(eq.y)).all()
    stat, feas, gmax, mu_neg, comp = (float(x) for x in _kkt_with_contact(model, eq.y))
    assert stat <= 1e-9 and feas <= 1e-9 and gmax <= 1e-9 and mu_neg <= 1e-9 and comp <= 1e-9
    nodes = np.asarray(eq.nodes)[0]
    assert np.min(nodes[:, 1] + gap) >= -1e-9  # centre line at least R_ above the plane
    rep = contact_report(model, eq)
    assert rep["candidates_ok"] and rep["max_penetration_m"] <= 1e-9
    Q = rep["plane_forces_n"]["ground"]
    assert Q >= -1e-12
    assert Q == pytest.approx(max(0.0, F - 3 * B_ * gap / L_**3), abs=0.03 * F + 1e-12)


# ---------------------------------------------------------------------------------------
def _one(contact, radius=0.01):
    return Scene([Element("a", 0.3, "p", _LAW, radius=radius)], [Supply("p", 0.0)],
                 supports=[Support("c", "clamped", "a", 0.0, (0.0, 0.0))], contact=contact)


def _plane(**kw):
    base = dict(name="g", kind="plane", point=(0.0, -0.1), normal=(0.0, 1.0))
    base.update(kw)
    return lambda: Contact(**base)


def _self(**kw):
    base = dict(name="s", kind="elements")
    base.update(kw)
    return lambda: Contact(**base)


def _contact_dict(**change):
    d = {"elements": [{"name": "a", "length": 0.3, "supply": "p", "law": {"kind": "constant", "value": 1e-3},
                       "radius": 0.01}],
         "supplies": [{"name": "p", "pressure": 0.0}],
         "supports": [{"name": "c", "kind": "clamped", "element": "a", "fraction": 0.0, "position": [0.0, 0.0]}],
         "contact": [{"name": "g", "kind": "plane", "point": [0.0, -0.1], "normal": [0.0, 1.0]}]}
    d = edited(d, change)
    return lambda: Scene.from_dict(d)


_PLANE_MODEL = R.assemble(_one([Contact("g", "plane", point=(0.0, -0.1), normal=(0.0, 1.0))]), 4)
_FREE_MODEL = R.assemble(_one([]), 4)

CONTACT_INVALID = [
    ("name empty", _plane(name=""), "Contact.name"),
    ("name a number", _plane(name=3), "Contact.name"),
    ("kind unknown", _plane(kind="sphere"), "kind"),
    ("kind not a string", _plane(kind=1), "kind"),
    ("elements a string", _self(elements="a"), "elements"),
    ("elements empty", _self(elements=[]), "elements"),
    ("elements a number", _self(elements=[1]), "elements"),
    ("elements an empty name", _self(elements=[""]), "elements"),
    ("elements a mapping", _self(elements={"a": 1}), "elements"),
    ("elements duplicated", _self(elements=["a", "a"]), "each element once"),
    ("radius zero", _self(radius=0.0), "radius"),
    ("radius nan", _self(radius=math.nan), "radius"),
    ("radius inf", _self(radius=math.inf), "radius"),
    ("radius a string", _self(radius="0.01"), "radius"),
    ("radius a boolean", _self(radius=True), "radius"),
    ("radius a vector", _self(radius=[0.01, 0.02]), "radius"),
    ("exclusion negative", _self(exclusion=-1.0), "exclusion"),
    ("exclusion nan", _self(exclusion=math.nan), "exclusion"),
    ("exclusion a string", _self(exclusion="2"), "exclusion"),
    ("exclusion a vector", _self(exclusion=[1.0, 2.0]), "exclusion"),
    ("plane without a point", _plane(point=None), "point"),
    ("plane without a normal", _plane(normal=None), "normal"),
    ("plane point a 3-vector", _plane(point=(0.0, 0.0, 0.0)), "point"),
    ("plane point nan", _plane(point=(0.0, math.nan)), "point"),
    ("plane point strings", _plane(point=("0", "0")), "point"),
    ("plane normal zero", _plane(normal=(0.0, 0.0)), "normal"),
    ("plane normal subnormal", _plane(normal=(0.0, 1e-320)), "normal"),
    ("plane normal inf", _plane(normal=(0.0, math.inf)), "normal"),
    ("plane normal a word", _plane(normal="up"), "normal"),
    ("elements kind with a point", _self(point=(0.0, 0.0)), "point"),
    ("element radius zero", lambda: Element("a", 0.3, "p", _LAW, radius=0.0), "radius"),
    ("element radius a string", lambda: Element("a", 0.3, "p", _LAW, radius="1"), "radius"),
    ("scene contact names an unknown element", lambda: _one([Contact("s", "elements", elements=["z"])]), "'z'"),
    ("scene contact name taken by a support", lambda: _one([Contact("c", "elements")]), "duplicate"),
    ("scene two contacts of one name",
     lambda: _one([Contact("s", "elements"), Contact("s", "plane", point=(0, -1), normal=(0, 1))]), "duplicate"),
    ("scene contact without any radius", lambda: _one([Contact("s", "elements")], radius=None), "needs a radius"),
    ("scene contact item not a Contact", lambda: _one(["ground"]), "contact[0]"),
    ("scene contact a single item, not a list", lambda: _one(Contact("s", "elements")), "contact"),
    ("json contact unknown field", _contact_dict(contact__0__colour="red"), "unknown fields"),
    ("json contact missing kind", _contact_dict(contact__0__kind=DELETE), "kind"),
    ("json contact section not a list", _contact_dict(contact={"name": "g"}), "contact"),
    ("json contact item not an object", _contact_dict(contact=["ground"]), "contact[0]"),
    ("json contact zero normal", _contact_dict(contact__0__normal=[0.0, 0.0]), "normal"),
    ("json contact dangling element", _contact_dict(contact__0__elements=["b"]), "'b'"),
    ("assemble contact margin negative", lambda: R.assemble(_one([Contact("s", "elements")]), 4, contact_margin=-1.0),
     "contact_margin"),
    ("assemble contact margin without contact", lambda: R.assemble(_one([]), 4, contact_margin=0.1), "contact"),
    ("assemble contact shapes of the wrong shape",
     lambda: R.assemble(_one([Contact("s", "elements")]), 4, contact_shapes=[np.zeros((3, 3))]), "contact_shapes"),
    ("assemble contact shapes nan",
     lambda: R.assemble(_one([Contact("s", "elements")]), 4, contact_shapes=[np.full((1, 5, 2), np.nan)]),
     "contact_shapes"),
    ("report scene without contact", lambda: contact_report(_FREE_MODEL, np.zeros(_FREE_MODEL.n_y)), "no contact"),
    ("report not a model", lambda: contact_report("model", np.zeros(3)), "model"),
    ("report state of the wrong shape", lambda: contact_report(_PLANE_MODEL, np.zeros(3)), "eq_or_y"),
    ("report state nan", lambda: contact_report(_PLANE_MODEL, np.full(_PLANE_MODEL.n_y, np.nan)), "eq_or_y"),
    ("element gap unknown element",
     lambda: element_gap(R.assemble(_one([Contact("s", "elements")]), 4), np.zeros(20), "a", "z"), "'z'"),
    ("refresh scene without contact", lambda: refresh_contact(_FREE_MODEL, np.zeros(_FREE_MODEL.n_y)), "no contact"),
    ("loop_scene contact radius zero", lambda: loop_scene(contact_radius=0.0), "contact_radius"),
    ("loop_sweep contact radius negative", lambda: loop_sweep(0.5, [1.0], contact_radius=-1.0), "contact_radius"),
    ("loop_sweep contact radius nan", lambda: loop_sweep(0.5, [1.0], contact_radius=math.nan), "contact_radius"),
    ("loop_sweep contact radius a string", lambda: loop_sweep(0.5, [1.0], contact_radius="0.001"), "contact_radius"),
    ("loop_sweep contact radius a vector", lambda: loop_sweep(0.5, [1.0], contact_radius=[1e-3, 2e-3]),
     "contact_radius"),
    ("loop_sweep contact margin zero", lambda: loop_sweep(0.5, [1.0], contact_radius=1e-3, contact_margin=0.0),
     "contact_margin"),
    ("loop_sweep contact margin without a radius", lambda: loop_sweep(0.5, [1.0], contact_margin=0.01),
     "contact_margin"),
    ("loop_sweep with contact, l_o zero", lambda: loop_sweep(0.5, [1.0], l_o=0.0, contact_radius=1e-3), "l_o"),
    ("loop_sweep with contact, li_over_lo above one", lambda: loop_sweep(1.5, [1.0], contact_radius=1e-3),
     "got 1.5"),
    ("loop_sweep with contact, no ratios", lambda: loop_sweep(0.5, [], contact_radius=1e-3), "stiffness_ratios"),
]

#: (class, argv, words of the one line); ``{t}``: the fixture's folder.
CONTACT_CLI_INVALID = [
    ("loop contact radius zero", ["loop", "--li-over-lo", "0.5", "--contact", "--contact-radius", "0"],
     "--contact-radius"),
    ("loop contact radius negative", ["loop", "--li-over-lo", "0.5", "--contact", "--contact-radius=-1"],
     "--contact-radius"),
    ("loop contact radius nan", ["loop", "--li-over-lo", "0.5", "--contact", "--contact-radius", "nan"],
     "--contact-radius"),
    ("loop contact radius not a number", ["loop", "--li-over-lo", "0.5", "--contact", "--contact-radius", "thick"],
     "--contact-radius"),
    ("loop contact radius without --contact", ["loop", "--li-over-lo", "0.5", "--contact-radius", "0.002"],
     "--contact-radius needs --contact"),
    ("loop contact radius given twice",
     ["loop", "--li-over-lo", "0.5", "--contact", "--contact-radius", "1e-3", "--contact-radius", "2e-3"],
     "more than once"),
    ("loop contact with a value", ["loop", "--li-over-lo", "0.5", "--contact=yes"], "--contact"),
    ("loop contact radius '--'", ["loop", "--li-over-lo", "0.5", "--contact", "--contact-radius=--"], "'--'"),
    ("loop contact ratio above one", ["loop", "--li-over-lo", "1.5", "--contact"], "li_over_lo"),
    ("rod-scene contact zero normal", ["rod-scene", "{t}/zero_normal.json", "--no-plot"], "normal"),
    ("rod-scene contact unknown kind", ["rod-scene", "{t}/bad_kind.json", "--no-plot"], "kind"),
    ("rod-scene contact duplicate name", ["rod-scene", "{t}/duplicate.json", "--no-plot"], "duplicate"),
    ("rod-scene contact NaN literal", ["rod-scene", "{t}/nan_radius.json", "--no-plot"], "NaN"),
]

TABLES = {"contact": CONTACT_INVALID + CONTACT_CLI_INVALID}


@pytest.mark.parametrize("name,make,field", CONTACT_INVALID, ids=[c[0] for c in CONTACT_INVALID])
def test_invalid_contact_input_is_a_named_value_error(name, make, field):
    assert_named_value_error(name, make, field)


@pytest.fixture
def contact_files(tmp_path):
    good = json.loads(json.dumps(_contact_dict()().to_dict()))
    bad = {"zero_normal": ("normal", [0.0, 0.0]), "bad_kind": ("kind", "glue"), "duplicate": ("name", "c")}
    for fname, (field, value) in bad.items():
        d = json.loads(json.dumps(good))
        d["contact"][0][field] = value
        (tmp_path / f"{fname}.json").write_text(json.dumps(d))
    text = json.dumps(good).replace('"exclusion": 2.0', '"exclusion": 2.0, "radius": NaN')
    assert "NaN" in text
    (tmp_path / "nan_radius.json").write_text(text)
    return tmp_path


@pytest.mark.parametrize("name,argv,words", CONTACT_CLI_INVALID, ids=[c[0] for c in CONTACT_CLI_INVALID])
def test_invalid_contact_cli_input_exits_2_with_one_line(name, argv, words, contact_files, capsys):
    assert_cli_refused([a.replace("{t}", str(contact_files)) for a in argv], capsys, words)
