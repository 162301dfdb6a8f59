"""Stability of an equilibrium: the reduced Hessian's verdict, smallest eigenvalue and mode.

The quantity: the smallest eigenvalue ``mu_min`` of the Hessian of the Lagrangian projected
on the null space ``Z`` of the active constraint Jacobian (equalities, taut ties, touching
contacts), ``Z^T H Z``, in units of ``B_ref / L_ref`` per (dimensionless coordinate)^2;
``stable`` is ``mu_min > -stability_tol`` (``docs/theory/rods.md#stability``).

Two paths, picked by size on the sparse solver path (``DENSE_STABILITY_MAX``, the rods layer's
one policy: :data:`jaxdeploy.rods.core.equilibrium.DENSE_STABILITY_MAX`):

- dense (:func:`stability`): the Hessian and the constraint Jacobian in JAX, the null space
  by SVD and the eigenpair by ``eigh`` in LAPACK (``pure_callback``), ``O(n^3)``;
- sparse (:func:`sparse_min_eig`): the verdict from the inertia of one symmetric sparse
  factorisation of the regularised KKT matrix (Sylvester), then shift-invert Lanczos on one
  sparse LU of the saddle matrix for ``mu_min`` and its mode
  (:func:`jaxdeploy.rods.core.sparse.inertia_min_eig`), ``O(n)`` per triangular solve.

No gradient flows through either (a verdict is not differentiated) and no NaN comes out:
a diverged (non-finite) state reads ``-inf`` (unstable).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from jaxdeploy.rods.planar import discrete as R
from jaxdeploy.rods.planar.kkt import kkt_residual
from jaxdeploy.rods.core.equilibrium import DENSE_STABILITY_MAX
from jaxdeploy.rods.core.kkt_pattern import kkt_pattern
from jaxdeploy.rods.core.sparse import inertia_min_eig, inertia_verdict, sparse_jacobian_values

__all__ = ["DENSE_STABILITY_MAX", "stability", "sparse_stability", "sparse_min_eig", "verdict"]


def _active_inequalities(model: R.Model, q, mu):
    """Active mask (taut ties, touching contacts) and Jacobian rows of the inequalities."""
    rows, act = [], []
    nt = len(model.ties)
    if nt:
        g = R.tie_gaps(model, q)
        act.append((g > -1e-8) | (mu[:nt] > 1e-8))
        rows.append(jax.jacfwd(R.tie_gaps, argnums=1)(model, q))
    if model.n_contacts:
        g = R.contact_gaps(model, q)
        act.append((g > -1e-8) | (mu[nt:] > 1e-8))
        rows.append(jax.jacfwd(R.contact_gaps, argnums=1)(model, q))
    return act, rows


def _host_reduced_min_eig(H, A):
    """NumPy (LAPACK) reduced-Hessian eigenpair: null space of ``A`` by SVD, then ``eigh``."""
    H = np.asarray(H)
    A = np.asarray(A)
    n = H.shape[0]
    if not (np.all(np.isfinite(H)) and np.all(np.isfinite(A))):
        # a diverged state (NaN/inf): not stable (-inf, as the sparse path), and LAPACK's SVD
        # would raise on it
        return np.asarray(-np.inf, H.dtype), np.zeros(n, H.dtype)
    if A.shape[0]:
        _, s, vt = np.linalg.svd(A, full_matrices=True)
        tol = np.finfo(H.dtype).eps ** 0.5 * max(float(s.max(initial=0.0)), 1.0)
        rank = int(np.sum(s > tol))
        Z = vt[rank:].T
    else:
        Z = np.eye(n, dtype=H.dtype)
    if Z.shape[1] == 0:
        return np.asarray(np.inf, H.dtype), np.zeros(n, H.dtype)
    M = Z.T @ H @ Z
    M = (M + M.T) / 2
    if not np.all(np.isfinite(M)):
        return np.asarray(-np.inf, H.dtype), np.zeros(n, H.dtype)
    w, v = np.linalg.eigh(M)
    return np.asarray(w[0], H.dtype), (Z @ v[:, 0]).astype(H.dtype)


def stability(model: R.Model, y):
    """``(min_eigenvalue, mode)`` of the reduced Hessian at ``y`` (no gradient flows).

    The Hessian of the Lagrangian and the active constraint Jacobian are built in JAX; the
    projection and the symmetric eigenproblem run in NumPy/LAPACK through
    ``jax.pure_callback`` (a pure function, vmap-safe). Why: with jax 0.10.2 on CPU,
    ``jnp.linalg.eigh``/``svd`` of a 103 x 103 matrix take 25-65 ms here against ~1.6 ms in
    LAPACK, and the verdict is never differentiated.
    """
    y = jax.lax.stop_gradient(y)
    model = jax.lax.stop_gradient(model)
    q, lam, mu = R.split_state(model, y)
    H = jax.hessian(R.lagrangian, argnums=1)(model, q, lam, mu)
    n = H.shape[0]
    rows = [jnp.zeros((0, n), H.dtype)]
    if model.n_eq:
        rows.append(jax.jacfwd(R.constraints, argnums=1)(model, q))
    for active, G in zip(*_active_inequalities(model, q, mu)):
        rows.append(G * active[:, None].astype(H.dtype))
    A = jnp.concatenate(rows)
    out = (jax.ShapeDtypeStruct((), H.dtype), jax.ShapeDtypeStruct((n,), H.dtype))
    return jax.pure_callback(_host_reduced_min_eig, out, H, A, vmap_method="sequential")




def _sparse_stability_inputs(model: R.Model, y):
    """``(pattern, values, active)`` of the KKT Jacobian at ``y`` for the inertia path:
    ``active`` marks the multiplier columns that count (equalities and taut ties)."""
    y = jax.lax.stop_gradient(y)
    model = jax.lax.stop_gradient(model)
    pattern = kkt_pattern(model)
    _, mv = jax.linearize(lambda z: kkt_residual(z, model), y)
    tr = jax.linear_transpose(mv, y)
    vals = sparse_jacobian_values(mv, lambda u: tr(u)[0], pattern, y.dtype)
    active = jnp.arange(model.n_y) >= model.n_q
    if model.ties or model.n_contacts:
        q, _, mu = R.split_state(model, y)
        taut = jnp.concatenate(_active_inequalities(model, q, mu)[0])
        active = active & jnp.concatenate([jnp.ones((model.n_q + model.n_eq,), bool), taut])
    return pattern, vals, active


def sparse_stability(model: R.Model, y, stability_tol: float = 1e-9):
    """Stability verdict without an eigendecomposition: 1.0 stable, 0.0 unstable, NaN undecided.

    ``Z^T (H + stability_tol I) Z`` (reduced Hessian of the Lagrangian on the null space of
    the active constraints: equalities and taut ties) is positive definite iff the regularised
    KKT matrix ``[[H + tol I, C^T], [C, -delta I]]`` has exactly ``m`` negative pivots in a
    symmetric (unpivoted) sparse factorisation (Sylvester's law of inertia, Finsler's lemma;
    see :func:`jaxdeploy.rods.core.sparse.inertia_verdict`). Same verdict as :func:`stability`'s
    ``min_eigenvalue > -stability_tol``; cost one sparse factorisation (no gradient flows).
    """
    pattern, vals, active = _sparse_stability_inputs(model, y)
    return inertia_verdict(pattern, vals, model.n_q, active, stability_tol)


def sparse_min_eig(model: R.Model, y, stability_tol: float = 1e-9):
    """``(verdict, min_eigenvalue, mode)`` on the sparse path (no dense eigendecomposition):
    the inertia verdict of :func:`sparse_stability` (1.0 stable, 0.0 unstable), then the
    smallest eigenvalue of the reduced Hessian (same units as :func:`stability`) and its unit
    eigenvector in primal coordinates by shift-invert Lanczos on one sparse factorisation
    (:func:`jaxdeploy.rods.core.sparse.inertia_min_eig`). Finite, never NaN (``-inf`` only for a
    non-finite Hessian); with more than ``MAX_NEGATIVE_MODES`` negative directions the value
    is the most negative of those resolved (an upper bound; the verdict stays exact)."""
    pattern, vals, active = _sparse_stability_inputs(model, y)
    return inertia_min_eig(pattern, vals, model.n_q, active, stability_tol)


def verdict(model: R.Model, y, converged, stability_tol: float, linear_solver: str):
    """``(stable, min_eigenvalue, mode)`` of the equilibrium ``y`` as :func:`jaxdeploy.rods.planar.solve.solve`
    reports them: the sparse path (inertia and Lanczos) for ``linear_solver == "sparse"`` above
    ``DENSE_STABILITY_MAX`` primal unknowns, else the dense eigenpair; ``stable`` also needs
    ``converged``. Never NaN (see the module doc)."""
    if linear_solver == "sparse" and model.n_q > DENSE_STABILITY_MAX:
        v, lmin, mode = sparse_min_eig(model, y, stability_tol)
        return converged & (v == 1), lmin, mode
    lmin, mode = stability(model, y)
    return converged & (lmin > -stability_tol), lmin, jnp.where(jnp.isfinite(mode), mode, 0.0)
