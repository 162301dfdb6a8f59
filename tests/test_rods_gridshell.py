"""Gridshells from Chebyshev nets: bookkeeping of the builder, and (slow) the deployed
hemisphere: converged, stable, attachments held, crossing angles near the net's, close to the
target, no recompilation for new element lengths."""

import math

import jax.numpy as jnp
import numpy as np
import pytest

from jaxdeploy.rods.gridshell import compare_with_target, gridshell, solve_gridshell, with_lengths
from jaxdeploy.rods.gridshell.nets import chebyshev_net, hemisphere, step_for_cells
from jaxdeploy.rods.spatial import constraints, initial_guess

R = 0.25


@pytest.fixture(scope="module")
def shell():
    s = hemisphere(R)
    net = chebyshev_net(s, step_for_cells(s, 3))
    return s, net, gridshell(net, s, 0.01, segments=2)


def test_builder_bookkeeping(shell):
    s, net, sh = shell
    m = sh.model
    assert m.n_rods == net.n_rods and len(sh.joint_nodes) == net.n_joints
    assert len(sh.element_edges) == net.n_elements
    # element lengths: interior ones the step, boundary ones the attachment chords
    np.testing.assert_allclose(np.sort(sh.element_lengths)[-len(net.edges) * 2 // 2 :], net.step, rtol=0, atol=1e-15)
    assert np.all(sh.element_lengths <= net.step + 1e-15)
    # the initial guess (the net itself) satisfies every position constraint exactly
    c = np.asarray(constraints(initial_guess(m), m))
    n_pos = len(m.fix_node) + 3 * len(m.match_a)
    assert np.max(np.abs(c[:n_pos])) < 1e-14
    # scissor normal constraints are only approximately met by the net (d1 = surface normal)
    assert np.max(np.abs(c[n_pos:])) < 0.2
    with pytest.raises(ValueError, match="stiffness"):
        gridshell(net, s, -1.0)
    with pytest.raises(ValueError, match="ends"):
        gridshell(net, s, 1.0, ends="glued")


@pytest.mark.slow
def test_deployed_hemisphere(shell, count_compiles):
    s, net, sh = shell
    eq = solve_gridshell(sh)
    out = compare_with_target(sh, eq, net, s)
    assert out["converged"] and out["stable"]
    assert out["max_attachment_error"] < 1e-12 and out["max_axial_strain"] <= 1e-8
    assert out["max_crossing_angle_error"] < math.radians(6)
    assert out["rms_distance"] < 0.03 * R and out["max_distance"] < 0.05 * R
    assert abs(out["apex_height"] - R) < 0.02 * R
    L = jnp.asarray(sh.element_lengths)
    sh1 = with_lengths(sh, L * 1.001)
    solve_gridshell(sh1)
    with count_compiles() as c:
        sh2 = with_lengths(sh, L * 0.999)
        eq2 = solve_gridshell(sh2)
    assert c["n"] == 0 and bool(eq2.converged)
    # shorter elements pull the dome down (the boundary is fixed)
    out2 = compare_with_target(sh2, eq2, net, s)
    assert out2["apex_height"] < out["apex_height"]


def test_distance_to_surface_is_exact_on_the_sphere():
    from jaxdeploy.rods.gridshell import distance_to_surface

    s = hemisphere(R)
    rng = np.random.default_rng(0)
    uv = rng.uniform(-0.9, 0.9, (20, 2))
    X = np.stack([np.asarray(s.point(jnp.asarray(u))) for u in uv])
    P = X * (1 + rng.uniform(-0.05, 0.05, (20, 1)))  # radial offsets: distance = | |P| - R |
    d, ok = distance_to_surface(s, jnp.asarray(P), jnp.asarray(uv + rng.uniform(-0.2, 0.2, (20, 2))))
    assert bool(np.all(np.asarray(ok)))
    np.testing.assert_allclose(np.asarray(d), np.abs(np.linalg.norm(P, axis=1) - R), atol=1e-14)


@pytest.mark.slow
def test_pressure_matters_only_through_a_load(shell):
    """Without a load the energy is B(P) times a function of the shape: the deployed shape does
    not depend on the pressure. With the elements' weight declared (gravity compiled only then),
    a lower pressure (softer elements) sags more."""
    from jaxdeploy.rods.scenes.three_point import DEFAULT_LAW

    s, net, _ = shell
    apex = [k for k, ij in enumerate(net.index) if ij[0] == 0 and ij[1] == 0][0]
    X = {}
    for w in (None, 0.01):
        for P in (3e4, 6e4):
            sh = gridshell(net, s, DEFAULT_LAW, pressure=P, segments=2, weight=w)
            assert ("gravity" in sh.model.effects) == (w is not None)
            eq = solve_gridshell(sh, stability=False)
            assert bool(eq.converged)
            X[w, P] = np.asarray(eq.nodes)
    np.testing.assert_allclose(X[None, 3e4], X[None, 6e4], rtol=0, atol=1e-10)
    node = shell[2].joint_nodes[apex][0]
    z = {k: v[node, 2] for k, v in X.items()}
    assert z[0.01, 3e4] < z[0.01, 6e4] < z[None, 6e4] - 1e-5
    with pytest.raises(ValueError, match="weight"):
        gridshell(net, s, DEFAULT_LAW, weight=-1.0)
