"""Equilibrium of a spatial rod network: KKT Newton on the stationarity of the Lagrangian
``L = U(x) + lambda . c(x)``, a stability verdict and implicit gradients (optimistix
``ImplicitAdjoint``), by one of two linear-algebra paths (``linear_solver=``):

* ``"dense"`` (or a lineax solver instance): reduced coordinates (:func:`kkt_residual`),
  ``optimistix.Newton`` with a dense lineax solve (``LU`` by default) and a
  Levenberg-Marquardt fallback; the Jacobian is formed by ``jacfwd`` (``n`` products) and
  factored densely, ``O(n^3)`` per step: for small networks. A scene with exact symmetries
  (a rod pinned at both ends can spin about its chord) has a singular KKT matrix: pass
  ``linear_solver=lineax.SVD()`` (minimum-norm Newton steps).
* ``"sparse"``: maximal coordinates with closure constraints
  (:mod:`jaxdeploy.rods.spatial._sparse`: every row local), the Jacobian from its stencil by
  coloured products, KLU / SuperLU factorisation (:class:`jaxdeploy.rods.sparse.SparseKLU`),
  the planar solver's :class:`~jaxdeploy.rods.solve.DampedNewton`; ``O(n)`` per step.
  Float64 only. Stability from the inertia of the KKT factorisation (no eigenvalue) above
  ``DENSE_STABILITY_MAX`` reduced unknowns (no eigenvalue, ``min_eigenvalue`` NaN), from the dense reduced Hessian below.
* ``"auto"`` (default): sparse from :data:`AUTO_SPARSE_MIN_UNKNOWNS` reduced unknowns plus
  multipliers on, in float64.

Both paths give the same equilibrium and gradients to round-off (``tests/test_spatial_sparse.py``).
Measured costs: ``benchmarks/RESULTS_gridshell.md``.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import lineax as lx
import numpy as np
import optimistix as optx

from jaxdeploy.results import RESULTS, from_optimistix, is_successful, where
from jaxdeploy.rods.solve import KLU_MAX_UNKNOWNS, DampedNewton
from jaxdeploy.rods.sparse import SparseKLU, inertia_verdict, sparse_jacobian_values
from jaxdeploy.rods.spatial import _sparse as S
from jaxdeploy.rods.spatial._assemble import initial_guess
from jaxdeploy.rods.spatial._model import (SpatialModel, axial_strain, constraints, edge_strain, energy, energy_of,
                                           frames, nodes)

#: Reduced unknowns above which the spatial verdict comes from the sparse inertia (its own
#: switch: the planar one, :data:`jaxdeploy.rods.stability.DENSE_STABILITY_MAX`, was measured
#: on the planar Lanczos path).
DENSE_STABILITY_MAX = 400

__all__ = ["Equilibrium3", "kkt_residual", "solve3", "stability3", "AUTO_SPARSE_MIN_UNKNOWNS"]

#: ``linear_solver="auto"`` picks the sparse path from this many reduced unknowns plus
#: multipliers on (float64). Measured: benchmarks/RESULTS_gridshell.md.
AUTO_SPARSE_MIN_UNKNOWNS = 150


def lagrangian(x, lam, model):
    return energy(x, model) + jnp.dot(lam, constraints(x, model))


def kkt_residual(y, model: SpatialModel):
    """``(dL/dx, c(x))`` for ``y = (x, lambda)``."""
    nx = model.n_x
    x, lam = y[:nx], y[nx:]
    g = jax.grad(lagrangian)(x, lam, model)
    return jnp.concatenate([g, constraints(x, model)])


class Equilibrium3(eqx.Module):
    """A solve's outcome: ``x`` (reduced unknowns: rod starts and Cayley vectors), ``multipliers``
    (of the model's constraints, physical units), ``nodes`` (n, 3) m, ``frames`` (E, 4),
    ``energy`` J; ``result``: a :class:`jaxdeploy.results.RESULTS` member (``successful``; or
    the Newton iteration's failure such as ``max_steps_reached`` or ``singular``,
    ``residual_too_large``, ``nonfinite``), ``converged`` derived from it; ``residual``
    (max-norm of the KKT residual: in J per unit of the unknowns on the dense path,
    dimensionless (scaled by ``max B / l``) on the sparse path), ``steps`` (Newton plus any
    fallback steps), ``max_axial_strain``; when asked ``stable`` and ``min_eigenvalue`` (of the
    reduced Hessian, J per unit of the unknowns; NaN where the verdict comes from the inertia
    of the sparse factorisation)."""

    x: jnp.ndarray
    multipliers: jnp.ndarray
    nodes: jnp.ndarray
    frames: jnp.ndarray
    energy: jnp.ndarray
    result: RESULTS
    residual: jnp.ndarray
    steps: jnp.ndarray
    max_axial_strain: jnp.ndarray
    stable: jnp.ndarray | None = None
    min_eigenvalue: jnp.ndarray | None = None

    @property
    def converged(self) -> jnp.ndarray:
        """The solve succeeded (derived from ``result``)."""
        return is_successful(self.result)


def stability3(model: SpatialModel, x, lam, tol=1e-8):
    """``(stable, min_eigenvalue)``: the Hessian of the Lagrangian reduced to the tangent space of
    the constraints, ``Z^T H Z`` with ``Z`` the last ``n - m`` columns of the complete QR of
    ``(dc/dx)^T`` (assumes independent constraints). Exact symmetries give zero eigenvalues; the
    verdict is ``min_eigenvalue > -tol * max|eigenvalue|``."""
    H = jax.hessian(lagrangian)(x, lam, model)
    J = jax.jacfwd(constraints)(x, model)
    m = J.shape[0]
    if m == 0:
        Hr = H
    else:
        Q, _ = jnp.linalg.qr(J.T, mode="complete")
        Z = Q[:, m:]
        Hr = Z.T @ H @ Z
    ev = jnp.linalg.eigvalsh(0.5 * (Hr + Hr.T))
    lo = ev[0]
    scale = jnp.max(jnp.abs(ev))
    return lo > -tol * scale, lo


@eqx.filter_jit
def _solve(model, y0, rtol, atol, max_steps, linear_solver, stability):
    sol = optx.root_find(
        kkt_residual, optx.Newton(rtol=rtol, atol=atol, linear_solver=linear_solver), y0, args=model,
        max_steps=max_steps, throw=False,
    )
    newton_ok = (sol.result == optx.RESULTS.successful) & jnp.all(jnp.isfinite(sol.value))

    # Fallback when Newton fails (an undamped step through a near-singular KKT matrix, e.g. at
    # a symmetric configuration): Levenberg-Marquardt on |r|^2 from the same guess, damped and
    # still quadratically convergent at a regular root. Runs only when needed (lax.cond).
    def fallback(_):
        lm = optx.least_squares(
            kkt_residual, optx.LevenbergMarquardt(rtol=rtol, atol=atol), y0, args=model,
            max_steps=4 * max_steps, throw=False,
        )
        return lm.value, lm.result == optx.RESULTS.successful, lm.stats["num_steps"]

    y, lm_ok, lm_steps = jax.lax.cond(newton_ok, lambda _: (sol.value, jnp.array(True), sol.stats["num_steps"] * 0),
                                      fallback, None)
    nx = model.n_x
    x, lam = y[:nx], y[nx:]
    r = kkt_residual(y, model)
    res = jnp.max(jnp.abs(r)) if r.size else jnp.zeros(())
    q = frames(model, x)
    tol = 1e3 * (atol + rtol * jnp.max(jnp.abs(y)))
    result = where(lm_ok, where(res < tol, RESULTS.successful, RESULTS.residual_too_large),
                   from_optimistix(sol.result))
    result = where(newton_ok, RESULTS.successful, result)
    result = where(jnp.all(jnp.isfinite(y)) & jnp.isfinite(res), result, RESULTS.nonfinite)
    stable = lo = None
    if stability:
        stable, lo = stability3(model, jax.lax.stop_gradient(x), jax.lax.stop_gradient(lam))
        stable = stable & is_successful(result)
    return Equilibrium3(x=x, multipliers=lam, nodes=nodes(model, x, q), frames=q, energy=energy(x, model),
                        result=result, residual=res, steps=sol.stats["num_steps"] + lm_steps,
                        max_axial_strain=axial_strain(model, x), stable=stable, min_eigenvalue=lo)


#: Diagonal regularisation of the sparse Newton matrix (scaled units; + on the primal rows, -
#: on the multiplier rows): keeps KLU from failing hard on an exactly singular step matrix
#: (a symmetry of the scene); the residual is untouched, the adjoint solve unshifted.
_SPARSE_SHIFT = 1e-12


def _sparse_solvers(model):
    pattern = S.spatial_kkt_pattern(model)
    backend = "klu" if pattern.n < KLU_MAX_UNKNOWNS else "superlu"
    npr = S.n_ext_primal(model)
    shift = np.concatenate([np.full(npr, _SPARSE_SHIFT), np.full(pattern.n - npr, -_SPARSE_SHIFT)])
    return pattern, SparseKLU(pattern, jnp.asarray(shift), backend), SparseKLU(pattern, None, backend)


def sparse_stability3(model: SpatialModel, y, tol=1e-8):
    """Stability verdict (1.0 stable, 0.0 unstable, NaN undecided) at the maximal-coordinate
    state ``y`` (closure multipliers included: they carry the rods' internal forces):
    ``Z^T (H + tol I) Z`` positive definite on the constraints' tangent space (``H`` the Hessian
    of the Lagrangian scaled by ``max B / l``), from the inertia of the regularised KKT matrix
    (:func:`jaxdeploy.rods.sparse.inertia_verdict`). One sparse factorisation; no gradient flows."""
    y = jax.lax.stop_gradient(y)
    model = jax.lax.stop_gradient(model)
    pattern = S.spatial_kkt_pattern(model)
    op = lx.linearise(lx.JacobianLinearOperator(lambda z, a: S.ext_residual(z, a), y, model))
    vals = sparse_jacobian_values(op.mv, op.transpose().mv, pattern, y.dtype)
    npr = S.n_ext_primal(model)
    return inertia_verdict(pattern, vals, npr, jnp.arange(pattern.n) >= npr, tol)


@eqx.filter_jit
def _solve_sparse(model, y0, rtol, atol, max_steps, stability):
    pattern, newton_ls, adjoint_ls = _sparse_solvers(model)
    sol = optx.root_find(S.ext_residual, DampedNewton(rtol, atol, linear_solver=newton_ls), y0, args=model,
                         max_steps=max_steps, throw=False, adjoint=optx.ImplicitAdjoint(linear_solver=adjoint_ls))
    y = sol.value
    r = jax.lax.stop_gradient(S.ext_residual(y, model))
    res = jnp.max(jnp.abs(r))
    result = where(res <= 1e3 * atol, from_optimistix(sol.result), RESULTS.residual_too_large)
    result = where(sol.result == optx.RESULTS.successful, result, from_optimistix(sol.result))
    result = where(jnp.all(jnp.isfinite(y)) & jnp.isfinite(res), result, RESULTS.nonfinite)
    x, lam, X, phi = S.from_extended(model, y)
    q = frames(model, x)
    stable = lo = None
    if stability:
        if model.n_x <= DENSE_STABILITY_MAX:
            stable, lo = stability3(model, jax.lax.stop_gradient(x), jax.lax.stop_gradient(lam))
        else:
            stable, lo = sparse_stability3(model, y) == 1, jnp.asarray(jnp.nan, y.dtype)
        stable = stable & is_successful(result)
    return Equilibrium3(x=x, multipliers=lam, nodes=X, frames=q, energy=energy_of(model, X, phi, q), result=result,
                        residual=res, steps=sol.stats["num_steps"], max_axial_strain=edge_strain(model, X),
                        stable=stable, min_eigenvalue=lo)


_LINEAR_SOLVERS = ("auto", "dense", "sparse")


def solve3(model: SpatialModel, guess=None, *, rtol=1e-10, atol=1e-10, max_steps=100,
           linear_solver="auto", stability=False) -> Equilibrium3:
    """Equilibrium of ``model`` from ``guess`` (unknowns ``x``, or ``(x, multipliers)``, or an
    :class:`Equilibrium3`; default: the layout). ``linear_solver``: ``"auto"`` (default),
    ``"dense"``, ``"sparse"`` (module docstring), or a lineax solver for the dense KKT step
    (``SVD`` for scenes with exact symmetries). Jitted (compiled once per topology and path);
    differentiable in every leaf of ``model`` through the implicit function theorem. Never
    raises for non-convergence: read ``result`` / ``converged``."""
    if not isinstance(model, SpatialModel):
        raise ValueError(f"model must be a SpatialModel (see jaxdeploy.rods.spatial.assemble), got {type(model).__name__}")
    if guess is None:
        guess = initial_guess(model)
    if isinstance(guess, Equilibrium3):
        guess = (guess.x, guess.multipliers)
    x0, lam0 = guess if isinstance(guess, tuple) else (guess, jnp.zeros(model.n_constraints, guess.dtype))
    x0, lam0 = jnp.asarray(x0), jnp.asarray(lam0)
    if x0.shape != (model.n_x,) or lam0.shape != (model.n_constraints,):
        raise ValueError(f"guess must hold x of shape ({model.n_x},) and multipliers of shape "
                         f"({model.n_constraints},), got {x0.shape} and {lam0.shape}")
    f64 = jnp.dtype(x0.dtype) == jnp.float64
    if isinstance(linear_solver, str):
        if linear_solver not in _LINEAR_SOLVERS:
            raise ValueError(f"linear_solver must be one of {_LINEAR_SOLVERS} or a lineax solver, got {linear_solver!r}")
        if linear_solver == "sparse" and not f64:
            raise ValueError(f"linear_solver='sparse' needs float64 (KLU is double precision), got dtype {x0.dtype}")
        if linear_solver == "auto":
            big = model.n_x + model.n_constraints >= AUTO_SPARSE_MIN_UNKNOWNS
            linear_solver = "sparse" if (f64 and big) else "dense"
    if linear_solver == "sparse":
        y0 = S.to_extended(model, x0, lam0, nodes(model, x0))
        return _solve_sparse(model, y0, rtol, atol, max_steps, stability)
    if linear_solver == "dense":
        linear_solver = lx.LU()
    return _solve(model, jnp.concatenate([x0, lam0]), rtol, atol, max_steps, linear_solver, stability)
