"""Greenhill's problem for the spatial rod: a straight rod with ball-jointed ends under an end
compression ``T`` and end torques ``+-M`` (:class:`~jaxdeploy.rods.spatial.Torque3`), and the
closed-form critical torque of the torque the energy represents.

The end torque's potential ``V = -M . phi`` (``phi`` the Cayley vector of the end edge) is a
*semi-tangential* torque (its moment vector turns by half the end's rotation; Ziegler,
Principles of Structural Stability, 1968), conservative; the classical
``(M / 2B)^2 + T / B = (pi / L)^2`` is for the axial torque, which no energy represents. For the
semi-tangential torque the linearised problem ``B w'''' - i M w''' + T w'' = 0`` with
``w = 0`` and ``B w'' - i (M / 2) w' = 0`` at both ends (``w = x + i y``) has a non-trivial
solution iff (our derivation, ``docs/theory/gridshells.md``)

    (T / B) L delta sin(delta L) = 2 kappa^2 (cos(kappa L) - cos(delta L)),
    kappa = M / 2B,  delta = sqrt(kappa^2 + T / B).

At ``M = 0`` this is Euler's ``delta L = pi``; at ``T = pi^2 B / (2 L^2)`` it gives
``M L / B = 3.3907`` (the axial torque's value is 4.4429).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq

from jaxdeploy import _validate as V
from jaxdeploy.rods.spatial._assemble import TWIST_RATIO, Load3, Rod3, Support3, Torque3, assemble

__all__ = ["critical_torque", "twisted_column"]


def critical_torque(T: float, B: float = 1.0, L: float = 1.0) -> float:
    """Smallest ``M > 0`` (N m) of the semi-tangential Greenhill condition (module doc) for end
    compression ``0 < T < pi^2 B / L^2`` (N), bending stiffness ``B`` (N m^2), length ``L`` (m)."""
    V.positive("B", B)
    V.positive("L", L)
    V.in_range("T", T, 0.0, math.pi**2 * B / L**2, lower_open=True, upper_open=True)  # below the Euler load

    def g(M):
        k = M / (2 * B)
        d = math.sqrt(k * k + T / B)
        return (T / B) * L * d * math.sin(d * L) - 2 * k * k * (math.cos(k * L) - math.cos(d * L))

    Ms = np.linspace(1e-9, 20 * B / L, 4000)
    v = np.array([g(m) for m in Ms])
    i = np.nonzero(v[:-1] * v[1:] < 0)[0]
    if not len(i):
        raise ValueError(f"T = {T}: no critical torque below 20 B/L")
    return brentq(g, Ms[int(i[0])], Ms[int(i[0]) + 1], xtol=1e-14)


def twisted_column(M: float, T: float, n: int, B: float = 1.0, L: float = 1.0, C: float | None = None):
    """The straight column of ``n`` edges along ``z``: pinned bottom, roller top (free along
    ``z``), end load ``T`` (N) and end torques ``-M``, ``+M`` (N m). The layout is pre-twisted
    by the discrete twist that balances ``M`` exactly, so the straight state is the equilibrium
    and the torques act about it. ``C``: twist stiffness (default ``TWIST_RATIO B``)."""
    C = TWIST_RATIO * B if C is None else C
    h = L / n
    u = brentq(lambda u: 2 * u * (1 + u * u) - M * h / C, 0.0, 10.0)  # C k3 sec^2(db/2) / h = M, k3 = 2 tan(db/2)
    beta = 2 * math.atan(u) * np.arange(n)
    pts = np.stack([np.zeros(n + 1), np.zeros(n + 1), np.linspace(0, L, n + 1)], axis=1)
    rod = Rod3(pts, B, C=C, normal=np.stack([np.cos(beta), np.sin(beta), 0 * beta], axis=1))
    sup = [Support3("pinned", 0, 0, np.zeros(3)),
           Support3("roller", 0, n, np.array([0, 0, L]), axis=np.array([0, 0, 1.0]))]
    return assemble([rod], sup, loads=[Load3(0, n, np.array([0, 0, -T]))],
                    torques=[Torque3(0, 0, np.array([0, 0, -M])), Torque3(0, n, np.array([0, 0, M]))], n_segments=1)
