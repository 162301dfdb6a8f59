"""Ready-made single-element scenes of the continuum solver, with their initial guesses.

Geometry: the rod starts at the origin; for the pinned elastica the chord lies along ``+x``.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from jaxdeploy import _validate
from jaxdeploy._roots import bracketed_root
from jaxdeploy.rods.continuum._conditions import clamped, free, pinned, roller
from jaxdeploy.rods.continuum._network import ShootingElement
from jaxdeploy.rods.continuum._shooting import ContinuumResult, ShootingConfig, solve_network

__all__ = ["elastica_chord_guess", "elastica_force_angle_guess", "solve_elastica_chord",
           "solve_elastica_force", "solve_cantilever", "midspan_amplitude"]


def _ellip_KE(m, iters: int = 8):
    """Complete elliptic integrals ``K(m), E(m)`` (parameter ``m = k^2``) by the arithmetic-geometric
    mean: ``K = pi / (2 AGM(1, sqrt(1 - m)))``, ``E = K (1 - sum_n 2^(n-1) c_n^2)`` (``c_0^2 = m``).
    Used only for initial guesses (about 1e-14 for ``m <= 0.999`` with 8 iterations)."""
    a, b = jnp.ones_like(m), jnp.sqrt(1.0 - m)
    acc = 0.5 * m
    for n in range(1, iters):
        a, b, c = 0.5 * (a + b), jnp.sqrt(a * b), 0.5 * (a - b)
        acc = acc + 2.0 ** (n - 1) * c**2
    K = jnp.pi / (2.0 * a)
    return K, K * (1.0 - acc)


def _bisect_k(g):
    """Root ``k`` in ``[0, 0.999]`` of ``g`` (sign change assumed), to ~1e-5: guesses only, so the
    clipped end of the bracket stands when there is none (:func:`jaxdeploy._roots.bracketed_root`)."""
    k, _ = bracketed_root(lambda k, _: g(k), None, 0.0, 0.999, rtol=1e-5, atol=1e-5, max_steps=20)
    return k


def elastica_chord_guess(B, L, chord, mode: int = 1, direction: float = 1.0):
    """Start-state guess ``(1, 6)`` for a pinned-pinned rod of imposed chord ``d`` in mode ``mode``.

    A coarse (``~1e-4``) inversion of the closed form ``d / L = 2E(k)/K(k) - 1`` by bisection on ``k``
    gives the end slope ``theta0 = 2 arcsin(k)`` and the compressive force ``F = (2 mode K(k) / L)^2 B``
    (``n_x = -F``); each of the ``mode`` half-waves is a first-mode elastica of the same ``k``.
    ``direction`` (+1/-1) picks the side. From it Newton converges in 3 to 6 steps for
    ``-0.6 <= d / L < 1`` (tested); deeper loops (``d / L <~ -0.7``) need continuation or a guess of your own.
    """

    def g(k):
        K, E = _ellip_KE(k * k)
        return 2.0 * E / K - 1.0 - chord / L

    k = _bisect_k(g)
    K, _ = _ellip_KE(k * k)
    th0 = direction * 2.0 * jnp.arcsin(k)
    F = (2.0 * mode * K / L) ** 2 * B
    zero = jnp.zeros_like(F)
    z = jnp.stack([zero, zero, th0, -F, zero, zero])
    return jax.lax.stop_gradient(z[None, :])


def elastica_force_angle_guess(B, L, force):
    """End-slope guess [rad] for the pinned rod under compressive end force ``F`` (first mode):
    coarse bisection of ``K(k) = (L/2) sqrt(F/B)``, ``theta0 = 2 arcsin k``; 0 below ``pi^2 B / L^2``."""
    target = 0.5 * L * jnp.sqrt(jnp.maximum(force, 0.0) / B)
    k = _bisect_k(lambda k: target - _ellip_KE(k * k)[0])
    k = jnp.where(target > 0.5 * jnp.pi, k, 0.0)
    return jax.lax.stop_gradient(2.0 * jnp.arcsin(k))


class _ChordGuess(eqx.Module):
    """:func:`elastica_chord_guess` evaluated inside the compiled solve (hashable: static fields only)."""

    mode: int = eqx.field(static=True)
    direction: float = eqx.field(static=True)

    def __call__(self, elements):
        el = elements[0]
        return elastica_chord_guess(el.B, el.L, el.end.value[0], self.mode, self.direction)


class _ForceGuess(eqx.Module):
    """Guess of the pinned-roller rod under end force ``F = -end.load[0]``: end slope ``angle``
    (``None``: :func:`elastica_force_angle_guess`), ``n = (-F, 0)``, ``m = 0``."""

    angle: object = None

    def __call__(self, elements):
        el = elements[0]
        F = -jnp.asarray(el.end.load[0], float)
        th = elastica_force_angle_guess(el.B, el.L, F) if self.angle is None else jnp.asarray(self.angle, F.dtype)
        zero = jnp.zeros_like(F)
        return jax.lax.stop_gradient(jnp.stack([zero, zero, th, -F, zero, zero])[None])


def _check_mode(mode, direction):
    if not isinstance(mode, int) or mode < 1:
        raise ValueError(f"mode must be an integer >= 1, got {mode!r}")
    if direction not in (1, -1, 1.0, -1.0):
        raise ValueError(f"direction must be +1 or -1, got {direction!r}")


def solve_elastica_chord(
    B, L, chord, *, mode: int = 1, direction: float = 1.0, fractions=None, config: ShootingConfig | None = None,
    throw: bool = False,
) -> ContinuumResult:
    """Post-buckled elastica with pinned, torque-free ends at ``(0, 0)`` and ``(chord, 0)``.

    ``B`` [N m^2] > 0, ``L`` [m] > 0, ``chord`` [m] in ``(-L, L)`` (``chord >= L`` has no inextensible
    buckled solution). ``mode`` and ``direction`` select the branch through the initial guess
    (:func:`elastica_chord_guess`). Closed form (first mode): ``L sqrt(F/B) = 2K(k)``,
    ``d = L (2E(k)/K(k) - 1)``, mid-span amplitude ``a = k L / K(k)``; the compressive end force is
    ``F = -n_x``. The default guess is tested to converge to the first mode for
    ``-0.6 <= chord / L < 1`` (``chord != 0``); deeper loops need a guess of your own (:func:`solve_network`).
    """
    _validate.positive("B", B)
    _validate.positive("L", L)
    _validate.finite("chord", chord)
    if _validate.is_concrete((chord, L)) and not (-float(L) < float(chord) < float(L)):
        raise ValueError(f"chord must lie in (-L, L) = ({-float(L)}, {float(L)}) [m], got {float(chord)}")
    if _validate.is_concrete(chord) and float(chord) == 0.0:
        raise ValueError(
            "chord must be != 0: with both pins at one point the loop may rotate freely about it "
            "(singular equilibrium), got 0.0"
        )
    _check_mode(mode, direction)
    el = ShootingElement(B=B, L=L, start=pinned((0.0, 0.0)), end=pinned((chord, 0.0)))
    return solve_network([el], _ChordGuess(mode, float(direction)), fractions=fractions, config=config, throw=throw)


def solve_elastica_force(
    B, L, force, *, angle_guess=None, fractions=None, config: ShootingConfig | None = None, throw: bool = False
) -> ContinuumResult:
    """Pinned rod at the origin, other end on a roller along ``y = 0`` pushed by ``force`` [N] (> 0: compression).

    The end slope guess ``angle_guess`` [rad] selects the branch; by default it is the
    coarse first-mode estimate of :func:`elastica_force_angle_guess`, 0 below the buckling load ``pi^2 B / L^2`` (straight rod). A guess of 0 always returns the
    straight (for ``F > pi^2 B / L^2`` unstable) equilibrium.
    """
    _validate.positive("B", B)
    _validate.positive("L", L)
    _validate.finite("force", force)
    if angle_guess is not None:
        _validate.finite("angle_guess", angle_guess)
        if _validate.is_concrete(angle_guess):
            angle_guess = np.asarray(angle_guess, float)
    el = ShootingElement(B=B, L=L, start=pinned((0.0, 0.0)), end=roller(y=0.0, force_x=-force))
    return solve_network([el], _ForceGuess(angle_guess), fractions=fractions, config=config, throw=throw)


def solve_cantilever(
    B, L, tip_force=(0.0, 0.0), tip_moment=0.0, *, clamp_angle=0.0, load=(0.0, 0.0), kappa0=0.0,
    fractions=None, config: ShootingConfig | None = None, throw: bool = False,
) -> ContinuumResult:
    """Cantilever clamped at the origin at angle ``clamp_angle`` [rad], free end loaded by ``tip_force``
    [N] and ``tip_moment`` [N m], optional uniform load ``load`` [N/m] and natural curvature ``kappa0`` [1/m].

    Small deflection check: a tip force ``P`` normal to the rod deflects the tip by ``P L^3 / (3 B)``.
    The guess is the straight rod with its statically determinate root force and moment
    (:func:`straight_guess`).
    """
    _validate.positive("B", B)
    _validate.positive("L", L)
    el = ShootingElement(B=B, L=L, start=clamped((0.0, 0.0), clamp_angle), end=free(tip_force, tip_moment),
                 load=load, kappa0=kappa0)
    return solve_network([el], None, fractions=fractions, config=config, throw=throw)


def midspan_amplitude(result: ContinuumResult, element: int = 0):
    """Transverse displacement ``y`` [m] of ``element`` at mid-span ``s = L / 2``.

    Needs the fraction 0.5 among the sampled fractions (checked when concrete; the default
    65-point sampling has it)."""
    fr = result.fractions
    if _validate.is_concrete(fr):
        fr = np.asarray(fr)
        if not np.any(np.isclose(fr, 0.5, rtol=0.0, atol=1e-12)):
            raise ValueError(f"midspan_amplitude needs fraction 0.5 among the sampled fractions, got {fr.tolist()}")
        return result.y[element, int(np.argmin(np.abs(fr - 0.5)))]
    return result.y[element, jnp.argmin(jnp.abs(fr - 0.5))]
