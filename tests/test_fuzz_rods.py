"""Property-based checks of the planar rod layer: stiffness laws and fits, planar scenes and
their JSON, rod solves and continuation. Quick hypothesis profile in the default run;
``JAXDEPLOY_FUZZ=thorough`` (or ``-m slow`` for the thorough-only tests) for more examples.

Valid domain: results finite, flags honest. A solve reported ``converged`` is re-checked
independently of the solver: stationarity of the Lagrangian and feasibility from the energy
and the constraints (``jax.grad`` of the energy, ``jax.jacfwd`` of the constraints, not the
solver's smoothed KKT function), complementarity of the ties without smoothing, and, for small
loads, the closed-form cantilever deflection. Invalid input: a ``ValueError`` naming the field,
before any tracing; each table entry is one class of bad input.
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
from _invalid_inputs import DELETE, assert_named_value_error, edited  # noqa: E402

from jaxdeploy.rods.planar import discrete as R  # noqa: E402
from jaxdeploy.rods.planar.discrete import assemble  # noqa: E402
from jaxdeploy.rods.planar.scene import Element, Joint, PointLoad, Scene, Supply, Support, Tie, Torque  # noqa: E402
from jaxdeploy.rods.scenes import cantilever_scene  # noqa: E402
from jaxdeploy.results import RESULTS  # noqa: E402
from jaxdeploy.rods.planar.solve import Equilibrium, continuation, perturb, solve, stack_models  # noqa: E402
from jaxdeploy.rods.core.stiffness import (  # noqa: E402
    ConstantStiffness, LinearStiffness, fit_three_point_bending, law_from_dict, law_to_dict, register_law,
    three_point_bending_stiffness)

THOROUGH = os.environ.get("JAXDEPLOY_FUZZ") == "thorough"
PROFILE = settings(max_examples=100 if THOROUGH else 8, deadline=None, derandomize=not THOROUGH,
                   suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
SOLVE_PROFILE = settings(max_examples=60 if THOROUGH else 4, deadline=None, derandomize=not THOROUGH,
                         suppress_health_check=[HealthCheck.too_slow])
N = 16  # segments per element in the solve properties (one compilation per topology)


# ---------------------------------------------------------------------------------------
# stiffness laws and fits
@PROFILE
@given(offset=st.floats(1e-6, 1e-2), slope=st.floats(0.0, 1e-6), span=st.floats(0.05, 0.5),
       n_p=st.integers(2, 5), noise_free=st.booleans())
def test_three_point_fit_recovers_the_law_it_was_made_from(offset, slope, span, n_p, noise_free):
    """Exact data ``F = 48 B(P) delta / L^3`` give back offset and slope (to round-off) and
    zero standard errors; the per-pressure stiffness is ``three_point_bending_stiffness``."""
    law = LinearStiffness(offset, slope)
    P = np.linspace(1e4, 1.5e5, n_p)
    d = [np.linspace(-0.04, 0.04, 9) * span for _ in P]
    F = [48 * float(law(p)) * di / span**3 for p, di in zip(P, d)]
    fit = fit_three_point_bending(span, P, d, F)
    scale = offset + slope * P.max()
    assert abs(float(fit.law.offset) - offset) <= 1e-9 * scale
    assert abs(float(fit.law.slope) - slope) * P.max() <= 1e-9 * scale
    assert fit.offset_std <= 1e-9 * scale and math.isfinite(fit.slope_std)
    np.testing.assert_allclose(fit.stiffness, [float(three_point_bending_stiffness(span, F[i][-1], d[i][-1]))
                                               for i in range(n_p)], rtol=1e-9)


@PROFILE
@given(offset=st.floats(-1e-2, 1e-2), slope=st.just(0.0) | st.floats(1e-14, 1e-6) | st.floats(-1e-6, -1e-14))
def test_law_round_trip_and_zero_pressure(offset, slope):
    """(Subnormal slopes such as 5e-324 are excluded: XLA on CPU flushes them to zero, so such a
    law is constant, with ``zero_pressure = -inf``; found by the thorough profile.)"""
    law = LinearStiffness(offset, slope)
    back = law_from_dict(json.loads(json.dumps(law_to_dict(law))))
    assert type(back) is LinearStiffness and law_to_dict(back) == law_to_dict(law)
    p0 = float(law.zero_pressure())
    if slope == 0.0:
        assert p0 == -math.inf
    else:
        assert math.isfinite(p0) and abs(float(law(p0))) <= 1e-12 * max(abs(offset), 1e-300) + 1e-300
    c = ConstantStiffness(abs(offset) + 1e-9)
    assert float(c.zero_pressure()) == -math.inf and float(c(1e5)) == float(c(0.0))


def _fit(**kw):
    span = kw.pop("span", 0.14)
    P = kw.pop("P", [1e4, 5e4])
    d = kw.pop("d", [np.linspace(-0.005, 0.005, 5)] * len(P))
    F = kw.pop("F", [1e-2 * np.linspace(-1, 1, 5)] * len(P))
    return lambda: fit_three_point_bending(span, P, d, F, **kw)


_GOOD_D = np.linspace(-0.005, 0.005, 5)
STIFFNESS_INVALID = [
    ("linear offset nan", lambda: LinearStiffness(float("nan"), 0.0), "offset"),
    ("linear offset inf", lambda: LinearStiffness(float("inf"), 0.0), "offset"),
    ("linear offset string", lambda: LinearStiffness("1e-4", 0.0), "offset"),
    ("linear offset bool", lambda: LinearStiffness(True, 0.0), "offset"),
    ("linear offset None", lambda: LinearStiffness(None, 0.0), "offset"),
    ("linear slope nan", lambda: LinearStiffness(1e-4, float("nan")), "slope"),
    ("linear slope -inf", lambda: LinearStiffness(1e-4, -float("inf")), "slope"),
    ("linear slope list of strings", lambda: LinearStiffness(1e-4, ["a"]), "slope"),
    ("constant zero", lambda: ConstantStiffness(0.0), "value"),
    ("constant negative", lambda: ConstantStiffness(-1.0), "value"),
    ("constant nan", lambda: ConstantStiffness(float("nan")), "value"),
    ("constant string", lambda: ConstantStiffness("stiff"), "value"),
    ("law dict not a dict", lambda: law_from_dict([1, 2]), "law"),
    ("law dict no kind", lambda: law_from_dict({"value": 1.0}), "law.kind"),
    ("law dict unknown kind", lambda: law_from_dict({"kind": "cubic"}), "law.kind"),
    ("law dict kind not a string", lambda: law_from_dict({"kind": ["linear"]}), "law.kind"),
    ("law dict unknown field", lambda: law_from_dict({"kind": "constant", "value": 1.0, "slope": 2}), "unknown fields"),
    ("law dict missing field", lambda: law_from_dict({"kind": "linear", "offset": 1.0}), "missing fields"),
    ("law dict field string", lambda: law_from_dict({"kind": "constant", "value": "1"}), "value"),
    ("law to dict unregistered", lambda: law_to_dict(type("Odd", (ConstantStiffness,), {})(1.0)), "not registered"),
    ("register a non-law class", lambda: register_law("odd", dict, ("a",)), "law class"),
    ("three-point span zero", lambda: three_point_bending_stiffness(0.0, 1.0, 1e-3), "span"),
    ("three-point deflection zero", lambda: three_point_bending_stiffness(0.1, 1.0, 0.0), "deflection"),
    ("three-point deflection nan", lambda: three_point_bending_stiffness(0.1, 1.0, float("nan")), "deflection"),
    ("three-point force inf", lambda: three_point_bending_stiffness(0.1, float("inf"), 1e-3), "force"),
    ("fit span negative", _fit(span=-0.1), "span"),
    ("fit span nan", _fit(span=float("nan")), "span"),
    ("fit one pressure", _fit(P=[1e4]), "pressures"),
    ("fit pressures nan", _fit(P=[1e4, float("nan")]), "pressures"),
    ("fit pressures all equal", _fit(P=[5e4, 5e4, 5e4]), "pressures"),
    ("fit pressures 2-d", _fit(P=[[1e4, 5e4]], d=[_GOOD_D], F=[_GOOD_D]), "pressures"),
    ("fit pressures strings", _fit(P=["1e4", "5e4"]), "pressures"),
    ("fit curves count", _fit(d=[_GOOD_D]), "deflections and forces"),
    ("fit deflection nan", _fit(d=[_GOOD_D, np.r_[_GOOD_D[:-1], np.nan]]), "deflections[1]"),
    ("fit force inf", _fit(F=[_GOOD_D, np.r_[_GOOD_D[:-1], np.inf]]), "forces[1]"),
    ("fit shapes differ", _fit(F=[_GOOD_D, _GOOD_D[:3]]), "same shape"),
    ("fit too few small points", _fit(d=[_GOOD_D, np.full(5, 0.1)]), "curve 1"),
    ("fit max ratio zero", _fit(max_deflection_ratio=0.0), "max_deflection_ratio"),
    ("fit max ratio above one", _fit(max_deflection_ratio=1.5), "max_deflection_ratio"),
    ("fit max ratio nan", _fit(max_deflection_ratio=float("nan")), "max_deflection_ratio"),
]


# ---------------------------------------------------------------------------------------
# planar scenes and their JSON
names = st.text(alphabet="abcdefgh_0123456789", min_size=1, max_size=6)


@st.composite
def chains(draw):
    """A chain of 1-4 elements joined end to end (rigid, default or drawn offsets), clamped at the start,
    with optional weights, curvatures, loads, torques and a tie: every valid field drawn."""
    n = draw(st.integers(1, 4))
    els_names = draw(st.lists(names, min_size=n, max_size=n, unique=True))
    law = LinearStiffness(draw(st.floats(1e-5, 1e-3)), draw(st.floats(0.0, 1e-8)))
    x, els = 0.0, []
    for nm in els_names:
        L = draw(st.floats(0.01, 0.5))
        els.append(Element(nm, L, "p", law, start=(x, 0.0), angle=0.0,
                           curvature=draw(st.none() | st.floats(-5.0, 5.0)),
                           weight=draw(st.none() | st.floats(0.0, 1.0))))
        x += L
    joints = [Joint(f"j{i}", "rigid", [(a, 1.0), (b, 0.0)], draw(st.none() | st.tuples(st.just(0.0),
                                                                                      st.floats(-1.0, 1.0))))
              for i, (a, b) in enumerate(zip(els_names, els_names[1:]))]
    loads = [PointLoad("f", els_names[-1], draw(st.floats(0.0, 1.0)),
                       (draw(st.floats(-1.0, 1.0)), draw(st.floats(-1.0, 1.0))))]
    torques = [Torque("t", els_names[0], draw(st.floats(0.0, 1.0)), draw(st.floats(-1e-3, 1e-3)))]
    ties = [Tie("m", (els_names[0], 0.0), (els_names[-1], 1.0), draw(st.floats(0.01, 2.0)))] if n > 1 else []
    return Scene(els, [Supply("p", draw(st.floats(0.0, 2e5)))], joints,
                 [Support("c", "clamped", els_names[0], 0.0, (0.0, 0.0))], loads, torques, ties)


@PROFILE
@given(scene=chains())
def test_scene_json_round_trip_is_exact(scene, tmp_path_factory):
    path = tmp_path_factory.mktemp("fuzz") / "s.json"
    scene.save(path)
    back = Scene.load(path)
    assert back.to_dict() == scene.to_dict()
    text = path.read_text()
    assert "NaN" not in text and "Infinity" not in text
    np.testing.assert_array_equal(np.asarray(back.stiffness()), np.asarray(scene.stiffness()))
    # declared effects only: gravity iff a weight, ties iff a tie
    m = assemble(back, 2)
    assert ("gravity" in m.effects) == any(e.weight is not None for e in back.elements)
    assert ("ties" in m.effects) == bool(back.ties)


def _scene_dict(**change):
    d = {"elements": [{"name": "a", "length": 0.2, "supply": "p", "law": {"kind": "constant", "value": 1e-3}},
                      {"name": "b", "length": 0.1, "supply": "p", "law": {"kind": "constant", "value": 1e-3},
                       "start": [0.2, 0.0]}],
         "supplies": [{"name": "p", "pressure": 0.0}],
         "joints": [{"name": "j", "kind": "pinned", "members": [["a", 1.0], ["b", 0.0]]}],
         "supports": [{"name": "c", "kind": "clamped", "element": "a", "fraction": 0.0, "position": [0.0, 0.0]}],
         "loads": [{"name": "f", "element": "b", "fraction": 1.0, "force": [0.0, -1e-3]}]}
    d = edited(d, change)
    return lambda: Scene.from_dict(d)


_LAW = ConstantStiffness(1e-3)
SCENE_INVALID = [
    ("element name empty", lambda: Element("", 0.1, "p", _LAW), "Element.name"),
    ("element name not a string", lambda: Element(3, 0.1, "p", _LAW), "Element.name"),
    ("element length zero", lambda: Element("a", 0.0, "p", _LAW), "length"),
    ("element length nan", lambda: Element("a", float("nan"), "p", _LAW), "length"),
    ("element length string", lambda: Element("a", "0.1", "p", _LAW), "length"),
    ("element supply empty", lambda: Element("a", 0.1, "", _LAW), "supply"),
    ("element law not a law", lambda: Element("a", 0.1, "p", 1e-3), "law"),
    ("element start triple", lambda: Element("a", 0.1, "p", _LAW, start=(0, 0, 0)), "start"),
    ("element start inf", lambda: Element("a", 0.1, "p", _LAW, start=(0, math.inf)), "start"),
    ("element angle nan", lambda: Element("a", 0.1, "p", _LAW, angle=math.nan), "angle"),
    ("element curvature inf", lambda: Element("a", 0.1, "p", _LAW, curvature=math.inf), "curvature"),
    ("element weight negative", lambda: Element("a", 0.1, "p", _LAW, weight=-1.0), "weight"),
    ("supply pressure nan", lambda: Supply("p", math.nan), "pressure"),
    ("supply pressure string", lambda: Supply("p", "1e5"), "pressure"),
    ("joint kind unknown", lambda: Joint("j", "welded", [("a", 1.0), ("b", 0.0)]), "kind"),
    ("joint one member", lambda: Joint("j", "pinned", [("a", 1.0)]), "at least 2"),
    ("joint member not a pair", lambda: Joint("j", "pinned", ["a", "b"]), "members"),
    ("joint member element not a string", lambda: Joint("j", "pinned", [(1, 1.0), ("b", 0.0)]), "members"),
    ("joint member fraction string", lambda: Joint("j", "pinned", [("a", "1"), ("b", 0.0)]), "members"),
    ("joint member fraction bool", lambda: Joint("j", "pinned", [("a", True), ("b", 0.0)]), "members"),
    ("joint fraction above one", lambda: Joint("j", "pinned", [("a", 1.5), ("b", 0.0)]), "fraction"),
    ("joint members repeated", lambda: Joint("j", "pinned", [("a", 1.0), ("a", 1.0)]), "distinct"),
    ("joint offsets on pinned", lambda: Joint("j", "pinned", [("a", 1.0), ("b", 0.0)], (0.0, 0.0)), "offsets"),
    ("joint offsets wrong length", lambda: Joint("j", "rigid", [("a", 1.0), ("b", 0.0)], (0.0,)), "offsets"),
    ("support kind unknown", lambda: Support("c", "glued", "a", 0.0, (0, 0)), "kind"),
    ("support fraction negative", lambda: Support("c", "clamped", "a", -0.1, (0, 0)), "fraction"),
    ("support fraction string", lambda: Support("c", "clamped", "a", "0", (0, 0)), "fraction"),
    ("support position scalar", lambda: Support("c", "clamped", "a", 0.0, 0.0), "position"),
    ("load force nan", lambda: PointLoad("f", "a", 1.0, (math.nan, 0.0)), "force"),
    ("torque inf", lambda: Torque("t", "a", 0.5, math.inf), "torque"),
    ("tie length zero", lambda: Tie("m", ("a", 0.0), ("b", 1.0), 0.0), "length"),
    ("tie end not a pair", lambda: Tie("m", "a", ("b", 1.0), 0.1), "tie 'm' a"),
    ("tie end element not a string", lambda: Tie("m", (1, 0.0), ("b", 1.0), 0.1), "tie 'm' a"),
    ("scene no elements", lambda: Scene([], [Supply("p", 0.0)]), "elements"),
    ("scene item of the wrong class", lambda: Scene([Supply("p", 0.0)], [Supply("p", 0.0)]), "elements[0]"),
    ("json dangling supply", _scene_dict(elements__0__supply="q"), "supply 'q'"),
    ("json dangling joint element", _scene_dict(joints__0__members__1__0="z"), "'z'"),
    ("json dangling support element", _scene_dict(supports__0__element="z"), "'z'"),
    ("json duplicate element", _scene_dict(elements__1__name="a"), "duplicate element"),
    ("json duplicate supply", _scene_dict(supplies=[{"name": "p", "pressure": 0}, {"name": "p", "pressure": 1}]),
     "duplicate supply"),
    ("json section not a list", _scene_dict(loads={"name": "f"}), "loads"),
    ("json item not an object", _scene_dict(loads=[3]), "loads[0]"),
    ("json unknown field", _scene_dict(elements__0__colour="red"), "unknown fields"),
    ("json missing field", _scene_dict(elements__0__length=DELETE), "missing fields"),
    ("json unknown section", _scene_dict(springs=[]), "unknown sections"),
    ("json missing section", _scene_dict(supplies=DELETE), "supplies"),
    ("json element length string", _scene_dict(elements__0__length="0.2"), "length"),
    ("json law kind unknown", _scene_dict(elements__0__law={"kind": "cubic"}), "law.kind"),
    ("json nonpositive stiffness", _scene_dict(elements__0__law={"kind": "linear", "offset": -1.0, "slope": 0.0}),
     "bending stiffness"),
    ("json not an object", lambda: Scene.from_dict([1, 2]), "JSON object"),
]


def _file_faults(tmp_path):
    folder = tmp_path / "folder.json"
    folder.mkdir()
    nan = tmp_path / "nan.json"
    nan.write_text('{"elements": [], "supplies": [{"name": "p", "pressure": NaN}]}')
    truncated = tmp_path / "cut.json"
    truncated.write_text(json.dumps(_scene_dict_plain())[:40])
    empty = tmp_path / "empty.json"
    empty.write_text("")
    unreadable = tmp_path / "locked.json"
    unreadable.write_text(json.dumps(_scene_dict_plain()))
    unreadable.chmod(0)
    binary = tmp_path / "binary.json"
    binary.write_bytes(b"\xff\xfe\x00garbage")
    return [("missing file", tmp_path / "nope.json", "does not exist"), ("folder", folder, "folder"),
            ("NaN literal", nan, "NaN"), ("truncated", truncated, "not valid JSON"),
            ("empty", empty, "not valid JSON"), ("unreadable", unreadable, "cannot be read"),
            ("not text", binary, "cannot be read")]


def _scene_dict_plain():
    return {"elements": [{"name": "a", "length": 0.2, "supply": "p", "law": {"kind": "constant", "value": 1e-3}}],
            "supplies": [{"name": "p", "pressure": 0.0}],
            "supports": [{"name": "c", "kind": "clamped", "element": "a", "fraction": 0.0, "position": [0, 0]}]}


def test_scene_file_faults_are_named_value_errors(tmp_path, monkeypatch):
    """Missing, a folder, NaN literal, truncated, empty, unreadable, not text; and outputs
    that cannot be written (a file where the folder should be, a folder where the file should
    be, a read-only folder). Each a ``ValueError`` naming the path."""
    faults = _file_faults(tmp_path)
    for name, path, words in faults:
        if name == "unreadable" and os.access(path, os.R_OK):  # as root chmod does not bite: simulate it
            real_open = open

            def denied(p, *a, **k):
                if str(p) == str(path):
                    raise PermissionError(13, "Permission denied")
                return real_open(p, *a, **k)

            monkeypatch.setattr("builtins.open", denied)
        with pytest.raises(ValueError) as err:
            Scene.load(path)
        monkeypatch.undo()
        assert words in str(err.value) and str(path) in str(err.value), (name, str(err.value))
    scene = Scene.from_dict(_scene_dict_plain())
    blocker = tmp_path / "plain_file"
    blocker.write_text("x")
    for target in (blocker / "s.json", tmp_path / "folder.json"):
        with pytest.raises(ValueError, match="cannot write") as err:
            scene.save(target)
        assert str(target) in str(err.value)
    ro = tmp_path / "ro"
    ro.mkdir()
    monkeypatch.setattr(os, "access", lambda p, mode: str(p) != str(ro))
    with pytest.raises(ValueError, match="not writable"):
        scene.save(ro / "s.json")
    assert os.listdir(ro) == []


# ---------------------------------------------------------------------------------------
# rod solves and continuation
def _independent_kkt(model, eq):
    """Max-norms of stationarity, feasibility and tie complementarity at ``eq.y``, from the
    energy and the constraints themselves (not the solver's smoothed residual)."""
    return [float(x) for x in _kkt_parts(model, eq.y)]


@eqx.filter_jit
def _kkt_parts(model, y):
    q, lam, mu = R.split_state(model, y)
    grad = jax.grad(R.energy, argnums=1)(model, q)
    if model.n_eq:
        grad = grad + jax.jacfwd(lambda x: R.constraints(model, x))(q).T @ lam
        feas = jnp.max(jnp.abs(R.constraints(model, q)))
    else:
        feas = jnp.zeros(())
    comp = jnp.zeros(())
    if model.ties:
        g = R.tie_gaps(model, q)
        grad = grad + jax.jacfwd(lambda x: R.tie_gaps(model, x))(q).T @ mu
        comp = jnp.maximum(jnp.maximum(jnp.max(g), jnp.max(-mu)), jnp.max(jnp.abs(mu * g)))
    return jnp.max(jnp.abs(grad)), feas, comp


_CANTILEVER = assemble(cantilever_scene((0.0, -1e-3), 0.3, 1e-3), N)


@SOLVE_PROFILE
@given(load=st.floats(0.0, 3.0), direction=st.floats(-math.pi, math.pi), length=st.floats(0.05, 1.0),
       stiffness=st.floats(1e-4, 1e-1), angle=st.floats(-math.pi, math.pi))
def test_converged_cantilever_satisfies_kkt_independently(load, direction, length, stiffness, angle):
    """``F L^2 / B`` up to 3 in any direction, any clamp angle: the solve converges or says
    not; a converged state is stationary and feasible to 1e-8 (the stated tolerance), and for a
    small transverse load its tip deflection is the closed form ``F L^3 / (3 B)``."""
    F = load * stiffness / length**2
    force = (F * math.cos(direction), F * math.sin(direction))
    model = _CANTILEVER.with_scene(cantilever_scene(force, length, stiffness, angle))
    eq = solve(model, stability=False)
    values = [np.asarray(x) for x in (eq.y, eq.nodes, eq.residual)]
    assert all(np.isfinite(v).all() for v in values) or not bool(eq.converged)
    if not bool(eq.converged):
        return
    stat, feas, _ = _independent_kkt(model, eq)
    assert stat <= 1e-8 and feas <= 1e-8 and float(eq.residual) <= 1e-8
    if load <= 0.02:  # linear regime: transverse deflection of the tip
        tip = np.asarray(eq.nodes)[0, -1]
        t, nrm = np.array([math.cos(angle), math.sin(angle)]), np.array([-math.sin(angle), math.cos(angle)])
        ft = float(np.dot(force, nrm))
        assert float(np.dot(tip, nrm)) == pytest.approx(ft * length**3 / (3 * stiffness),
                                                       abs=2e-2 * load * length + 1e-12)
        assert float(np.dot(tip, t)) == pytest.approx(length, abs=0.05 * load * length + 1e-12)


def _tied_pair(length, pull):
    law = ConstantStiffness(1e-3)
    return Scene([Element("a", 0.3, "p", law), Element("b", 0.3, "p", law, start=(0.0, 0.1))], [Supply("p", 0.0)],
                 supports=[Support("ca", "clamped", "a", 0.0, (0.0, 0.0)),
                           Support("cb", "clamped", "b", 0.0, (0.0, 0.1))],
                 loads=[PointLoad("f", "a", 1.0, (0.0, -pull))], ties=[Tie("m", ("a", 1.0), ("b", 1.0), length)])


_TIED = assemble(_tied_pair(0.12, 1e-3), N)


@pytest.mark.slow  # one more compiled topology (~5 CPU s): the thorough run
@SOLVE_PROFILE
@given(length=st.floats(0.1, 0.3), pull=st.floats(0.0, 0.05))
def test_converged_tied_state_satisfies_complementarity(length, pull):
    """A tie at any slack, taut or slack: converged means stationary, feasible and exactly
    complementary (``g <= 0``, ``mu >= 0``, ``mu g = 0``) to 1e-7, unsmoothed."""
    model = _TIED.with_scene(_tied_pair(length, pull))
    eq = solve(model, stability=False)
    if not bool(eq.converged):
        assert int(eq.result) != 0
        return
    stat, feas, comp = _independent_kkt(model, eq)
    assert stat <= 1e-8 and feas <= 1e-8 and comp <= 1e-7


@pytest.mark.slow  # one more compiled scan (~5 CPU s): the thorough run
@SOLVE_PROFILE
@given(top=st.floats(0.5, 4.0))
def test_continuation_steps_are_each_honest(top):
    steps = 4
    """A load ramp as one scan: every step reported converged satisfies KKT independently; the
    tip moves monotonically with the load; nothing is NaN where converged."""
    loads = np.linspace(0.0, top, steps)
    models = stack_models([_CANTILEVER.with_scene(cantilever_scene((0.0, -p * 1e-3 / 0.09), 0.3, 1e-3))
                           for p in loads])
    eqs = continuation(models, stability=False)
    ok = np.asarray(eqs.converged)
    for i in np.flatnonzero(ok):
        m = _CANTILEVER.with_scene(cantilever_scene((0.0, -loads[i] * 1e-3 / 0.09), 0.3, 1e-3))
        e = jax.tree_util.tree_map(lambda x: x[i], eqs)
        stat, feas, _ = _independent_kkt(m, e)
        assert stat <= 1e-8 and feas <= 1e-8
    tip_y = np.asarray(eqs.nodes)[ok, 0, -1, 1]
    assert np.all(np.diff(tip_y) <= 1e-12)


_SCENE = cantilever_scene((0.0, -1e-3), 0.3, 1e-3)
_MODEL = assemble(_SCENE, 4)
_EQ_SHAPE = (_MODEL.n_y,)
_EQ = Equilibrium(jnp.zeros(_EQ_SHAPE), jnp.zeros((1, 5, 2)), RESULTS.successful, jnp.zeros((), int),
                  jnp.zeros(()), jnp.asarray(True), jnp.zeros(()), jnp.zeros((_MODEL.n_q,)))
SOLVE_INVALID = [
    ("assemble scene not a Scene", lambda: assemble({"elements": []}, 4), "scene"),
    ("assemble n_segments one", lambda: assemble(_SCENE, 1), "n_segments"),
    ("assemble n_segments float", lambda: assemble(_SCENE, 4.0), "n_segments"),
    ("assemble n_segments bool", lambda: assemble(_SCENE, True), "n_segments"),
    ("assemble n_segments string", lambda: assemble(_SCENE, "8"), "n_segments"),
    ("solve model not a Model", lambda: solve(_SCENE), "model"),
    ("solve max_steps zero", lambda: solve(_MODEL, max_steps=0), "max_steps"),
    ("solve max_steps float", lambda: solve(_MODEL, max_steps=10.0), "max_steps"),
    ("solve max_steps bool", lambda: solve(_MODEL, max_steps=True), "max_steps"),
    ("solve load_steps zero", lambda: solve(_MODEL, load_steps=0), "load_steps"),
    ("solve load_steps string", lambda: solve(_MODEL, load_steps="2"), "load_steps"),
    ("solve adjoint unknown", lambda: solve(_MODEL, adjoint="backprop"), "adjoint"),
    ("solve linear solver unknown", lambda: solve(_MODEL, linear_solver="cholesky"), "linear_solver"),
    ("solve sparse in float32", lambda: solve(_MODEL, guess=jnp.zeros(_EQ_SHAPE, jnp.float32),
                                              linear_solver="sparse"), "linear_solver"),
    ("solve guess wrong shape", lambda: solve(_MODEL, guess=jnp.zeros((3,))), "guess"),
    ("solve guess 2-d", lambda: solve(_MODEL, guess=jnp.zeros((1,) + _EQ_SHAPE)), "guess"),
    ("solve guess nan", lambda: solve(_MODEL, guess=jnp.full(_EQ_SHAPE, jnp.nan)), "guess"),
    ("solve guess string", lambda: solve(_MODEL, guess="layout"), "guess"),
    ("solve guess integer dtype", lambda: solve(_MODEL, guess=np.zeros(_EQ_SHAPE, int)), "guess"),
    ("solve rtol negative", lambda: solve(_MODEL, rtol=-1e-10), "rtol"),
    ("solve rtol nan", lambda: solve(_MODEL, rtol=math.nan), "rtol"),
    ("solve atol zero", lambda: solve(_MODEL, atol=0.0), "atol"),
    ("solve atol string", lambda: solve(_MODEL, atol="tight"), "atol"),
    ("solve stability_tol nan", lambda: solve(_MODEL, stability_tol=math.nan), "stability_tol"),
    ("solve stability_tol string", lambda: solve(_MODEL, stability_tol="1e-9"), "stability_tol"),
    ("stack no models", lambda: stack_models([]), "models"),
    ("stack not models", lambda: stack_models([_SCENE, _SCENE]), "models[0]"),
    ("stack other topology", lambda: stack_models([_MODEL, assemble(_SCENE, 6)]), "models[1]"),
    ("continuation not a Model", lambda: continuation([_MODEL]), "models"),
    ("continuation unstacked model", lambda: continuation(_MODEL), "models"),
    ("continuation max_steps zero", lambda: continuation(stack_models([_MODEL] * 2), max_steps=0), "max_steps"),
    ("continuation guess wrong shape", lambda: continuation(stack_models([_MODEL] * 2), guess=jnp.zeros(3)), "guess"),
    ("continuation rtol negative", lambda: continuation(stack_models([_MODEL] * 2), rtol=-1.0), "rtol"),
    ("continuation linear solver unknown", lambda: continuation(stack_models([_MODEL] * 2), linear_solver="qr"),
     "linear_solver"),
    ("perturb amplitude nan", lambda: perturb(_MODEL, _EQ, math.nan), "amplitude"),
    ("perturb eq not an Equilibrium", lambda: perturb(_MODEL, jnp.zeros(_EQ_SHAPE), 0.1), "eq"),
]


# ---------------------------------------------------------------------------------------
TABLES = {"stiffness laws and fits": STIFFNESS_INVALID, "planar scenes and their JSON": SCENE_INVALID,
          "rod solves and continuation": SOLVE_INVALID}
ALL_INVALID = [(family, *case) for family, table in TABLES.items() for case in table]


@pytest.mark.parametrize("family,name,make,field", ALL_INVALID, ids=[f"{c[0]}: {c[1]}" for c in ALL_INVALID])
def test_invalid_input_is_a_named_value_error(family, name, make, field):
    assert_named_value_error(name, make, field)


def test_regression_stability_of_a_diverged_state_is_unstable_not_a_crash():
    """Found by the fuzzing: a NaN state made LAPACK's SVD raise inside the stability
    callback (a ``JaxRuntimeError`` out of ``solve``); now the verdict is ``-inf`` (unstable,
    as on the sparse path), never NaN."""
    from jaxdeploy.rods.planar.stability import _host_reduced_min_eig

    H = np.eye(4)
    H[0, 1] = np.nan
    lmin, mode = _host_reduced_min_eig(H, np.ones((1, 4)))  # the callback the solve runs
    assert float(lmin) == -math.inf and np.all(mode == 0)
    lmin, _ = _host_reduced_min_eig(np.eye(4), np.full((1, 4), np.inf))
    assert float(lmin) == -math.inf


def test_regression_exact_three_point_data_at_one_pressure_twice_is_refused():
    """Found by the fuzzing: repeated pressures made the line fit singular (``LinAlgError``)."""
    with pytest.raises(ValueError, match="distinct"):
        _fit(P=[5e4, 5e4])()
