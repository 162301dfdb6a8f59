"""Gradients of a gridshell-from-flat frame's shape (jaxdeploy.rods.gridshell.path) with respect to
the elements' lengths and the supply pressure, through the spatial solve's implicit adjoint, against
central finite differences (float64). The frame: the first one of a 2-cell net (every element at its core length: flat, in tension,
bulged by the branch selector's upward load, docs/theory/path.md#gridshell-from-flat); the pressure
enters through the deployed stiffness ``B_eq(P)`` of every pair (the paper scenes' linear law)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxdeploy.rods.gridshell.nets import chebyshev_net, hemisphere, step_for_cells
from jaxdeploy.rods.gridshell.path import flat_gridshell, lift_load, model_at_b_tube, gridshell_network
from jaxdeploy.rods.scenes.three_point import DEFAULT_LAW
from jaxdeploy.rods.spatial import CORE_RATIO, solve

R = 0.25


@pytest.mark.slow
def test_frame_shape_gradients_match_finite_differences():
    import equinox as eqx

    jax.config.update("jax_enable_x64", True)
    s = hemisphere(R)
    net = chebyshev_net(s, step_for_cells(s, 2))
    shell = flat_gridshell(net, s)
    w = lift_load(3.0, float(np.mean(model_at_b_tube(gridshell_network(shell, net)))), R)
    m0 = shell.model
    m0 = eqx.tree_at(lambda m: m.weight, m0, jnp.full(m0.n_edges, -w), is_leaf=lambda x: x is None)
    h0, l0 = m0.h / CORE_RATIO, m0.pair_len / CORE_RATIO  # the undeployed cores: in tension
    P0 = 5.0e4

    def model(a, P):  # core lengths times (1 + a), every pair at B_eq(P)
        B = jnp.asarray(DEFAULT_LAW(P)) * jnp.ones_like(m0.pair_B)
        return eqx.tree_at(lambda m: (m.h, m.pair_len, m.pair_B, m.pair_C), m0,
                           (h0 * (1.0 + a), l0 * (1.0 + a), B, (2.0 / 3.0) * B))

    eq0 = solve(model(0.0, P0))
    assert bool(eq0.converged)

    def height(a, P):  # the mean node height (m) of the frame
        e = solve(model(a, P), (eq0.x, eq0.multipliers))
        return jnp.mean(e.nodes[:, 2])

    z0 = float(height(0.0, P0))
    assert z0 > 0  # the selector's load lifts the flat frame
    ga, gP = jax.grad(height, argnums=(0, 1))(0.0, P0)
    da, dP = 1e-5, 1e-2 * P0
    fa = (float(height(da, P0)) - float(height(-da, P0))) / (2 * da)
    fP = (float(height(0.0, P0 + dP)) - float(height(0.0, P0 - dP))) / (2 * dP)
    assert abs(fa) > 0 and abs(fP) > 0
    np.testing.assert_allclose(float(ga), fa, rtol=1e-4)
    np.testing.assert_allclose(float(gP), fP, rtol=1e-4)
