"""Sparse KKT Newton (jaxdeploy.rods.core.sparse, kkt_pattern) against the dense path.

The comparisons on random scenes, the gradient check and continuation compile two solvers
each (~20-45 s apiece on the shared 2-core machine): marked slow, run with ``-m slow``."""

import equinox as eqx
import jax
import jax.numpy as jnp
import lineax as lx
import numpy as np
import pytest

from jaxdeploy.rods.planar import solve as S
from jaxdeploy.rods.planar.discrete import assemble, initial_guess, split_state
from jaxdeploy.rods.core.kkt_pattern import kkt_pattern
from jaxdeploy.rods.planar.scene import Element, Joint, PointLoad, Scene, Supply, Support, Tie, Torque
from jaxdeploy.rods.scenes import chord_amplitude, pinned_elastica, pinned_elastica_scene
from jaxdeploy.rods.scenes.three_point import three_point_bending_scene
from jaxdeploy.rods.core.sparse import make_pattern, sparse_jacobian_values, to_dense
from jaxdeploy.rods.core.stiffness import ConstantStiffness


def random_scene(seed):
    """A chain of 2-4 elements of random lengths and stiffnesses, clamped at its start and
    pinned at its end, random joint kinds (rigid or pinned), random small point loads,
    torque, weights and natural curvature, a T-joint branch and a slack tie."""
    rng = np.random.default_rng(seed)
    k = int(rng.integers(2, 5))
    L = rng.uniform(0.3, 1.0, k)
    ang = rng.uniform(-0.4, 0.4, k)
    starts = [np.zeros(2)]
    for i in range(k - 1):
        starts.append(starts[-1] + L[i] * np.array([np.cos(ang[i]), np.sin(ang[i])]))
    end = starts[-1] + L[-1] * np.array([np.cos(ang[-1]), np.sin(ang[-1])])
    els = [Element(f"e{i}", float(L[i]), "p", ConstantStiffness(float(rng.uniform(0.5, 2.0))), start=tuple(starts[i]),
                   angle=float(ang[i]), curvature=float(rng.uniform(-0.2, 0.2)) if rng.random() < 0.5 else None,
                   weight=float(rng.uniform(0, 0.05)) if rng.random() < 0.5 else None) for i in range(k)]
    joints = [Joint(f"j{i}", "rigid" if rng.random() < 0.5 else "pinned", [(f"e{i}", 1.0), (f"e{i + 1}", 0.0)])
              for i in range(k - 1)]
    # a rigid T-joint: a short branch standing on the middle of e0
    fb = float(rng.uniform(0.3, 0.7))
    base = starts[0] + fb * L[0] * np.array([np.cos(ang[0]), np.sin(ang[0])])
    els.append(Element("br", 0.2, "p", ConstantStiffness(1.0), start=tuple(base), angle=float(ang[0] + np.pi / 2)))
    joints.append(Joint("t", "rigid", [("e0", fb), ("br", 0.0)]))
    loads = [PointLoad(f"f{i}", f"e{int(rng.integers(k))}", float(rng.uniform(0.1, 1.0)),
                       tuple(rng.uniform(-0.05, 0.05, 2))) for i in range(2)]
    loads.append(PointLoad("fb", "br", 1.0, tuple(rng.uniform(-0.02, 0.02, 2))))
    torques = [Torque("m", f"e{k - 1}", 0.5, float(rng.uniform(-0.02, 0.02)))]
    pa, pb = starts[0] + 0.5 * L[0] * np.array([np.cos(ang[0]), np.sin(ang[0])]), end
    ties = [Tie("tie", ("e0", 0.5), (f"e{k - 1}", 1.0), float(1.5 * np.linalg.norm(pa - pb) + 0.1))]
    return Scene(els, [Supply("p", 0.0)], joints=joints,
                 supports=[Support("c", "clamped", "e0", 0.0, (0.0, 0.0), float(ang[0])),
                           Support("pin", "pinned", f"e{k - 1}", 1.0, tuple(end))],
                 loads=loads, torques=torques, ties=ties)


