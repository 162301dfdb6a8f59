"""The stability verdict's two paths (dense eigenpair, sparse inertia + Lanczos), the
"not computed" value of ``solve(..., stability=False)`` and the compiled-solve cache."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxdeploy.rods.core import sparse as SP
from jaxdeploy.rods.planar import stability as T
from jaxdeploy.rods.planar import solve as S
from jaxdeploy.rods.planar.discrete import assemble
from jaxdeploy.rods.scenes.elastica import pinned_elastica, pinned_elastica_scene


@pytest.mark.parametrize("which,k", [("LA", 1), ("SA", 1), ("SA", 3)])
def test_lanczos_matches_eigh(which, k):
    """Extreme eigenpairs of a symmetric matrix with a spread spectrum (both signs and a
    null space, as the shift-invert operator has) agree with LAPACK's eigh."""
    rng = np.random.default_rng(3)
    n = 80
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    lam = np.concatenate([1.0 / np.linspace(0.5, 40.0, n - 10) * np.sign(np.arange(n - 10) - 3 + 0.5), np.zeros(10)])
    A = (Q * lam) @ Q.T
    w_ref = np.linalg.eigvalsh(A)
    w, v = SP._lanczos(lambda x: A @ x, n, k, which, rng.standard_normal(n))
    ref = w_ref[-k:] if which == "LA" else w_ref[:k]
    np.testing.assert_allclose(w, ref, rtol=1e-10, atol=0)
    for i in range(k):  # eigenvectors: residual of the Ritz pair
        assert np.linalg.norm(A @ v[:, i] - w[i] * v[:, i]) < 1e-7 * np.abs(w).max()


def test_sparse_path_unstable_rod_matches_dense():
    """A straight pinned column above Euler's load (F = 1.1 pi^2 B / L^2) is unstable: the
    sparse path (inertia counts a negative direction, Lanczos finds it) gives the dense
    path's most negative eigenvalue to 1e-8 and an unstable verdict; below the load stable."""
    n = 80
    for factor, stable in ((0.9, True), (1.1, False)):
        m = assemble(pinned_elastica_scene(factor * np.pi**2), n)
        assert m.n_q > T.DENSE_STABILITY_MAX
        eq = S.solve(m, linear_solver="sparse")
        assert bool(eq.converged) and bool(eq.stable) is stable
        lmin, _ = jax.jit(lambda mm, y: T.stability(S.R.with_arrays(mm), y))(m, eq.y)
        assert np.isfinite(float(eq.min_eigenvalue))
        assert float(eq.min_eigenvalue) == pytest.approx(float(lmin), rel=1e-8, abs=1e-12)
        assert (float(lmin) > 0) is stable
        assert float(jnp.linalg.norm(eq.mode)) == pytest.approx(1.0, abs=1e-10)


def test_stability_false_is_not_computed_and_nan_free():
    m, g = pinned_elastica(30, end_slope=1.0)
    for kind in ("dense", "sparse"):
        eq = S.solve(m, g, stability=False, linear_solver=kind)
        assert bool(eq.converged)
        assert eq.min_eigenvalue is None and eq.mode is None and not eq.stability_computed
        assert not bool(eq.stable)
        for leaf in jax.tree_util.tree_leaves(eq):
            if jnp.issubdtype(jnp.asarray(leaf).dtype, jnp.floating):
                assert np.all(np.isfinite(np.asarray(leaf)))
        with pytest.raises(ValueError, match="stability=True"):
            S.perturb(m, eq, 0.1)
    full = S.solve(m, g)
    assert full.stability_computed and bool(full.stable) and float(full.min_eigenvalue) > 0


def test_compiled_entry_reused_for_new_values(count_compiles):
    """One compiled solve per topology, options and dtype: a new force, a new guess and a
    fresh model object reuse it (no compilation), a different solver choice does not."""
    m, g = pinned_elastica(40, end_slope=1.0)
    S.solve(m, g, stability=False)
    n_entries = len(S._DISPATCH)
    with count_compiles() as c:
        for slope in (0.8, 1.1):
            m2, g2 = pinned_elastica(40, end_slope=slope)
            eq = S.solve(m2, g2, stability=False)
            assert bool(eq.converged)
    assert c["n"] == 0 and len(S._DISPATCH) == n_entries
    S.solve(m, g, stability=False, linear_solver="dense")
    assert len(S._DISPATCH) == n_entries + 1


def test_cached_option_checks_still_refuse():
    """A remembered valid option set does not let an invalid one through."""
    m, g = pinned_elastica(20, end_slope=1.0)
    S.solve(m, g, stability=False, max_steps=50, rtol=1e-10)
    for kw, field in ((dict(max_steps=0), "max_steps"), (dict(max_steps=50.0), "max_steps"),
                      (dict(rtol=-1e-10), "rtol"), (dict(rtol=jnp.asarray(-1.0)), "rtol"),
                      (dict(stability_tol=float("nan")), "stability_tol")):
        with pytest.raises(ValueError, match=field):
            S.solve(m, g, stability=False, **kw)
    with pytest.raises(ValueError, match="guess"):
        S.solve(m, g[:-1], stability=False)
    with pytest.raises(ValueError, match="finite"):
        S.solve(m, g.at[0].set(jnp.nan), stability=False)
