"""Declared stretching of spatial rods (jaxdeploy.rods.spatial._stretch, docs/theory/stretching.md):
Hooke's law of a rod under tension, the inextensible limit and its rate, Euler buckling of a rod whose
natural length grows through the distance of its held ends (located by the spatial path's bisection),
the sparse pattern with the strain unknowns, the scene fields and their validation."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxdeploy.rods.spatial.path import spatial_path
from jaxdeploy.rods.spatial import Load3, Rod3, Support3, assemble, initial_guess, nodes, solve
from jaxdeploy.rods.spatial import _sparse as S
from jaxdeploy.rods.spatial._stretch import (DEPLOYED_RATIO, bare_tube_axial_stiffness, element_axial_stiffness,
                                             with_stretch)
from jaxdeploy.rods.spatial.scene import Element, Scene3D, Supply, Support
from jaxdeploy.rods.spatial.scene import assemble as assemble_scene

X = np.array([1.0, 0.0, 0.0])


def _rod(kind, D=1.0, B=1.0, n=8, EA=None):
    rod = Rod3(np.array([[0.0, 0, 0], [D, 0, 0]]), B, lengths=[D])
    sup = [Support3(kind, 0, 0, np.zeros(3), tangent=X), Support3(kind, 0, 1, D * X, tangent=X)]
    m = assemble([rod], sup, n_segments=n)
    return m if EA is None else with_stretch(m, EA)


def _grown(base, r):
    """``base`` with every rest length times ``r`` (natural length ``r D``)."""
    return eqx.tree_at(lambda m: (m.h, m.pair_len), base, (base.h * r, base.pair_len * r))


@pytest.fixture(scope="module")
def clamped8():
    return _rod("clamped", EA=50.0)


def test_undeclared_stretching_compiles_nothing():
    m = _rod("clamped", n=2)
    assert m.axial_EA is None and "stretching" not in m.effects and m.n_x == 3 + 6
    s = with_stretch(m, 5.0)
    assert "stretching" in s.effects and s.n_x == m.n_x + m.n_edges and S.n_ext_primal(s) == S.n_ext_primal(m) + 2


@pytest.mark.parametrize("solver", ["sparse", pytest.param("dense", marks=pytest.mark.slow)])
def test_rod_under_tension_follows_hookes_law(clamped8, solver):
    """Rest length L held at l: N = EA (l - L) / L, U = EA (l - L)^2 / (2 L), evenly stretched."""
    EA, L = 50.0, 1.0
    for l in (1.1, 0.999):  # tension, and compression below Euler (clamped: 4 pi^2 B / L^2 = 39 N)
        m = _grown(clamped8, L / l)  # rest length L / l with the ends at 1: scale to l = 1
        Lr = L / l
        eq = solve(m, initial_guess(m), linear_solver=solver)
        assert bool(eq.converged)
        N = EA * (1.0 - Lr) / Lr
        np.testing.assert_allclose(float(eq.energy), 0.5 * EA * (1.0 - Lr) ** 2 / Lr, rtol=1e-9)
        # the far end's axial reaction (multiplier of its x component) is the axial force
        lam = np.asarray(eq.multipliers)
        assert lam.shape == (6,) and np.isclose(np.max(np.abs(lam)), abs(N), rtol=1e-8)
        np.testing.assert_allclose(np.asarray(eq.nodes)[:, 0], np.linspace(0, 1, 9), atol=1e-10)
        np.testing.assert_allclose(float(eq.max_axial_strain), abs(1.0 - Lr) / Lr, rtol=1e-8)


def test_inextensible_limit_is_first_order_in_compliance():
    """A cantilever under an oblique tip load: the tip's offset from the inextensible answer is
    ``O(1 / EA)`` (documented rate: first order; the axial strain is N / EA)."""
    rod = Rod3(np.array([[0.0, 0, 0], [1.0, 0, 0]]), 1.0)
    sup = [Support3("clamped", 0, 0, np.zeros(3), tangent=X)]
    base = assemble([rod], sup, (), [Load3(0, 1, np.array([2.0, 0.0, -1.0]))], n_segments=6)
    ref = solve(base, linear_solver="sparse")
    errs = []
    for EA in (1e3, 1e4, 1e5):
        eq = solve(with_stretch(base, EA), linear_solver="sparse")
        assert bool(eq.converged) and bool(ref.converged)
        errs.append(float(np.max(np.linalg.norm(np.asarray(eq.nodes) - np.asarray(ref.nodes), axis=1))))
    rates = np.log10(np.array(errs[:-1]) / np.array(errs[1:]))
    np.testing.assert_allclose(rates, 1.0, atol=0.02)
    assert errs[0] < 5e-3


def test_sparse_pattern_covers_the_strain_unknowns():
    m = with_stretch(_rod("clamped", n=3), 7.0)
    p = S.spatial_kkt_pattern(m)
    rng = np.random.default_rng(0)
    x = jnp.asarray(rng.normal(0, 0.2, m.n_x))
    y = S.to_extended(m, x, jnp.asarray(rng.normal(0, 1, m.n_constraints)), nodes(m, x))
    o = S.n_ext_primal(m)
    y = y.at[o:o + 3 * m.n_edges].set(jnp.asarray(rng.normal(0, 1, 3 * m.n_edges)))
    J = np.asarray(jax.jit(jax.jacfwd(S.ext_residual))(y, m))
    inside = np.zeros_like(J, bool)
    inside[p.rows, p.cols] = True
    assert J.shape == (S.n_ext(m),) * 2 and np.max(np.abs(J[~inside])) == 0.0
    np.testing.assert_allclose(np.asarray(S.from_extended(m, y)[0]), np.asarray(x), atol=1e-14)


def _buckling(kind, g, n, bisect_tol=2e-4):
    """Natural length grows through the held distance D: straight, then buckles where
    EA (l - D) / l reaches the Euler load; returns (located l / D, Euler l / D, strain ratio)."""
    D, B = 1.0, 1.0
    c = (1.0 if kind == "pinned" else 4.0) * np.pi**2 * B / D**2
    EA = g * B / D**2
    base = _rod(kind, D, B, n, EA)
    r_star = 1.0 / (1.0 - c / EA)  # EA (l - D) / l = c
    ts = np.linspace(1.0, 1.0 + 1.6 * (r_star - 1.0), 4)
    p = spatial_path(lambda r: _grown(base, r), ts, length_scale=D / n, bisect_tol=bisect_tol,
                     linear_solver="sparse", selector=lambda Xn: float(np.mean(Xn[:, 2])))
    assert p.converged.all() and p.stable[0]
    assert len(p.bifurcations) >= 1  # the first is Euler's (a pinned rod's spin and its two planes are free)
    b = p.bifurcations[0]
    assert b["eigenvalue_before"] > -1e-9 * abs(b["eigenvalue_after"]) and b["eigenvalue_after"] < 0
    i = b["frames"][0]
    assert np.max(np.abs(p.nodes[: i + 1, :, 1:])) < 1e-9  # straight before
    assert b["branch"] in ("+", "-") and np.max(np.abs(p.nodes[-1, :, 1:])) > 1e-2 * D  # followed: buckled after
    return b["t"], r_star, (b["t"] - 1) / b["t"] / ((r_star - 1) / r_star)


@pytest.mark.parametrize("g", [1e3, 1e4])
def test_pinned_rod_buckles_at_the_euler_load(g):
    found, euler, ratio = _buckling("pinned", g, 8)
    assert abs(found - euler) < 1e-3
    # the discrete Euler load of 8 edges (-1.3 %)
    assert abs(ratio - 1.0) < 0.04


@pytest.mark.slow
@pytest.mark.parametrize("g", [1e3, 1e4])
def test_clamped_rod_buckles_at_the_euler_load(g):
    found, euler, ratio = _buckling("clamped", g, 12)
    assert abs(found - euler) < 1e-3
    assert abs(ratio - 1.0) < 0.06


def test_element_axial_stiffness_is_series_of_core_and_shell():
    EA, L, Ls = 10.0, 1.0, 1.75
    assert np.isclose(element_axial_stiffness(EA, L, L, Ls), EA)  # undeployed: the bare tube
    assert np.isclose(element_axial_stiffness(EA, Ls, L, Ls), DEPLOYED_RATIO * EA)  # deployed: stiff
    l = 1.3  # f = 0.4: unbulged core 0.6 m at EA, deployed 0.7 m at DEPLOYED_RATIO EA
    np.testing.assert_allclose(element_axial_stiffness(EA, l, L, Ls), l / (0.6 / EA + 0.7 / (DEPLOYED_RATIO * EA)))


def test_bare_tube_axial_stiffness():
    from jaxdeploy.physics.inflation import paper_tube

    t = paper_tube()
    mu, R, H = (float(np.asarray(v)) for v in (t.material.mu, t.radius, t.thickness))
    np.testing.assert_allclose(bare_tube_axial_stiffness(t), 3 * mu * np.pi * ((R + H / 2) ** 2 - (R - H / 2) ** 2))


def _scene(**kw):
    from jaxdeploy.rods.core.stiffness import ConstantStiffness

    el = Element("a", [[0, 0, 0], [1, 0, 0]], "s", ConstantStiffness(1.0), **kw)
    return Scene3D([el], [Supply("s", 0.0)], supports=[Support("p", "clamped", "a", 0, [0, 0, 0], tangent=[1, 0, 0])])


def test_scene_fields_roundtrip_and_compile_only_when_declared():
    assert assemble_scene(_scene(), 2).axial_EA is None
    sc = _scene(axial_stiffness=3.0, core_length=0.5)
    d = sc.to_dict()
    assert d["elements"][0]["axial_stiffness"] == 3.0 and d["elements"][0]["core_length"] == 0.5
    m = assemble_scene(Scene3D.from_dict(d), 2)
    np.testing.assert_allclose(np.asarray(m.axial_EA), DEPLOYED_RATIO * 3.0)  # the scene as given: deployed
    assert np.isclose(_scene(axial_stiffness=3.0).elements[0].core, 1.0 / 1.75)


@pytest.mark.parametrize("kw, field", [({"axial_stiffness": -1.0}, "axial_stiffness"),
                                       ({"axial_stiffness": float("nan")}, "axial_stiffness"),
                                       ({"axial_stiffness": float("inf")}, "axial_stiffness"),
                                       ({"core_length": 1.0}, "core_length"),
                                       ({"core_length": 2.0}, "core_length"),
                                       ({"core_length": -0.1}, "core_length")])
def test_bad_stretch_input_names_the_field(kw, field):
    with pytest.raises(ValueError, match=field):
        _scene(**kw)


def test_with_stretch_refuses_bad_values():
    m = _rod("clamped", n=2)
    for bad in (-1.0, 0.0, float("nan"), np.ones(3)):
        with pytest.raises(ValueError, match="axial_stiffness"):
            with_stretch(m, bad)
