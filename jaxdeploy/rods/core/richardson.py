"""Accuracy knob past second order: Richardson extrapolation across two resolutions.

The discrete rod (:mod:`jaxdeploy.rods.planar.discrete`) converges as ``O(n^-2)`` in the segment
count ``n`` (midpoint rule, measured order ~2 in ``tests/test_rods_closed_forms.py``). For a
smooth deployed quantity ``Q(n) = Q + c n^-2 + O(n^-4)``, the combination

    Q_R = (4 Q(2n) - Q(n)) / 3

cancels the leading term (error ``O(n^-4)`` where the solution is smooth; ties going taut,
contact or a change of branch between the resolutions break the expansion). Cost: two solves,
at ``n`` and ``2n`` segments (about 1.5 solves at ``2n`` on the sparse path, where time is
linear in ``n``): much cheaper than the ``~n^2`` segments a second-order method needs for
the same error. ``error_estimate = |Q(2n) - Q(n)| / 3`` is the usual a posteriori estimate
of the error of ``Q(2n)`` (not of ``Q_R``).
"""

from __future__ import annotations

from collections.abc import Callable

import equinox as eqx
import jax.numpy as jnp

from jaxdeploy.rods.planar.discrete import Model, assemble
from jaxdeploy.rods.planar.scene import Scene
from jaxdeploy.rods.planar.solve import Equilibrium, solve

__all__ = ["Richardson", "richardson", "richardson_pair"]


class Richardson(eqx.Module):
    """``value``: extrapolated quantity; ``coarse``, ``fine``: ``Q(n)`` and ``Q(2n)``;
    ``error_estimate``: ``|Q(2n) - Q(n)| / 3``; ``converged``: both solves converged."""

    value: jnp.ndarray
    coarse: jnp.ndarray
    fine: jnp.ndarray
    error_estimate: jnp.ndarray
    converged: jnp.ndarray


def richardson(quantity: Callable[[Model, Equilibrium], jnp.ndarray], scene: Scene, n_segments: int,
               guess: Callable[[Model], jnp.ndarray] | None = None, **solve_kw) -> Richardson:
    """Richardson-extrapolated ``quantity(model, eq)`` from solves at ``n_segments`` and
    ``2 n_segments`` segments per element (see the module doc for the order and the cost).

    ``quantity``: a function of the assembled model and its equilibrium (e.g. an amplitude,
    a tip position; any array, in SI units as returned); ``guess``: optional function of the
    model giving the initial guess (default: the scene layout); ``solve_kw``: passed on to
    :func:`jaxdeploy.rods.planar.solve.solve`. Differentiable in the scene's leaves like ``solve``.
    """
    if not isinstance(n_segments, int) or isinstance(n_segments, bool) or n_segments < 2:
        raise ValueError(f"n_segments must be an integer >= 2, got {n_segments!r}")
    if not callable(quantity):
        raise ValueError(f"quantity must be a function (model, eq) -> array, got {type(quantity).__name__}")
    coarse, fine = assemble(scene, n_segments), assemble(scene, 2 * n_segments)
    return richardson_pair(quantity, coarse, fine, None if guess is None else guess(coarse),
                           None if guess is None else guess(fine), **solve_kw)


def richardson_pair(quantity: Callable[[Model, Equilibrium], jnp.ndarray], coarse: Model, fine: Model,
                    guess_coarse=None, guess_fine=None, **solve_kw) -> Richardson:
    """:func:`richardson` on models already assembled at ``n`` (``coarse``) and ``2n``
    (``fine``) segments per element: no assembly, so it can run inside the caller's
    ``jax.jit`` (both solves and the extrapolation in one compiled call, the cheapest way to
    evaluate the knob repeatedly; benchmarks/RESULTS_rods.md). ``guess_*``: as
    :func:`jaxdeploy.rods.planar.solve.solve`'s ``guess``."""
    if not (isinstance(coarse, Model) and isinstance(fine, Model)):
        raise ValueError(f"coarse and fine must be Models (see jaxdeploy.rods.assemble), got "
                         f"{type(coarse).__name__} and {type(fine).__name__}")
    if fine.n != 2 * coarse.n:
        raise ValueError(f"fine must have twice the coarse segment count, got {fine.n} and {coarse.n}")
    out = []
    ok = jnp.asarray(True)
    for m, g in ((coarse, guess_coarse), (fine, guess_fine)):
        eq = solve(m, g, **solve_kw)
        out.append(jnp.asarray(quantity(m, eq)))
        ok = ok & eq.converged
    qc, qf = out
    return Richardson(value=(4 * qf - qc) / 3, coarse=qc, fine=qf, error_estimate=jnp.abs(qf - qc) / 3, converged=ok)
