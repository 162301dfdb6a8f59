"""The KKT matrix of the spatial sparse path from local derivatives (jaxdeploy.rods.spatial._local):
the same entries as the coloured products of the whole residual on a scene with every joint,
support and load kind and on a gridshell; the Newton solve through it reaches the same
equilibrium (1e-10) as the coloured path; a declared contact keeps the coloured products; and a
new length or stiffness on a compiled topology does not recompile the solve."""

import jax
import jax.numpy as jnp
import lineax as lx
import numpy as np
import pytest

from jaxdeploy.rods.core.sparse import linearised_products, sparse_jacobian_values
from jaxdeploy.rods.spatial import _local as L
from jaxdeploy.rods.spatial import _solve as SV
from jaxdeploy.rods.spatial import _sparse as S
from jaxdeploy.rods.spatial import initial_guess, nodes

from test_spatial_sparse import _random_state, scene


@jax.jit
def _coloured(y, model):
    op = lx.JacobianLinearOperator(lambda z, a: S.ext_residual(z, a), y, model)
    mv, rmv = linearised_products(op)
    return sparse_jacobian_values(mv, rmv, S.spatial_kkt_pattern(model), y.dtype)


def _small_gridshell(weight=None):
    from jaxdeploy.rods.gridshell import gridshell
    from jaxdeploy.rods.gridshell.nets import chebyshev_net, hemisphere, step_for_cells

    s = hemisphere(0.25)
    net = chebyshev_net(s, step_for_cells(s, 2))
    return gridshell(net, s, 0.01, segments=1, weight=weight)


def test_local_values_equal_the_coloured_products_on_every_term_kind():
    m = scene(3)  # scissor, rigid, ball joints; clamped and pinned; loads, gravity, torque, kappa0
    assert L.supports(m)
    y = _random_state(m, 4)
    a, b = np.asarray(_coloured(y, m)), np.asarray(jax.jit(L.kkt_values)(y, m))
    assert a.shape == b.shape == (S.spatial_kkt_pattern(m).nnz,)
    np.testing.assert_allclose(b, a, rtol=0, atol=1e-12 * np.max(np.abs(a)))
    assert np.count_nonzero(b) > 0.5 * b.size  # a real matrix, not a zero one passing by luck


@pytest.mark.slow
def test_local_values_on_a_gridshell():
    sh = _small_gridshell(weight=0.2)
    m = sh.model
    assert L.supports(m)
    x0 = initial_guess(m)
    y0 = S.to_extended(m, x0, jnp.zeros(m.n_constraints), nodes(m, x0))
    y = y0 + 1e-2 * jax.random.normal(jax.random.PRNGKey(0), y0.shape)
    a, b = np.asarray(_coloured(y, m)), np.asarray(jax.jit(L.kkt_values)(y, m))
    np.testing.assert_allclose(b, a, rtol=0, atol=1e-12 * np.max(np.abs(a)))


@pytest.mark.slow
def test_the_local_newton_matrix_reaches_the_same_equilibrium():
    m = scene(0)  # the scene whose sparse and dense equilibria agree to 1e-10 (test_spatial_sparse)
    x0 = initial_guess(m)
    y0 = S.to_extended(m, x0, jnp.zeros(m.n_constraints), nodes(m, x0))
    eq_l = SV._solve_sparse(m, y0, 1e-10, 1e-10, 100, False, "local")
    eq_c = SV._solve_sparse(m, y0, 1e-10, 1e-10, 100, False, "coloured")
    assert bool(eq_l.converged) and bool(eq_c.converged)
    np.testing.assert_allclose(np.asarray(eq_l.nodes), np.asarray(eq_c.nodes), rtol=0, atol=1e-10)
    np.testing.assert_allclose(np.asarray(eq_l.multipliers), np.asarray(eq_c.multipliers), rtol=0,
                               atol=1e-10 * max(1.0, float(jnp.max(jnp.abs(eq_c.multipliers)))))


def test_a_declared_contact_or_an_unknown_effect_keeps_the_coloured_products(monkeypatch):
    import equinox as eqx

    from jaxdeploy.rods.spatial import SpatialModel

    m = scene(0)
    assert L.supports(m) and SV._sparse_solvers(m, "local")[1].values is L.kkt_values
    assert SV._sparse_solvers(m)[1].values is None  # the default at this size: coloured products
    assert SV._sparse_solvers(m, "coloured")[1].values is None
    monkeypatch.setattr(SV, "LOCAL_JACOBIAN_MIN_UNKNOWNS", S.n_ext(m))  # "auto" picks local from there on
    assert SV._sparse_solvers(m)[1].values is L.kkt_values
    monkeypatch.undo()

    class _Contact:  # a stand-in: any declared contact (its rows are no gradient)
        n = 1

    mc = eqx.tree_at(lambda t: t.contact, m, _Contact(), is_leaf=lambda x: x is None)
    assert not L.supports(mc)
    # an effect this module does not assemble (as a term declared by another module would add)
    known = SpatialModel.effects
    monkeypatch.setattr(SpatialModel, "effects", property(lambda self: known.fget(self) + ("stretching",)))
    assert not L.supports(m)
    assert SV._sparse_solvers(m, "local")[1].values is None


def test_a_new_length_or_stiffness_does_not_recompile_the_solve(count_compiles):
    from jaxdeploy.rods.gridshell import deploy, with_lengths

    sh = _small_gridshell()
    eq0 = deploy(sh, stability=False)  # compiled (or cached) here
    L0 = jnp.asarray(sh.element_lengths)
    eqx_tree_scale(with_lengths(sh, L0 * 1.02), 3.0)  # the eager edits compile their own small ops once
    with count_compiles() as c:
        longer = with_lengths(sh, L0 * 1.01)
        eq = deploy(longer, stability=False)
        stiffer = eqx_tree_scale(longer, 2.0)  # the stiffness of another pressure: leaves only
        eq2 = deploy(stiffer, stability=False)
        jax.block_until_ready((eq.nodes, eq2.nodes))
    assert c["n"] == 0
    assert bool(eq.converged) and bool(eq2.converged)
    assert not np.allclose(np.asarray(eq.nodes), np.asarray(eq0.nodes))  # a new equilibrium, not a stale one
    # pure geometric constraints: the shape is independent of B, the multipliers scale with it
    np.testing.assert_allclose(np.asarray(eq2.nodes), np.asarray(eq.nodes), rtol=0, atol=1e-9)
    np.testing.assert_allclose(np.asarray(eq2.multipliers), 2.0 * np.asarray(eq.multipliers), rtol=1e-7,
                               atol=1e-9 * float(np.max(np.abs(eq.multipliers))))


def eqx_tree_scale(shell, k):
    import equinox as eqx

    m = shell.model
    m = eqx.tree_at(lambda m: (m.pair_B, m.pair_C), m, (m.pair_B * k, m.pair_C * k))
    return eqx.tree_at(lambda s: s.model, shell, m)
