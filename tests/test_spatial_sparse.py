"""The sparse KKT path of the spatial rods (jaxdeploy.rods.spatial._sparse): its stencil pattern
covers the Jacobian, the coloured assembly recovers it, and the sparse (maximal coordinates,
KLU / SuperLU) and dense (reduced coordinates, LU) solves agree to 1e-10 on small random
scenes with every joint, support and load kind; implicit gradients against finite differences;
the sparse verdict against the reduced-Hessian eigenvalue."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxdeploy.results import RESULTS
from jaxdeploy.rods.core.sparse import sparse_jacobian_values, to_dense
from jaxdeploy.rods.spatial import Joint3, Load3, Rod3, Support3, Torque3, assemble, nodes, solve
from jaxdeploy.rods.spatial import _sparse as S
from jaxdeploy.rods.spatial._solve import stability3


def scene(seed, segments=2):
    """Two crossing rods (scissor joint), a post on a rigid joint, a strut on a ball joint; clamped,
    pinned supports; point load, gravity, natural curvature, end torque; random stiffnesses
    and lengths (within 3 % of the layout)."""
    rng = np.random.default_rng(seed)
    z, x, y = np.array([0, 0, 1.0]), np.array([1.0, 0, 0]), np.array([0, 1.0, 0])
    pts = [np.array([[-1, 0, 0], [0, 0, 0], [1, 0, 0.0]]), np.array([[0, -1, 0], [0, 0, 0], [0, 1, 0.0]]),
           np.array([[1, 0, 0], [1, 0, 1.0]]), np.array([[0, 1, 0], [0.0, 1.2, 1.0]])]
    normals = [z, z, -x, x]  # (a rigid joint of frames turned by pi would make the Darboux vector infinite)
    rods = []
    for k, (P, nrm) in enumerate(zip(pts, normals)):
        ne = len(P) - 1
        chord = np.linalg.norm(np.diff(P, axis=0), axis=1)
        rods.append(Rod3(P, rng.uniform(0.5, 2.0, ne), lengths=chord * rng.uniform(0.97, 1.03, ne), normal=nrm,
                         kappa0=rng.uniform(-0.3, 0.3, (ne, 3)) if k == 2 else None,
                         weight=rng.uniform(0.0, 0.2, ne) if k < 2 else None))
    supports = [Support3("clamped", 0, 0, pts[0][0], tangent=x, normal=z),
                Support3("clamped", 1, 0, pts[1][0], tangent=y, normal=z),
                Support3("pinned", 2, 1, pts[2][1]),
                Support3("clamped", 3, 1, pts[3][1], tangent=pts[3][1] - pts[3][0], normal=x)]
    joints = [Joint3("scissor", ((0, 1), (1, 1))), Joint3("rigid", ((0, 2), (2, 0))), Joint3("ball", ((1, 2), (3, 0)))]
    loads = [Load3(0, 1, rng.normal(0, 0.2, 3))]
    torques = [Torque3(2, 1, rng.normal(0, 0.1, 3))]
    return assemble(rods, supports, joints, loads, torques=torques, segments=segments)


def _random_state(model, seed):
    rng = np.random.default_rng(seed)
    x = jnp.concatenate([jnp.asarray(rng.normal(0, 0.1, 3 * model.n_rods)),
                         jnp.asarray(rng.normal(0, 0.3, 3 * model.n_edges))])
    y = S.to_extended(model, x, jnp.asarray(rng.normal(0, 1, model.n_constraints)), nodes(model, x))
    n_mu = 3 * model.n_edges
    o = S.n_ext_primal(model)
    return y.at[o:o + n_mu].set(jnp.asarray(rng.normal(0, 1, n_mu))) + 1e-3 * jnp.asarray(rng.normal(0, 1, y.size))


@pytest.mark.slow
def test_pattern_covers_and_colouring_recovers_the_jacobian():
    m = scene(0)
    assert set(m.effects) == {"bending", "twist", "natural_curvature", "gravity", "point_loads", "end_torques"}
    p = S.spatial_kkt_pattern(m)
    y = _random_state(m, 1)
    J = np.asarray(eqx.filter_jit(jax.jacfwd(S.ext_residual))(y, m))
    assert J.shape == (p.n, p.n) == (S.n_ext(m),) * 2
    inside = np.zeros_like(J, bool)
    inside[p.rows, p.cols] = True
    assert np.max(np.abs(J[~inside])) == 0.0  # the stencil is a superset of the structure
    assert np.count_nonzero(J) > 0.5 * p.nnz  # and not a loose one
    import lineax as lx

    @eqx.filter_jit
    def values(y, m):
        op = lx.linearise(lx.JacobianLinearOperator(S.ext_residual, y, m))
        return sparse_jacobian_values(op.mv, op.transpose().mv, p, y.dtype)

    vals = values(y, m)
    np.testing.assert_allclose(np.asarray(to_dense(p, vals)), J, rtol=0, atol=1e-12 * np.max(np.abs(J)))
    assert p.n_jvp < 40  # O(1) products, whatever the size


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_sparse_and_dense_solves_agree(seed):
    m = scene(seed)
    d = solve(m, linear_solver="dense", stability=True)
    s = solve(m, linear_solver="sparse", stability=True)
    assert d.result == RESULTS.successful and s.result == RESULTS.successful
    assert bool(s.converged) and bool(d.stable) and bool(s.stable)
    assert float(s.max_axial_strain) <= 1e-10
    np.testing.assert_allclose(np.asarray(s.nodes), np.asarray(d.nodes), rtol=0, atol=1e-10)
    np.testing.assert_allclose(np.asarray(s.x), np.asarray(d.x), rtol=0, atol=1e-10)
    lam = float(jnp.max(jnp.abs(d.multipliers)))
    np.testing.assert_allclose(np.asarray(s.multipliers), np.asarray(d.multipliers), rtol=0, atol=1e-10 * lam)
    np.testing.assert_allclose(float(s.energy), float(d.energy), rtol=1e-12)
    # a warm start from the other path's equilibrium converges at once
    assert int(solve(m, d, linear_solver="sparse").steps) <= 2


@pytest.mark.slow
def test_sparse_gradients_match_finite_differences_and_the_dense_path():
    m = scene(3)

    def drop(f, scale, kind):
        mm = eqx.tree_at(lambda m: (m.load_force, m.pair_B), m, (m.load_force * f, m.pair_B * scale))
        return solve(mm, linear_solver=kind).nodes[4, 2]  # rod 0's loaded node

    g = jax.grad(drop, argnums=(0, 1))(1.0, 1.0, "sparse")
    gd = jax.grad(drop, argnums=(0, 1))(1.0, 1.0, "dense")
    eps = 1e-6
    fd = [(drop(1.0 + eps, 1.0, "sparse") - drop(1.0 - eps, 1.0, "sparse")) / (2 * eps),
          (drop(1.0, 1.0 + eps, "sparse") - drop(1.0, 1.0 - eps, "sparse")) / (2 * eps)]
    for a, b, c in zip(g, fd, gd):
        assert abs(float(a)) > 1e-4
        np.testing.assert_allclose(float(a), float(b), rtol=1e-6)
        np.testing.assert_allclose(float(a), float(c), rtol=1e-9)


@pytest.mark.slow
def test_sparse_verdict_matches_the_reduced_hessian(monkeypatch):
    """A pinned-roller column under a dead end load P is stable below Euler's load
    ``pi^2 B / L^2`` and unstable above; the solve's sparse inertia verdict (forced at this size)
    agrees with the sign of the dense reduced-Hessian eigenvalue."""
    import jaxdeploy.rods.spatial._solve as SS

    monkeypatch.setattr(SS, "DENSE_STABILITY_MAX", 0)  # read at trace time: this topology is new here
    L, B = 1.0, 1.0
    rod = Rod3(np.array([[0, 0, 0], [0, 0, L]]), B, normal=(1, 0, 0))
    sup = [Support3("pinned", 0, 0, np.zeros(3)), Support3("roller", 0, 1, np.array([0, 0, L]), axis=np.array([0, 0, 1.0]))]
    for P, stable in ((0.9, True), (1.1, False)):
        # (a uniform twist is a symmetry: a zero eigenvalue, which both verdicts count as stable)
        m = assemble([rod], sup, loads=[Load3(0, 1, np.array([0, 0, -P * np.pi**2 * B / L**2]))], segments=16)
        eq = solve(m, linear_solver="sparse", stability=True)
        assert bool(eq.converged) and np.isfinite(float(eq.min_eigenvalue))  # the inertia + Lanczos path
        ok, lo = eqx.filter_jit(stability3)(m, eq.x, eq.multipliers)
        assert bool(eq.stable) == stable and bool(ok) == stable, (P, float(lo))
        # the maximal-coordinate eigenvalue has the reduced one's sign (not its value); the
        # twist symmetry's zero mode reads as round-off
        assert (float(eq.min_eigenvalue) > -1e-8) == stable, (P, float(eq.min_eigenvalue), float(lo))
