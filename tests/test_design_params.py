"""Design parameters, transforms, freezing, objectives and outline distances (no solver)."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxdeploy import design as D
from jaxdeploy.apps.examples import design as X
from jaxdeploy.design.scene_eval import SceneEvaluator
from jaxdeploy.rods.planar.discrete import assemble


# -- transforms ------------------------------------------------------------------------------
@pytest.mark.parametrize("lo,hi,x,kind", [(0.0, 1.0, 0.3, "sigmoid"), (0.05, math.inf, 0.2, "log"),
                                          (-math.inf, 2.0, -1.0, "neglog"), (-math.inf, math.inf, -3.0, "affine")])
def test_transform_round_trip_and_kind(lo, hi, x, kind):
    p = D.Param("x/a", x, lo, hi)
    assert p.transform == kind
    u = p.inverse(jnp.asarray(x))
    np.testing.assert_allclose(p.forward(u), x, rtol=1e-14)


@pytest.mark.parametrize("lo,hi", [(0.1, 0.4), (0.1, math.inf), (-math.inf, 0.4)])
def test_bounds_hold_for_any_u(lo, hi):
    p = D.Param("x/a", 0.2, lo, hi)
    xs = np.asarray(p.forward(jnp.linspace(-30.0, 30.0, 61)))
    assert np.all(xs >= lo) and np.all(xs <= hi) and np.all(np.isfinite(xs))


def test_transform_gradient_matches_closed_form():
    p = D.Param("x/a", 0.3, 0.1, 0.5)
    u = p.inverse(jnp.asarray(0.3))
    s = jax.nn.sigmoid(u)
    np.testing.assert_allclose(jax.grad(p.forward)(u), 0.4 * s * (1 - s), rtol=1e-14)


def test_bad_parameters_raise():
    with pytest.raises(ValueError, match="lower <= upper"):
        D.Param("length/a", 0.1, 0.3, 0.2)
    with pytest.raises(ValueError, match="strictly inside"):
        D.Param("length/a", 0.3, 0.1, 0.3)
    with pytest.raises(ValueError, match="family/name"):
        D.Param("length", 0.1)
    with pytest.raises(ValueError, match="finite"):
        D.Param("x/a", float("nan"))
    with pytest.raises(ValueError, match="unique"):
        D.DesignSpace((D.Param("x/a", 1.0), D.Param("x/a", 2.0)))
    with pytest.raises(ValueError, match="at least one"):
        D.DesignSpace(())


def test_freezing_keeps_value_and_removes_variable():
    space = D.DesignSpace((D.Param("x/a", 0.2, 0.0, 1.0), D.Param("x/b", 3.0, lower=0.0)))
    frozen = space.freeze(["x/b"])
    assert frozen.free_keys == ("x/a",)
    u = frozen.initial()
    assert set(u) == {"x/a"}
    vals = frozen.values({"x/a": jnp.asarray(1.5)})
    assert float(vals["x/b"]) == 3.0 and 0.0 < float(vals["x/a"]) < 1.0
    assert frozen.freeze(["x/b"], frozen=False).free_keys == ("x/a", "x/b")
    with pytest.raises(ValueError, match="no design parameter"):
        space.freeze(["x/c"])
    # a frozen parameter may sit on its bound
    assert D.Param("x/c", 1.0, 0.0, 1.0, frozen=True).value == 1.0


def test_space_json_round_trip_and_with_values():
    space = D.DesignSpace((D.Param("length/a", 0.2, 0.05, math.inf), D.Param("pressure/p", 1e5, 1e3, 1e6, frozen=True)))
    again = D.DesignSpace.from_dict(space.to_dict())
    assert again == space
    moved = space.with_values({"length/a": 0.3})
    assert moved["length/a"].value == 0.3 and moved["pressure/p"].value == 1e5
    with pytest.raises(ValueError, match="unknown parameters"):
        space.with_values({"length/zz": 0.3})


# -- scene binding -------------------------------------------------------------------------
def test_scene_binding_and_missing_element():
    sc = X.demo_scene()
    params = D.length_params(sc, bounds=(0.01, 1.0)) + D.pressure_params(sc, bounds=(1e3, 1e6))
    assert [p.key for p in params] == ["length/a", "length/b", "pressure/pa", "pressure/pb"]
    new = D.apply_to_scene(sc, {"length/b": 0.123, "pressure/pa": 2e5})
    assert float(new.element("b").length) == 0.123 and float(new.supplies[0].pressure) == 2e5
    assert float(new.element("a").length) == 0.10
    with pytest.raises(ValueError, match="'zz'.*does not exist"):
        D.length_params(sc, ["zz"])
    with pytest.raises(ValueError, match="supply 'zz'"):
        D.pressure_params(sc, ["zz"])
    with pytest.raises(ValueError, match="'missing', which does not exist"):
        D.apply_to_scene(sc, {"length/missing": 0.1})
    ev = SceneEvaluator(assemble(sc, 4), outline=("a", "b"))
    space = D.DesignSpace((D.Param("length/ghost", 0.1, 0.0, 1.0),))
    with pytest.raises(ValueError, match="'length/ghost' names element 'ghost'"):
        D.Problem(space, ev, D.Objective({"o": D.OutlineTerm(X.DEMO_TARGET)}))
    with pytest.raises(ValueError, match="names element 'nope'"):
        SceneEvaluator(assemble(sc, 4), points=(("p", "nope", 1.0),))


# -- outline distances ---------------------------------------------------------------------
@pytest.mark.parametrize("bad,match", [
    (np.zeros((0, 2)), "empty"), ([[1.0, 2.0]], "at least 2"), ([[1.0, 1.0], [1.0, 1.0], [1.0, 1.0]], "degenerate"),
    ([[0.0, 0.0], [np.nan, 1.0]], "finite"), (np.zeros((3, 3)), "shape"), ("wing", "array"),
])
def test_degenerate_targets_raise(bad, match):
    with pytest.raises(ValueError, match=match):
        D.OutlineTerm(bad)


def test_point_to_segment_distance_closed_form():
    seg = jnp.array([[0.0, 0.0], [2.0, 0.0]])
    pts = jnp.array([[1.0, 0.5], [3.0, 0.0], [-1.0, -1.0]])
    d2 = D.objectives.polyline_sq_distances(pts, seg)[:, 0]
    np.testing.assert_allclose(d2, [0.25, 1.0, 2.0], rtol=1e-14)


def test_rms_outline_distance_of_offset_lines():
    x = np.linspace(0.0, 1.0, 11)
    a = np.stack([x, np.zeros_like(x)], 1)
    b = np.stack([x, np.full_like(x, 0.03)], 1)
    np.testing.assert_allclose(D.rms_outline_distance(a, b), 0.03, rtol=1e-12)
    assert float(D.rms_outline_distance(a, a)) == 0.0


def test_curve_distance_is_sampling_invariant_but_chamfer_is_not():
    line = np.array([[0.0, 0.0], [1.0, 0.2]])
    a = D.resample_polyline(line, 7)
    b = D.resample_polyline(line, 4)
    assert float(D.curve_distance(a, b)) < 1e-28
    assert float(D.chamfer(a, b)) > 1e-4


def test_softmin_bounds_and_limit():
    x = jnp.array([0.3, 0.1, 0.7])
    for tau in (1e-1, 1e-2, 1e-3):
        s = float(D.objectives.softmin(x, tau))
        assert 0.1 - tau * math.log(3) - 1e-15 <= s <= 0.1
    assert abs(float(D.objectives.softmin(x, 1e-4)) - 0.1) < 1e-12


def test_outline_term_zero_on_target_and_positive_off():
    t = D.OutlineTerm(X.DEMO_TARGET, smoothing=0.0)
    assert float(t({}, {"outline": jnp.asarray(X.DEMO_TARGET)})) == 0.0
    off = jnp.asarray(X.DEMO_TARGET) + jnp.array([0.0, 0.018])
    assert float(t.rms(off)) > 0.0 and float(t({}, {"outline": off})) > 0.0
    assert t.span == pytest.approx(0.17)


# -- terms -------------------------------------------------------------------------------------
def test_terms_closed_forms_and_weights():
    values = {"length/a": jnp.asarray(0.3), "length/b": jnp.asarray(0.1), "pressure/p": jnp.asarray(5.0)}
    rp = D.RangePenalty("length", 0.15, 0.25, 0.1)
    np.testing.assert_allclose(rp(values, {}), (0.05**2 + 0.05**2) / 0.01, rtol=1e-12)
    sm = D.Smoothness(("length/a", "length/b"), 0.1)
    np.testing.assert_allclose(sm(values, {}), 0.2**2 / 0.01, rtol=1e-12)
    tv = D.TargetValue("amp", 0.5, 0.1)
    np.testing.assert_allclose(tv(values, {"amp": jnp.asarray(0.7)}), 4.0, rtol=1e-12)
    pt = D.PointTargets({"tip": (1.0, 2.0)}, 2.0)
    np.testing.assert_allclose(pt(values, {"points": {"tip": jnp.array([1.0, 0.0])}}), 1.0, rtol=1e-12)
    m = D.Margin("drop", level=0.15, margin=0.05, width=1e-6)
    assert float(m(values, {"drop": jnp.asarray(0.05)})) < 1e-20
    np.testing.assert_allclose(m(values, {"drop": jnp.asarray(0.12)}), 0.02**2, rtol=1e-6)
    obj = D.Objective({"range": (2.0, rp), "smooth": sm})
    total, parts = obj(values, {})
    np.testing.assert_allclose(total, 2.0 * parts["range"] + parts["smooth"], rtol=1e-14)
    with pytest.raises(ValueError, match="weight"):
        D.Objective({"range": (-1.0, rp)})
    with pytest.raises(ValueError, match="lower <= upper"):
        D.RangePenalty("length", 0.3, 0.1)
    with pytest.raises(ValueError, match="at least one point"):
        D.PointTargets({})
    with pytest.raises(ValueError, match="at least one term"):
        D.Objective({})
