"""Closed forms of the planar Euler elastica with pinned, torque-free ends (first mode).

``L sqrt(F/B) = 2 K(k)``, chord ``d = L (2 E(k)/K(k) - 1)``, mid-span amplitude ``a = k L / K(k)``,
end slope ``theta0 = 2 arcsin(k)`` (``docs/theory/rods.md#elastica-closed-forms``). ``K, E`` are the complete elliptic
integrals of modulus ``k``; scipy's ``ellipk``/``ellipe`` take the parameter ``m = k^2``.
Uses scipy (a runtime dependency), imported on call. NumPy floats in, NumPy floats out.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from jaxdeploy import _validate

__all__ = ["PinnedElastica", "elastica_closed_form"]


class PinnedElastica(NamedTuple):
    """Closed-form first-mode pinned elastica: modulus ``k``, end slope ``theta0`` [rad], compressive
    end force ``force`` [N], chord ``chord`` [m], mid-span amplitude ``amplitude`` [m]."""

    k: float
    theta0: float
    force: float
    chord: float
    amplitude: float


def _from_k(B, L, k, p=None):
    from scipy.special import ellipe, ellipkm1

    p = 1.0 - k * k if p is None else p
    K, E = float(ellipkm1(p)), float(ellipe(1.0 - p))
    return PinnedElastica(k, 2.0 * math.asin(k), B * (2.0 * K / L) ** 2, L * (2.0 * E / K - 1.0), k * L / K)


def elastica_closed_form(B: float, L: float, *, chord: float | None = None, force: float | None = None,
                         end_slope: float | None = None) -> PinnedElastica:
    """First-mode pinned elastica from exactly one of: the chord ``chord`` [m] in ``(-L, L)``, the end
    force ``force`` [N] >= ``pi^2 B / L^2``, or the end slope ``end_slope`` [rad] in ``(0, pi)``
    (then ``k = sin(theta0 / 2)`` directly). Otherwise solved for ``k`` by Brent's method to 1e-15."""
    from scipy.optimize import brentq
    from scipy.special import ellipe, ellipkm1

    _validate.positive("B", B)
    _validate.positive("L", L)
    if sum(x is not None for x in (chord, force, end_slope)) != 1:
        raise ValueError("give exactly one of chord, force or end_slope")
    if end_slope is not None:
        _validate.in_range("end_slope", end_slope, 0.0, math.pi, lower_open=True, upper_open=True)
        k = math.sin(0.5 * float(end_slope))
        return _from_k(B, L, k, math.cos(0.5 * float(end_slope)) ** 2)
    # unknown: the complementary parameter p = 1 - k^2 in (0, 1]; ellipkm1(p) = K(m = 1 - p) stays
    # accurate as k -> 1 (deep post-buckling, chord -> -L).
    if chord is not None:
        _validate.in_range("chord", chord, -L, L, lower_open=True, upper_open=True)

        def f(p):
            return 2.0 * ellipe(1.0 - p) / ellipkm1(p) - 1.0 - chord / L
    else:
        _validate.greater_than("force", force * (1 + 1e-15), math.pi**2 * B / L**2, "pi^2 B / L^2")
        target = 0.5 * L * math.sqrt(force / B)

        def f(p):
            return ellipkm1(p) - target
    if f(1.0) == 0.0:
        return _from_k(B, L, 0.0)
    p = brentq(f, 1e-300, 1.0, xtol=1e-300, rtol=1e-15, maxiter=2000)
    return _from_k(B, L, math.sqrt(1.0 - p), p)
