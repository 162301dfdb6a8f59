"""An independent planar cantilever (SciPy), the target of the design-recovery tests.

A clamped inextensible elastica of length ``L`` (m) and stiffness ``B`` (N m^2) with a dead
tip force ``(0, -F)`` (N): ``B theta'' = F cos(theta)``, ``theta(0) = 0``, ``theta'(L) = 0``,
``x' = cos(theta)``, ``y' = sin(theta)``; shot on ``theta'(0)`` with ``brentq`` and integrated
with ``solve_ivp`` (DOP853, rtol 1e-12). Nothing from jaxdeploy.
"""

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq


def cantilever_outline(L, B, F, n=200):
    """(n, 2) points equally spaced in arc length along the deformed cantilever (m)."""

    def rhs(s, z):
        th, k, x, y = z
        return [k, F * np.cos(th) / B, np.cos(th), np.sin(th)]

    def end_moment(k0):
        sol = solve_ivp(rhs, (0.0, L), [0.0, k0, 0.0, 0.0], method="DOP853", rtol=1e-12, atol=1e-14)
        return sol.y[1, -1]

    k0 = brentq(end_moment, -50.0 / L, 0.0, xtol=1e-15, rtol=1e-15)
    s = np.linspace(0.0, L, n)
    sol = solve_ivp(rhs, (0.0, L), [0.0, k0, 0.0, 0.0], method="DOP853", rtol=1e-12, atol=1e-14, t_eval=s)
    return np.stack([sol.y[2], sol.y[3]], axis=1)


def cantilever_scene(L=0.1, P=5e4, F=0.12, *, B0=1e-4, B1=1e-8):
    """The same cantilever as a jaxdeploy scene dict (``B = B0 + B1 P``)."""
    return {
        "elements": [{"name": "a", "length": L, "supply": "pa",
                      "law": {"kind": "linear", "offset": B0, "slope": B1}, "start": [0.0, 0.0], "angle": 0.0}],
        "supplies": [{"name": "pa", "pressure": P}],
        "supports": [{"name": "clamp", "kind": "clamped", "element": "a", "fraction": 0.0, "position": [0.0, 0.0],
                      "angle": 0.0}],
        "loads": [{"name": "tip", "element": "a", "fraction": 1.0, "force": [0.0, -F]}],
    }