@pytest.mark.slow
def test_pattern_and_colouring_reproduce_the_dense_jacobian():
    """At a random state (multipliers included), the pattern holds every nonzero of the dense
    KKT Jacobian and the coloured products reproduce its values exactly."""
    for seed, scene, n in [(1, random_scene(1), 9), (2, three_point_bending_scene(0.05, 1e5), 11)]:
        m = assemble(scene, n)
        rng = np.random.default_rng(seed)
        y = initial_guess(m) + jnp.asarray(rng.normal(scale=0.1, size=m.n_y))
        J = np.asarray(jax.jit(jax.jacfwd(S.kkt_residual))(y, m))
        p = kkt_pattern(m)
        mask = np.zeros_like(J, bool)
        mask[p.rows, p.cols] = True
        assert not np.any((J != 0) & ~mask), f"scene {seed}: a Jacobian entry outside the pattern"
        op = lx.linearise(lx.JacobianLinearOperator(lambda z, a: S.kkt_residual(z, a), y, m))
        vals = jax.jit(lambda: sparse_jacobian_values(op.mv, op.transpose().mv, p, y.dtype))()
        np.testing.assert_allclose(np.asarray(to_dense(p, vals)), J, rtol=0, atol=1e-12 * np.abs(J).max())


def test_colouring_is_independent_of_size():
    """Bidirectional colouring: the pinned elastica needs the same few products at any N."""
    counts = {n: (lambda p: (p.n_jvp, p.n_vjp))(kkt_pattern(pinned_elastica(n, end_slope=1.0)[0])) for n in (20, 200, 2000)}
    assert len(set(counts.values())) == 1 and sum(counts[20]) <= 8


def test_dense_row_pattern_handled_generically():
    """A generic arrow matrix (tridiagonal plus a dense last row and column) is recovered exactly."""
    n = 40
    i = np.arange(n - 1)
    rows = np.concatenate([i[:-1], i[1:], np.full(n - 1, n - 1), i])
    cols = np.concatenate([i[1:], i[:-1], i, np.full(n - 1, n - 1)])
    p = make_pattern(rows, cols, n)
    rng = np.random.default_rng(0)
    M = np.zeros((n, n))
    M[p.rows, p.cols] = rng.normal(size=p.nnz)
    Mj = jnp.asarray(M)
    vals = sparse_jacobian_values(lambda v: Mj @ v, lambda u: Mj.T @ u, p, jnp.float64)
    np.testing.assert_array_equal(np.asarray(to_dense(p, vals)), M)
    assert p.n_vjp == 1 and p.n_jvp == 4


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_sparse_equals_dense_on_random_scenes(seed):
    m = assemble(random_scene(seed), 10)
    d = S.solve(m, linear_solver="dense", stability=True)
    s = S.solve(m, linear_solver="sparse", stability=True)
    assert bool(d.converged) and bool(s.converged)
    np.testing.assert_allclose(np.asarray(s.y), np.asarray(d.y), rtol=0, atol=1e-10)
    np.testing.assert_allclose(np.asarray(s.nodes), np.asarray(d.nodes), rtol=0, atol=1e-10)
    assert bool(s.stable) == bool(d.stable)
    assert float(s.min_eigenvalue) == pytest.approx(float(d.min_eigenvalue), rel=1e-8, abs=1e-10)


@pytest.mark.slow
def test_sparse_equals_dense_with_sliders_and_taut_tie():
    m = assemble(three_point_bending_scene(0.05, 1e5), 16)
    d, s = (S.solve(m, linear_solver=k) for k in ("dense", "sparse"))
    assert bool(d.converged) and bool(s.converged)
    np.testing.assert_allclose(np.asarray(s.y), np.asarray(d.y), rtol=0, atol=1e-10)
    F = 1e-4
    scene = Scene([Element("a", 1.0, "p", ConstantStiffness(1.0)),
                   Element("b", 1.0, "p", ConstantStiffness(1.0), start=(0.0, -0.5))], [Supply("p", 0.0)],
                  supports=[Support("ca", "clamped", "a", 0.0, (0.0, 0.0)), Support("cb", "clamped", "b", 0.0, (0.0, -0.5))],
                  loads=[PointLoad("f", "a", 1.0, (0.0, F))], ties=[Tie("m", ("a", 1.0), ("b", 1.0), 0.5)])
    m = assemble(scene, 12)
    d, s = (S.solve(m, linear_solver=k, stability=False) for k in ("dense", "sparse"))
    assert bool(s.converged) and float(split_state(m, s.y)[2][0]) > 0  # taut
    np.testing.assert_allclose(np.asarray(s.y), np.asarray(d.y), rtol=0, atol=1e-10)


