"""Equilibrium of a spatial rod network: KKT Newton (optimistix) on the stationarity of the
Lagrangian ``L = U(x) + lambda . c(x)``, with a dense lineax solve, a stability verdict from
the reduced Hessian and implicit gradients (optimistix ``ImplicitAdjoint``).

The residual (:func:`kkt_residual`) is kept apart from the solver so that a sparse Newton
can replace the dense one: its stencil is the union of the energy pairs (two frames and the
starts of their rods), the node gathers of the loads and constraints.

The dense solve defaults to ``lineax.LU()``. A scene with exact symmetries (a rod pinned at
both ends can spin about its chord, a torque-free isotropic rod can twist its frames
uniformly) has a singular KKT matrix: pass ``linear_solver=lineax.SVD()`` (minimum-norm
Newton steps, no gauge fixing needed; several times slower). Cost
``O(n^3)`` per iteration for ``n`` unknowns plus multipliers: the dense path is for small
networks (hundreds of unknowns).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import lineax as lx
import optimistix as optx

from jaxdeploy.rods.spatial._assemble import initial_guess
from jaxdeploy.rods.spatial._model import SpatialModel, axial_strain, constraints, energy, frames, nodes

__all__ = ["Equilibrium3", "kkt_residual", "solve3", "stability3"]


def lagrangian(x, lam, model):
    return energy(x, model) + jnp.dot(lam, constraints(x, model))


def kkt_residual(y, model: SpatialModel):
    """``(dL/dx, c(x))`` for ``y = (x, lambda)``."""
    nx = model.n_x
    x, lam = y[:nx], y[nx:]
    g = jax.grad(lagrangian)(x, lam, model)
    return jnp.concatenate([g, constraints(x, model)])


class Equilibrium3(eqx.Module):
    """A solve's outcome: ``x`` (unknowns), ``multipliers``, ``nodes`` (n, 3) m, ``frames``
    (E, 4), ``energy`` J, ``converged`` (Newton succeeded and the residual is finite and small),
    ``residual`` (max-norm), ``steps`` (Newton plus any Levenberg-Marquardt fallback steps), ``max_axial_strain``, and when asked ``stable`` and
    ``min_eigenvalue`` (of the reduced Hessian, J per unit of the unknowns)."""

    x: jnp.ndarray
    multipliers: jnp.ndarray
    nodes: jnp.ndarray
    frames: jnp.ndarray
    energy: jnp.ndarray
    converged: jnp.ndarray
    residual: jnp.ndarray
    steps: jnp.ndarray
    max_axial_strain: jnp.ndarray
    stable: jnp.ndarray | None = None
    min_eigenvalue: jnp.ndarray | None = None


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
    ok = (newton_ok | (lm_ok & (res < tol))) & jnp.all(jnp.isfinite(y)) & jnp.isfinite(res)
    stable = lo = None
    if stability:
        stable, lo = stability3(model, jax.lax.stop_gradient(x), jax.lax.stop_gradient(lam))
    return Equilibrium3(x=x, multipliers=lam, nodes=nodes(model, x, q), frames=q, energy=energy(x, model),
                        converged=ok, residual=res, steps=sol.stats["num_steps"] + lm_steps,
                        max_axial_strain=axial_strain(model, x), stable=stable, min_eigenvalue=lo)


def solve3(model: SpatialModel, guess=None, *, rtol=1e-10, atol=1e-10, max_steps=100,
           linear_solver=None, stability=False) -> Equilibrium3:
    """Equilibrium of ``model`` from ``guess`` (unknowns ``x``, or ``(x, multipliers)``;
    default: the layout). ``linear_solver``: a lineax solver for the dense KKT step (default
    ``LU``; ``SVD`` for scenes with exact symmetries). Jitted; differentiable in every leaf of ``model`` through the implicit
    function theorem. Never raises for non-convergence: read ``converged``."""
    if guess is None:
        guess = initial_guess(model)
    if isinstance(guess, tuple):
        y0 = jnp.concatenate([guess[0], guess[1]])
    else:
        y0 = jnp.concatenate([guess, jnp.zeros(model.n_constraints, guess.dtype)])
    if linear_solver is None:
        linear_solver = lx.LU()
    return _solve(model, y0, rtol, atol, max_steps, linear_solver, stability)
