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

The fine solve starts from the coarse equilibrium carried to ``2n`` segments
(:func:`prolong`: segment angles interpolated linearly at the fine midpoints, the other
unknowns copied), which is ``O(n^-2)`` from the fine equilibrium: one Newton step fewer than
from a layout or a rough guess (the pinned elastica at n = 14: 3 steps instead of 4, the same
equilibrium to 1e-14), and the two resolutions follow the same branch.
"""

from __future__ import annotations

from collections.abc import Callable

import equinox as eqx
import jax.numpy as jnp

from jaxdeploy.rods.planar.discrete import Model, assemble
from jaxdeploy.rods.planar.scene import Scene
from jaxdeploy.rods.planar.solve import Equilibrium, solve

__all__ = ["Richardson", "richardson", "richardson_pair", "prolong"]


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
    The fine solve starts from the coarse equilibrium (:func:`prolong`; module doc).
    """
    if not isinstance(n_segments, int) or isinstance(n_segments, bool) or n_segments < 2:
        raise ValueError(f"n_segments must be an integer >= 2, got {n_segments!r}")
    if not callable(quantity):
        raise ValueError(f"quantity must be a function (model, eq) -> array, got {type(quantity).__name__}")
    coarse, fine = assemble(scene, n_segments), assemble(scene, 2 * n_segments)
    return richardson_pair(quantity, coarse, fine, None if guess is None else guess(coarse), None, **solve_kw)


def richardson_pair(quantity: Callable[[Model, Equilibrium], jnp.ndarray], coarse: Model, fine: Model,
                    guess_coarse=None, guess_fine=None, **solve_kw) -> Richardson:
    """:func:`richardson` on models already assembled at ``n`` (``coarse``) and ``2n``
    (``fine``) segments per element: no assembly, so it can run inside the caller's
    ``jax.jit`` (both solves and the extrapolation in one compiled call, the cheapest way to
    evaluate the knob repeatedly; benchmarks/RESULTS_rods.md). ``guess_coarse``: as
    :func:`jaxdeploy.rods.planar.solve.solve`'s ``guess``; ``guess_fine``: the same, default
    (None) the coarse equilibrium carried to the fine model (:func:`prolong`), or the fine
    model's layout where the two states do not match (e.g. contact candidates that differ)."""
    if not (isinstance(coarse, Model) and isinstance(fine, Model)):
        raise ValueError(f"coarse and fine must be Models (see jaxdeploy.rods.assemble), got "
                         f"{type(coarse).__name__} and {type(fine).__name__}")
    if fine.n != 2 * coarse.n:
        raise ValueError(f"fine must have twice the coarse segment count, got {fine.n} and {coarse.n}")
    eq_c = solve(coarse, guess_coarse, **solve_kw)
    if guess_fine is None and _tail(coarse) == _tail(fine):
        guess_fine = prolong(coarse, fine, eq_c.y)
    eq_f = solve(fine, guess_fine, **solve_kw)
    qc, qf = jnp.asarray(quantity(coarse, eq_c)), jnp.asarray(quantity(fine, eq_f))
    ok = eq_c.converged & eq_f.converged
    return Richardson(value=(4 * qf - qc) / 3, coarse=qc, fine=qf, error_estimate=jnp.abs(qf - qc) / 3, converged=ok)


def _tail(model: Model) -> int:
    """Unknowns after the segment angles (origins, joint angles, sliders, multipliers)."""
    return model.n_y - model.n_elements * model.n


def prolong(coarse: Model, fine: Model, y):
    """The solver vector ``y`` of ``coarse`` (``n`` segments per element) carried to ``fine``
    (``2n``): segment ``k``'s angle, a midpoint value, is interpolated linearly to the two fine
    midpoints at ``k + 1/4`` and ``k + 3/4`` (``0.75 theta_k + 0.25 theta_{k -+ 1}``; an
    element's end segments keep their angle outwards), and the rest of ``y`` (origins, joint
    angles, slider positions and the multipliers, all dimensionless the same way at both
    resolutions) is copied. A warm start ``O(n^-2)`` from the fine equilibrium. Raises
    ``ValueError`` when the models differ in anything but the segment count."""
    if fine.n != 2 * coarse.n or fine.n_elements != coarse.n_elements or _tail(fine) != _tail(coarse):
        raise ValueError(f"prolong needs the same scene at n and 2n segments, got {coarse.n} and {fine.n} segments, "
                         f"{coarse.n_elements} and {fine.n_elements} elements, {_tail(coarse)} and {_tail(fine)} "
                         "unknowns besides the angles")
    y = jnp.asarray(y)
    E, n = coarse.n_elements, coarse.n
    th = y[:E * n].reshape(E, n)
    left = jnp.concatenate([th[:, :1], th[:, :-1]], axis=1)
    right = jnp.concatenate([th[:, 1:], th[:, -1:]], axis=1)
    fine_th = jnp.stack([0.75 * th + 0.25 * left, 0.75 * th + 0.25 * right], axis=2).reshape(-1)
    return jnp.concatenate([fine_th, y[E * n:]])