@pytest.mark.slow
def test_sparse_gradient_matches_central_differences():
    """d(amplitude)/d(end force) of the post-buckled pinned elastica, sparse implicit adjoint."""
    m, g = pinned_elastica(60, end_slope=1.0)
    F0 = -float(m.scene.loads[0].force[0])

    def amp(F, kind):
        mm = eqx.tree_at(lambda mm: mm.scene.loads[0].force, m, jnp.stack([-F, 0.0 * F]))
        return chord_amplitude(S.solve(mm, g, stability=False, linear_solver=kind).nodes[0])

    gs = float(jax.grad(amp)(jnp.asarray(F0), "sparse"))
    gd = float(jax.grad(amp)(jnp.asarray(F0), "dense"))
    h = 1e-5
    fd = (float(amp(jnp.asarray(F0 + h), "sparse")) - float(amp(jnp.asarray(F0 - h), "sparse"))) / (2 * h)
    assert gs == pytest.approx(fd, rel=1e-6)
    assert gs == pytest.approx(gd, rel=1e-10)


def test_sparse_no_recompile_for_new_values(count_compiles):
    m, g = pinned_elastica(80, end_slope=1.0)

    def with_force(F):  # the same eager ops every time (their own kernels compile once, below)
        return eqx.tree_at(lambda mm: mm.scene.loads[0].force, m, jnp.stack([-jnp.asarray(F), jnp.asarray(0.0)]))

    assert bool(S.solve(with_force(9.5), g, stability=False, linear_solver="sparse").converged)  # warms `converged`
    with count_compiles() as c:
        for F in (10.0, 11.0, 12.5):
            eq = S.solve(with_force(F), g, stability=False, linear_solver="sparse")
            assert bool(eq.converged)
    assert c["n"] == 0


def test_auto_picks_by_size_and_dtype():
    small = assemble(pinned_elastica_scene(12.0), 8)
    big = assemble(pinned_elastica_scene(12.0), 120)
    y = jnp.zeros((small.n_y,))
    assert S._pick_linear_solver(small, y, "auto") == "dense"
    assert S._pick_linear_solver(big, jnp.zeros((big.n_y,)), "auto") == "sparse"
    assert S._pick_linear_solver(big, jnp.zeros((big.n_y,), jnp.float32), "auto") == "dense"
    with pytest.raises(ValueError, match="linear_solver must be one of"):
        S.solve(small, linear_solver="cholesky")
    with jax.enable_x64(False):
        m32 = assemble(pinned_elastica_scene(12.0), 8)
        with pytest.raises(ValueError, match="linear_solver='sparse' needs float64"):
            S.solve(m32, linear_solver="sparse")


def test_superlu_backend_agrees_and_reports_singular(monkeypatch):
    """The host SuperLU backend (large models) gives the KLU answer; a singular step matrix
    gives a NaN step (converged False), not a crash."""
    m, g = pinned_elastica(30, end_slope=1.0)
    klu = S.solve(m, g, stability=False, linear_solver="sparse")
    monkeypatch.setattr(S, "KLU_MAX_UNKNOWNS", 0)
    sup = S.solve(m, g, stability=False, linear_solver="sparse")
    assert bool(sup.converged)
    np.testing.assert_allclose(np.asarray(sup.y), np.asarray(klu.y), rtol=0, atol=1e-12)
    from jaxdeploy.rods.core.sparse import _superlu_host

    x = _superlu_host(np.array([0, 1], np.int32), np.array([0, 1], np.int32), 2, np.array([1.0, 0.0]),
                      np.ones(2), transpose=False)
    assert np.all(np.isnan(x))


@pytest.mark.slow
def test_continuation_sparse_equals_dense():
    m, g = pinned_elastica(40, end_slope=0.5)
    F0 = -float(m.scene.loads[0].force[0])
    models = S.stack_models([eqx.tree_at(lambda mm: mm.scene.loads[0].force, m, jnp.stack([-jnp.asarray(F), jnp.asarray(0.0)]))
                             for F in F0 * np.array([1.0, 1.1, 1.2])])
    d = S.continuation(models, g, linear_solver="dense")
    s = S.continuation(models, g, linear_solver="sparse")
    assert bool(np.all(s.converged)) and bool(np.all(s.stable))
    np.testing.assert_allclose(np.asarray(s.y), np.asarray(d.y), rtol=0, atol=1e-10)


def test_sparse_stability_verdict_matches_dense():
    """Inertia verdict (no eigendecomposition) on the stable bent and unstable straight elastica."""
    m, g = pinned_elastica(24, end_slope=1.0)
    verdict = jax.jit(S.sparse_stability)
    for y0 in (g, initial_guess(m)):
        eq = S.solve(m, y0, linear_solver="dense")
        assert bool(eq.converged)
        assert float(verdict(m, eq.y)) == (1.0 if bool(eq.stable) else 0.0)
    assert float(verdict(m, S.solve(m, g, linear_solver="dense").y)) == 1.0


