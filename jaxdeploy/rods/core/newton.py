"""The damped Newton root finder shared by the planar and spatial solves, and the smoothed
Fischer-Burmeister complementarity rows both use for ties and contact.

``FB(a, b) = a + b - sqrt(a^2 + b^2 + eps^2)`` is zero iff ``a >= 0, b >= 0, a b = 0`` (up to
``eps^2``; ``docs/theory/contact.md``). :class:`DampedNewton`: plain Newton, then a restart with
a backtracking Armijo line search (``docs/theory/rods.md#solve``).
"""

from __future__ import annotations

from collections.abc import Callable

import equinox as eqx
import jax
import jax.numpy as jnp
import lineax as lx
import optimistix as optx

__all__ = ["FB_EPS", "CONTACT_COMPLIANCE", "fischer_burmeister", "DampedNewton"]

#: Smoothing of the Fischer-Burmeister function (dimensionless): complementarity holds to ``FB_EPS^2``.
FB_EPS = 1e-7

#: Contact compliance (dimensionless, ``L_ref`` per ``B_ref / L_ref^2``): an active contact
#: candidate penetrates by this times its multiplier. Why nonzero: node-segment gaps are
#: redundant at a shared closest point and along a line contact, which makes the pure
#: complementarity's Newton matrix singular; 1e-11 keeps penetrations below ~1e-9 ``L_ref``
#: for forces up to ~100 ``B_ref / L_ref^2`` at a condition number ~1e11 (float64).
CONTACT_COMPLIANCE = 1e-11


def fischer_burmeister(a, b):
    """``a + b - sqrt(a^2 + b^2 + FB_EPS^2)`` elementwise (module docstring)."""
    return a + b - jnp.sqrt(a**2 + b**2 + FB_EPS**2)


class _DampedNewtonState(eqx.Module):
    f: jnp.ndarray  # residual at the current iterate
    diffsize: jnp.ndarray  # scaled size of the last step
    result: optx.RESULTS
    k: jnp.ndarray  # steps taken in the current mode
    damped: jnp.ndarray  # False: plain Newton phase; True: line-searched phase
    y0: jnp.ndarray  # the guess (restart point of the damped phase)
    f0: jnp.ndarray


class DampedNewton(optx.AbstractRootFinder):
    """Newton's method globalised by a restart with a backtracking Armijo line search.

    Phase 1: plain (full-step) Newton from the guess for at most ``newton_steps`` steps; fast
    and, from a good guess, the most robust. If it has not converged by then, or meets a
    non-finite residual, phase 2 restarts from the guess with a backtracking Armijo line
    search on ``||r||^2 / 2``: the full step is tried first, then halved up to
    ``max_halvings`` times until ``||r(y + t p)||^2 <= (1 - 2e-4 t) ||r(y)||^2`` (finite).

    Why our own: ``optimistix.Newton`` has no globalisation, and running a line-searched
    Gauss-Newton through ``optimistix.root_find`` makes its implicit adjoint differentiate the
    normal equations (third derivatives of the energy). As an ``AbstractRootFinder`` this
    keeps optimistix's loop, ``max_steps``, result codes and ``ImplicitAdjoint`` on the KKT
    residual itself. One Jacobian and one factorisation per step: dense (``jacfwd`` and a
    lineax LU) by default, or sparse through ``linear_solver`` (colouring and KLU).
    Terminates when ``max|r| <= atol`` and the last step is below ``atol + rtol |y|``.
    """

    rtol: float
    atol: float
    norm: Callable = eqx.field(static=True, default=optx.max_norm)
    newton_steps: int = eqx.field(static=True, default=15)
    max_halvings: int = eqx.field(static=True, default=20)
    #: ``None``: dense Jacobian (``jacfwd``) and dense LU; else a lineax solver applied to the
    #: residual's ``JacobianLinearOperator`` (e.g. :class:`jaxdeploy.rods.core.sparse.SparseKLU`).
    linear_solver: lx.AbstractLinearSolver | None = None

    def init(self, fn, y, args, options, f_struct, aux_struct, tags):
        f, _ = fn(y, args)
        return _DampedNewtonState(f=f, diffsize=jnp.asarray(jnp.inf, f.dtype), result=optx.RESULTS.successful,
                                  k=jnp.zeros((), jnp.int32), damped=jnp.asarray(False), y0=y, f0=f)

    def step(self, fn, y, args, options, state, tags):
        res = lambda z: fn(z, args)[0]  # noqa: E731
        if self.linear_solver is None:
            J = jax.jacfwd(res)(y)
            sol = lx.linear_solve(lx.MatrixLinearOperator(J), -state.f, lx.LU(), throw=False)
        else:
            op = lx.JacobianLinearOperator(lambda z, a: fn(z, a)[0], y, args)
            sol = lx.linear_solve(op, -state.f, self.linear_solver, throw=False)
        p = jnp.where(jnp.isfinite(sol.value), sol.value, 0.0)
        phi0 = jnp.sum(state.f**2)

        def bad(t, f_new):
            phi = jnp.sum(f_new**2)
            return ~jnp.isfinite(phi) | (state.damped & (phi > (1 - 2e-4 * t) * phi0))

        def cond(c):
            t, k, f_new = c
            return bad(t, f_new) & (k < self.max_halvings) & state.damped

        def body(c):
            t, k, _ = c
            t = t / 2
            return t, k + 1, res(y + t * p)

        t0 = jnp.ones((), y.dtype)
        t, _, f_new = jax.lax.while_loop(cond, body, (t0, jnp.zeros((), jnp.int32), res(y + p)))
        new_y = y + t * p
        finite = jnp.all(jnp.isfinite(f_new)) & jnp.all(jnp.isfinite(new_y))
        diffsize = self.norm(t * p / (self.atol + self.rtol * jnp.abs(new_y)))
        converged = (self.norm(f_new) <= self.atol) & (diffsize <= 1)
        restart = ~state.damped & ~converged & (~finite | (state.k + 1 >= self.newton_steps))
        new_y = jnp.where(restart, state.y0, jnp.where(finite, new_y, y))
        f_new = jnp.where(restart, state.f0, jnp.where(finite, f_new, state.f))
        diffsize = jnp.where(restart, jnp.inf, diffsize)
        _, aux = fn(new_y, args)
        result = optx.RESULTS.where(sol.result == lx.RESULTS.successful, optx.RESULTS.successful,
                                    optx.RESULTS.singular)
        result = optx.RESULTS.where(state.damped | restart, result, optx.RESULTS.successful)
        new_state = _DampedNewtonState(f=f_new, diffsize=diffsize, result=result,
                                       k=jnp.where(restart, 0, state.k + 1), damped=state.damped | restart,
                                       y0=state.y0, f0=state.f0)
        return new_y, new_state, aux

    def terminate(self, fn, y, args, options, state, tags):
        small = (self.norm(state.f) <= self.atol) & (state.diffsize <= 1)
        exact = self.norm(state.f) <= self.atol * 1e-3
        return small | exact, optx.RESULTS.successful

    def postprocess(self, fn, y, aux, args, options, state, tags, result):
        return y, aux, {}


