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
  coloured products, KLU / SuperLU factorisation (:class:`jaxdeploy.rods.core.sparse.SparseKLU`),
  the planar solver's :class:`~jaxdeploy.rods.planar.solve.DampedNewton`; ``O(n)`` per step.
  Float64 only. Above ``DENSE_STABILITY_MAX`` reduced unknowns the stability verdict comes from the
  inertia of the KKT factorisation and ``min_eigenvalue`` from shift-invert Lanczos on one sparse
  factorisation (:func:`jaxdeploy.rods.core.sparse.inertia_min_eig`: the reduced Hessian in maximal
  coordinates, scaled by ``max B / l``: its sign is the dense path's, its value is not); below,
  both from the dense reduced Hessian.
* ``"auto"`` (default): sparse from :data:`AUTO_SPARSE_MIN_UNKNOWNS` reduced unknowns plus
  multipliers (contact multipliers included) on, in float64.

A declared contact (:mod:`jaxdeploy.rods.spatial._contact`) adds its multipliers and smoothed
Fischer-Burmeister rows to either path's residual; on the dense path the solve is then the planar
solver's :class:`~jaxdeploy.rods.planar.solve.DampedNewton` too.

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
from jaxdeploy.rods.planar.solve import KLU_MAX_UNKNOWNS, DampedNewton
from jaxdeploy.rods.core.sparse import SparseKLU, inertia_min_eig, sparse_jacobian_values
from jaxdeploy.rods.spatial import _contact as C
from jaxdeploy.rods.spatial import _sparse as S
from jaxdeploy.rods.spatial._assemble import initial_guess
from jaxdeploy.rods.spatial._model import (SpatialModel, axial_strain, constraints, edge_strain, energy, energy_of,
                                           frames, nodes)

#: Reduced unknowns above which the spatial verdict comes from the sparse inertia (its own
#: switch: the planar one, :data:`jaxdeploy.rods.planar.stability.DENSE_STABILITY_MAX`, was measured
#: on the planar Lanczos path).
DENSE_STABILITY_MAX = 400

__all__ = ["Equilibrium3", "kkt_residual", "solve3", "stability3", "AUTO_SPARSE_MIN_UNKNOWNS"]

#: ``linear_solver="auto"`` picks the sparse path from this many reduced unknowns plus
#: multipliers on (float64). Measured: benchmarks/RESULTS_gridshell.md.
AUTO_SPARSE_MIN_UNKNOWNS = 150


def lagrangian(x, lam, model, mu=None):
    """``U + lambda . c`` (J), plus the contact term ``(B_ref / L_ref) mu . g / L_ref`` when declared."""
    out = energy(x, model) + jnp.dot(lam, constraints(x, model))
    if model.contact is not None:
        out = out + C.contact_lagrangian(model, nodes(model, x), mu)
    return out


def _split(model, y):
    nx, m = model.n_x, model.n_constraints
    return y[:nx], y[nx:nx + m], y[nx + m:]


def kkt_residual(y, model: SpatialModel):
    """``(dL/dx, c(x))`` for ``y = (x, lambda)``; with a declared contact ``y = (x, lambda, mu)``
    (``mu`` dimensionless, ``force / F_ref``) and the Fischer-Burmeister rows appended."""
    x, lam, mu = _split(model, y)
    g = jax.grad(lagrangian)(x, lam, model, mu)
    parts = [g, constraints(x, model)]
    if model.contact is not None:
        parts.append(C.contact_fb_rows(model, nodes(model, x), mu))
    return jnp.concatenate(parts)


class Equilibrium3(eqx.Module):
    """A solve's outcome: ``x`` (reduced unknowns: rod starts and Cayley vectors), ``multipliers``
    (of the model's constraints, physical units), ``nodes`` (n, 3) m, ``frames`` (E, 4),
    ``energy`` J; ``result``: a :class:`jaxdeploy.results.RESULTS` member (``successful``; or
    the Newton iteration's failure such as ``max_steps_reached`` or ``singular``,
    ``residual_too_large``, ``nonfinite``), ``converged`` derived from it; ``contact_forces``
    (N, one per contact candidate; None without a declared contact); ``residual``
    (max-norm of the KKT residual: in J per unit of the unknowns on the dense path,
    dimensionless (scaled by ``max B / l``) on the sparse path), ``steps`` (Newton plus any
    fallback steps), ``max_axial_strain``; when asked ``stable`` and ``min_eigenvalue`` (of the
    reduced Hessian: J per unit of the reduced unknowns on the dense stability path; in maximal
    coordinates, dimensionless, on the sparse one (module docstring); never NaN), else both None."""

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
    contact_forces: jnp.ndarray | None = None  # (n_contacts,) N, with a declared contact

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


def stability3_contact(model: SpatialModel, x, lam, mu, tol=1e-8):
    """``(stable, min_eigenvalue)`` with a declared contact: the Hessian of the Lagrangian
    (contact term included) on the null space of the equalities and the *touching* contacts
    (``g > -1e-8 L_ref`` or ``mu > 1e-8``). Touching node-segment gaps are redundant (line
    contact, a shared closest point), so the null space comes from an SVD with a rank
    tolerance (``1e-8`` of the largest singular value) rather than a QR; the range directions
    are shifted far above the spectrum so that the smallest eigenvalue is the null space's."""
    H = jax.hessian(lagrangian)(x, lam, model, mu)
    X = lambda z: nodes(model, z)  # noqa: E731
    Jc = jax.jacfwd(constraints)(x, model)
    Jg = jax.jacfwd(lambda z: C.contact_gaps3(model, X(z)))(x)
    L, _ = C.contact_scales(model)
    act = (C.contact_gaps3(model, X(x)) > -1e-8 * L) | (mu > 1e-8)
    J = jnp.concatenate([Jc, jnp.where(act[:, None], Jg / L, 0.0)])
    n = x.shape[0]
    _, sv, vt = jnp.linalg.svd(J, full_matrices=True)
    rank_tol = 1e-8 * jnp.maximum(jnp.max(sv, initial=0.0), 1e-300)
    null = jnp.concatenate([sv <= rank_tol, jnp.ones(max(0, n - sv.shape[0]), bool)])[:n]
    Hv = vt @ H @ vt.T
    w = null.astype(H.dtype)
    Hn = w[:, None] * Hv * w[None, :]
    scale = jnp.max(jnp.abs(Hn))
    ev = jnp.linalg.eigvalsh(0.5 * (Hn + Hn.T) + (1.0 - w) * (10.0 * scale + 1.0) * jnp.eye(n, dtype=H.dtype))
    lo = ev[0]
    return lo > -tol * jnp.maximum(scale, 1e-300), lo


def _contact_root(model, y0, rtol, atol, max_steps, linear_solver):
    """With a declared contact: the planar solver's :class:`~jaxdeploy.rods.planar.solve.DampedNewton`
    (full Newton steps, then a line-searched restart; the complementarity's kinks make undamped
    steps overshoot), its implicit adjoint through the same linear solver (``SVD`` for scenes
    with exact symmetries)."""
    ls = None if isinstance(linear_solver, lx.LU) else linear_solver
    return optx.root_find(kkt_residual, DampedNewton(rtol, atol, linear_solver=ls), y0, args=model,
                          max_steps=max_steps, throw=False,
                          adjoint=optx.ImplicitAdjoint(linear_solver=linear_solver))


@eqx.filter_jit
def _solve(model, y0, rtol, atol, max_steps, linear_solver, stability):
    if model.contact is not None:
        return _finish(model, _contact_root(model, y0, rtol, atol, max_steps, linear_solver), rtol, atol, stability)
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
    return _finish(model, sol, rtol, atol, stability, y, lm_ok, lm_steps, newton_ok)


def _finish(model, sol, rtol, atol, stability, y=None, lm_ok=None, lm_steps=0, newton_ok=None):
    """The :class:`Equilibrium3` of a root find (``y``, ``lm_ok``, ``newton_ok``: the dense
    path's Levenberg-Marquardt fallback, when it ran)."""
    if y is None:
        y = sol.value
        newton_ok = (sol.result == optx.RESULTS.successful) & jnp.all(jnp.isfinite(y))
        lm_ok = jnp.asarray(False)
    x, lam, mu = _split(model, y)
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
        sg = jax.lax.stop_gradient
        if model.contact is None:
            stable, lo = stability3(model, sg(x), sg(lam))
        else:
            stable, lo = stability3_contact(model, sg(x), sg(lam), sg(mu))
        stable = stable & is_successful(result)
    forces = None if model.contact is None else mu * C.contact_scales(model)[1]
    return Equilibrium3(x=x, multipliers=lam, nodes=nodes(model, x, q), frames=q, energy=energy(x, model),
                        result=result, residual=res, steps=sol.stats["num_steps"] + lm_steps,
                        max_axial_strain=axial_strain(model, x), stable=stable, min_eigenvalue=lo,
                        contact_forces=forces)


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
    """``(stable, min_eigenvalue)`` at the maximal-coordinate state ``y`` (closure multipliers
    included: they carry the rods' internal forces): ``Z^T (H + tol I) Z`` positive definite on
    the constraints' tangent space (``H`` the Hessian of the Lagrangian scaled by ``max B / l``),
    from the inertia of the regularised KKT matrix, and the smallest eigenvalue of ``Z^T H Z`` by
    shift-invert Lanczos (:func:`jaxdeploy.rods.core.sparse.inertia_min_eig`; never NaN: ``-inf`` for
    a non-finite Hessian). Host-side sparse factorisations; no gradient flows."""
    y = jax.lax.stop_gradient(y)
    model = jax.lax.stop_gradient(model)
    pattern = S.spatial_kkt_pattern(model)
    op = lx.linearise(lx.JacobianLinearOperator(lambda z, a: S.ext_residual(z, a), y, model))
    vals = sparse_jacobian_values(op.mv, op.transpose().mv, pattern, y.dtype)
    npr = S.n_ext_primal(model)
    active = jnp.arange(pattern.n) >= npr
    if model.contact is not None:  # touching contacts count as constraints, the others not
        X, mu_c = S.from_extended(model, y)[2], S.contact_multipliers(model, y)
        L, _ = C.contact_scales(model)
        touching = (C.contact_gaps3(model, X) > -1e-8 * L) | (mu_c > 1e-8)
        active = active & jnp.concatenate([jnp.ones(pattern.n - model.n_contacts, bool), touching])
    verdict, lo, _ = inertia_min_eig(pattern, vals, npr, active, tol)
    return verdict == 1, lo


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
    mu_c = S.contact_multipliers(model, y)
    q = frames(model, x)
    stable = lo = None
    if stability:
        sg = jax.lax.stop_gradient
        if model.n_x <= DENSE_STABILITY_MAX and model.contact is not None:
            stable, lo = stability3_contact(model, sg(x), sg(lam), sg(mu_c))
        elif model.n_x <= DENSE_STABILITY_MAX:
            stable, lo = stability3(model, jax.lax.stop_gradient(x), jax.lax.stop_gradient(lam))
        else:
            stable, lo = sparse_stability3(model, y)
        stable = stable & is_successful(result)
    forces = None if model.contact is None else mu_c * C.contact_scales(model)[1]
    return Equilibrium3(x=x, multipliers=lam, nodes=X, frames=q, energy=energy_of(model, X, phi, q, S.ext_strains(model, y)),
                        result=result,
                        residual=res, steps=sol.stats["num_steps"], max_axial_strain=edge_strain(model, X),
                        stable=stable, min_eigenvalue=lo, contact_forces=forces)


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
        mu = None if guess.contact_forces is None or model.contact is None else \
            guess.contact_forces / C.contact_scales(model)[1]
        guess = (guess.x, guess.multipliers) if mu is None else (guess.x, guess.multipliers, mu)
    if not isinstance(guess, tuple):
        guess = (guess,)
    if not 1 <= len(guess) <= 3:
        raise ValueError(f"guess must be x, (x, multipliers) or (x, multipliers, contact multipliers), "
                         f"got a tuple of {len(guess)}")
    x0 = jnp.asarray(guess[0])
    lam0 = jnp.asarray(guess[1]) if len(guess) > 1 else jnp.zeros(model.n_constraints, x0.dtype)
    mu0 = jnp.asarray(guess[2]) if len(guess) > 2 else jnp.zeros(model.n_contacts, x0.dtype)
    if x0.shape != (model.n_x,) or lam0.shape != (model.n_constraints,) or mu0.shape != (model.n_contacts,):
        raise ValueError(f"guess must hold x of shape ({model.n_x},), multipliers of shape "
                         f"({model.n_constraints},) and contact multipliers of shape ({model.n_contacts},), "
                         f"got {x0.shape}, {lam0.shape} and {mu0.shape}")
    f64 = jnp.dtype(x0.dtype) == jnp.float64
    if isinstance(linear_solver, str):
        if linear_solver not in _LINEAR_SOLVERS:
            raise ValueError(f"linear_solver must be one of {_LINEAR_SOLVERS} or a lineax solver, got {linear_solver!r}")
        if linear_solver == "sparse" and not f64:
            raise ValueError(f"linear_solver='sparse' needs float64 (KLU is double precision), got dtype {x0.dtype}")
        if linear_solver == "auto":
            big = model.n_x + model.n_constraints + model.n_contacts >= AUTO_SPARSE_MIN_UNKNOWNS
            linear_solver = "sparse" if (f64 and big) else "dense"
    if linear_solver == "sparse":
        y0 = S.to_extended(model, x0, lam0, nodes(model, x0), mu0)
        return _solve_sparse(model, y0, rtol, atol, max_steps, stability)
    if linear_solver == "dense":
        linear_solver = lx.LU()
    return _solve(model, jnp.concatenate([x0, lam0, mu0]), rtol, atol, max_steps, linear_solver, stability)