@pytest.mark.slow
def test_richardson_beats_the_fine_resolution():
    """Pinned elastica amplitude: extrapolating 16 and 32 segments is >= 10x closer to the
    closed form than 32 segments alone."""
    from jaxdeploy.rods.core.richardson import richardson
    from jaxdeploy.rods.continuum import elastica_closed_form
    from jaxdeploy.rods.scenes.elastica import elastica_guess

    cf = elastica_closed_form(1.0, 1.0, end_slope=1.0)
    F, a = cf.force, cf.amplitude
    r = richardson(lambda m, eq: chord_amplitude(eq.nodes[0]), pinned_elastica_scene(F), 16, guess=elastica_guess,
                   stability=False)
    assert bool(r.converged)
    err_fine, err_r = abs(float(r.fine) - a), abs(float(r.value) - a)
    assert err_r < err_fine / 10
    assert float(r.error_estimate) == pytest.approx(err_fine, rel=0.2)  # a posteriori estimate of the fine error
    with pytest.raises(ValueError, match="n_segments must be an integer >= 2"):
        richardson(lambda m, eq: 0.0, pinned_elastica_scene(F), 1)


@pytest.mark.slow
def test_inertia_path_eigenvalue_matches_dense():
    """Above DENSE_STABILITY_MAX primal unknowns the sparse path's min_eigenvalue and mode
    (shift-invert Lanczos) equal the dense reduced-Hessian eigenpair: bent (stable) and
    straight at 10 F_c (three negative modes, F_k = k^2 F_c); never NaN."""
    m, g = pinned_elastica(S.DENSE_STABILITY_MAX + 2, end_slope=1.0)
    assert m.n_q > S.DENSE_STABILITY_MAX
    F_c = float(np.pi**2)
    straight = eqx.tree_at(lambda mm: mm.scene.loads[0].force, m, jnp.asarray([-10 * F_c, 0.0]))
    for model, y0, stable in ((m, g, True), (straight, initial_guess(m), False)):
        eq = S.solve(model, y0, linear_solver="sparse")
        assert bool(eq.converged) and bool(eq.stable) == stable
        lmin, mode = S.stability(model, eq.y)
        assert np.isfinite(float(eq.min_eigenvalue))
        assert float(eq.min_eigenvalue) == pytest.approx(float(lmin), rel=1e-8, abs=1e-10)
        assert abs(float(jnp.dot(eq.mode, mode))) == pytest.approx(1.0, abs=1e-8)


@pytest.mark.slow
def test_host_packed_solve_equals_traced(monkeypatch):
    """A concrete model above PACK_MIN_LEAVES leaves enters the compiled solve as host-stacked
    arrays (scene leaves as empty placeholders): same equilibrium and load ramp as the traced
    stacking, on a scene with every packed parameter kind (curvatures, weights, joint
    offsets, supports, loads, torques, a tie)."""
    m = assemble(random_scene(3), 6)
    traced = S.solve(m, linear_solver="sparse", load_steps=2, stability=False)
    monkeypatch.setattr(S, "PACK_MIN_LEAVES", 4)
    packed = S.solve(m, linear_solver="sparse", load_steps=2, stability=False)
    assert bool(traced.converged) and bool(packed.converged)
    assert any(e.packed for e in S._DISPATCH.values())  # the packed variant was compiled
    np.testing.assert_allclose(np.asarray(packed.y), np.asarray(traced.y), rtol=0, atol=1e-12)


@pytest.mark.parametrize("linear_solver", [pytest.param("dense", marks=pytest.mark.slow), "sparse"])
def test_residual_is_the_residual_at_the_returned_state(linear_solver):
    """``residual`` comes from the Newton solver's last residual (no second evaluation):
    it must equal ``max|kkt_residual(y)|`` recomputed at the returned ``y``, for a converged
    solve, one stopped by ``max_steps`` mid-way (unconverged) and one stopped right after the
    damped restart (15 plain Newton steps not reaching the tolerance, then one damped step)."""
    from jaxdeploy.rods.planar.discrete import with_arrays

    m, g = pinned_elastica(24, force=11.36701704)
    for max_steps, rtol in ((100, None), (2, None), (16, 1e-300)):
        eq = S.solve(m, g, stability=False, linear_solver=linear_solver, max_steps=max_steps, rtol=rtol, atol=rtol)
        again = float(jnp.max(jnp.abs(S.kkt_residual(eq.y, with_arrays(m)))))
        np.testing.assert_allclose(float(eq.residual), again, rtol=1e-10, atol=1e-13)  # round-off at convergence
        if max_steps < 100:
            assert not bool(eq.converged) and again > 0
        else:
            assert bool(eq.converged) and again <= 1e-8
