"""Bracketed scalar root finding: optimistix bisection to isolate, optimistix Newton to polish.

Bisection alone reaches float64 precision only linearly and its termination test also asks
``|f| < atol`` in the units of ``f``; Newton alone can leave a bracket. Composing the two
(both through ``optimistix.root_find`` with ``throw=False``) gives a robust root to machine
precision, and the final Newton solve carries the implicit-function-theorem adjoint
(``optimistix.ImplicitAdjoint``), so gradients of the root cost one scalar division.
"""

from __future__ import annotations

from collections.abc import Callable

import equinox as eqx
import jax.numpy as jnp
import optimistix as optx


def default_tolerances(dtype, rtol=None, atol=None):
    """``(rtol, atol)`` defaults near machine precision for ``dtype``; explicit values are floored."""
    eps = float(jnp.finfo(dtype).eps)
    floor = 8.0 * eps
    rtol = 1e-13 if rtol is None else rtol
    atol = 1e-13 if atol is None else atol
    return max(rtol, floor), max(atol, floor)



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


class _Guarded(eqx.Module):
    """``fn(y, args)`` where the bracket held a sign change, else ``y - anchor``.

    Without a bracketed root the Newton stage would wander (possibly into NaN, which
    optimistix's implicit adjoint turns into an exception from lineax); the stand-in
    residual keeps that discarded branch finite, gradients included.
    """

    fn: Callable

    def __call__(self, y, args):
        inner, use, anchor = args
        return jnp.where(use, self.fn(y, inner), y - anchor)


def bracketed_root(fn, args, lower, upper, *, rtol, atol, bisect_steps=48, newton_steps=24):
    """Root of the scalar ``fn(y, args)`` known to change sign on ``[lower, upper]``.

    Returns ``(root, ok)`` where ``ok`` is True when the bracket held a sign change and Newton converged to the tolerances
    ``|dy| < atol + rtol |y|`` (Cauchy test of optimistix) inside the bracket. ``fn`` must be a
    stable callable (a module-level function or an ``eqx.Module``) to avoid recompilation.
    The bisection stage is stop-gradient'ed by optimistix; derivatives flow through the Newton
    stage's implicit adjoint only.
    """
    dtype = jnp.result_type(lower, upper, float)
    lower = jnp.asarray(lower, dtype)
    upper = jnp.asarray(upper, dtype)
    f_lo = fn(lower, args)
    f_hi = fn(upper, args)
    bracketed = (f_lo * f_hi <= 0) & jnp.isfinite(f_lo) & jnp.isfinite(f_hi)
    sign = jnp.where(f_hi >= f_lo, 1.0, -1.0).astype(dtype)
    coarse = optx.root_find(
        _Oriented(fn),
        optx.Bisection(rtol=0.0, atol=jnp.inf, flip=False),
        0.5 * (lower + upper),
        (args, sign),
        options=dict(lower=lower, upper=upper),
        max_steps=bisect_steps,
        throw=False,
    )
    # Bisection with atol=inf never meets its own interval test, so it always runs
    # `bisect_steps` halvings: a guaranteed bracket width of (upper - lower) / 2**bisect_steps.
    y0 = jnp.clip(coarse.value, lower, upper)
    fine = optx.root_find(
        _Guarded(fn),
        optx.Newton(rtol=rtol, atol=atol),
        y0,
        (args, bracketed, y0),
        max_steps=newton_steps,
        throw=False,
    )
    inside = (fine.value >= lower - atol) & (fine.value <= upper + atol)
    ok = bracketed & (fine.result == optx.RESULTS.successful) & inside & jnp.isfinite(fine.value)
    root = jnp.where(ok, fine.value, y0)
    return root, ok
