"""Bracketed scalar root finding through ``optimistix.Bisection`` with the implicit adjoint.

Every scalar root of the bulging layer (extrema of ``p(l1)``, phases at a given pressure,
the Maxwell pressure itself) has a known sign-changing bracket, so bisection is both robust
(it never leaves the bracket, never produces NaN) and, run to an interval of
``atol + rtol |y|`` (default near machine precision: about 48 halvings), as precise as float64
allows. Gradients come from ``optimistix.ImplicitAdjoint``: ``dy/dθ = -f_θ / f_y`` at the
root, a scalar division. A Newton polish was tried and dropped: it trebled compile time for
the nested constructions and failed near the thresholds, where the Maxwell residual is flat.

:func:`hybrid_root` is the non-differentiable, fixed-cost companion used for the stationary
phases inside the Maxwell residuals (where ``lax.stop_gradient`` makes an adjoint unnecessary).
"""

from __future__ import annotations

from collections.abc import Callable

import equinox as eqx
import jax
import jax.numpy as jnp

__all__ = ["default_tolerances", "shrink", "bracketed_root", "hybrid_root"]


def default_tolerances(dtype, rtol=None, atol=None):
    """``(rtol, atol)`` defaults near machine precision for ``dtype``; explicit values are floored."""
    eps = float(jnp.finfo(dtype).eps)
    floor = 8.0 * eps
    rtol = 1e-13 if rtol is None else rtol
    atol = 1e-13 if atol is None else atol
    return max(rtol, floor), max(atol, floor)


def shrink(dtype, rel):
    """``1 - max(rel, 64 eps)``: a factor that stays below 1 in ``dtype`` (keeps brackets inside limits)."""
    return 1.0 - max(rel, 64.0 * float(jnp.finfo(dtype).eps))


class _Oriented(eqx.Module):
    """``sign * fn(y, args)``, so that bisection can run with a fixed ``flip=False``.

    optimistix's ``flip="detect"`` raises (``eqx.error_if``) when the root is not bracketed,
    even under ``throw=False``; orienting the function ourselves keeps an empty bracket a
    reported failure instead of an exception inside jit.
    """

    fn: Callable

    def __call__(self, y, args):
        inner, sign = args
        return sign * self.fn(y, inner)


def bracketed_root(fn, args, lower, upper, *, rtol, atol, max_steps=80):
    """Root of the scalar ``fn(y, args)`` known to change sign on ``[lower, upper]``.

    Returns ``(root, ok)``: ``ok`` is True when ``[lower, upper]`` held a sign change and the
    bisection interval shrank below ``2 (atol + rtol |y|)`` within ``max_steps`` halvings.
    Without a sign change ``root`` is an end of the bracket (finite) and ``ok`` is False.
    ``fn`` must be a stable callable (a module-level function or an ``eqx.Module``) so that
    compiled callers are reused across calls.
    """
    import optimistix as optx  # imported on use: validating a tube never needs it

    dtype = jnp.result_type(lower, upper)
    lower = jnp.asarray(lower, dtype)
    upper = jnp.asarray(upper, dtype)
    f_lo = fn(lower, args)
    f_hi = fn(upper, args)
    bracketed = (f_lo * f_hi <= 0) & jnp.isfinite(f_lo) & jnp.isfinite(f_hi)
    sign = jnp.where(f_hi >= f_lo, 1.0, -1.0).astype(dtype)
    sol = optx.root_find(
        _Oriented(fn),
        optx.Bisection(rtol=rtol, atol=atol, flip=False),
        0.5 * (lower + upper),
        (args, sign),
        options=dict(lower=lower, upper=upper),
        max_steps=max_steps,
        throw=False,
    )
    root = jnp.clip(sol.value, lower, upper)
    width = jnp.abs(sol.state.upper - sol.state.lower)
    ok = bracketed & jnp.isfinite(root) & (width <= 2.0 * (atol + rtol * jnp.abs(root)))
    return root, ok


def hybrid_root(fn, args, lower, upper, *, bisect_steps=14, newton_steps=5):
    """Fixed-cost safeguarded Newton for a bracketed scalar root; **not differentiable**.

    ``bisect_steps`` halvings of ``[lower, upper]`` followed by ``newton_steps`` Newton steps
    that keep a bracket and fall back to its midpoint whenever a step would leave it (the
    classic ``rtsafe``). Both loops are ``lax.fori_loop``s of fixed length, so under ``vmap``
    every lane does the same small amount of work. Used where the root enters a stationary
    quantity through ``lax.stop_gradient`` (the phases inside the Maxwell residuals): no adjoint
    is needed there, and optimistix offers no safeguarded Newton; this costs about a third of
    the evaluations of a full bisection.
    """
    dtype = jnp.result_type(lower, upper)
    lower = jnp.asarray(lower, dtype)
    upper = jnp.asarray(upper, dtype)
    sign = jnp.where(fn(upper, args) >= fn(lower, args), 1.0, -1.0).astype(dtype)

    def g(y):
        return sign * fn(y, args)

    def halve(_, bracket):
        lo, hi = bracket
        mid = 0.5 * (lo + hi)
        below = g(mid) < 0
        return jnp.where(below, mid, lo), jnp.where(below, hi, mid)

    lo, hi = jax.lax.fori_loop(0, bisect_steps, halve, (lower, upper))

    def newton(_, carry):
        y, lo, hi = carry
        f, df = jax.jvp(g, (y,), (jnp.ones_like(y),))
        lo, hi = jnp.where(f < 0, y, lo), jnp.where(f < 0, hi, y)
        step = y - f / df
        inside = jnp.isfinite(step) & (step >= lo) & (step <= hi)  # a converged step sits on an end
        return jnp.where(inside, step, 0.5 * (lo + hi)), lo, hi

    y, _, _ = jax.lax.fori_loop(0, newton_steps, newton, (0.5 * (lo + hi), lo, hi))
    return y
