"""Shared, cached scenes for the inflation tests (one assembly / compilation per process)."""

from __future__ import annotations

import functools

import numpy as np

from jaxdeploy.physics.inflation import deployment_model, full_deployment_volume, linear_injection, simulate
from jaxdeploy.physics.inflation.paper import FLUCTUATION, RADIUS, SHELL_LENGTH, SHELL_RADIUS, paper_network

RATIO = SHELL_RADIUS / RADIUS
STEPS = 1500


@functools.lru_cache(maxsize=None)
def model(kind: str, seed: int = 1):
    if kind == "shelled":
        return deployment_model(paper_network(4, RATIO, 0.0))
    if kind == "noisy":
        return deployment_model(paper_network(4, RATIO, FLUCTUATION, seed))
    if kind == "free":
        return deployment_model(paper_network(4, None, 0.0))
    if kind == "free_noisy":
        return deployment_model(paper_network(4, None, FLUCTUATION, seed))
    raise KeyError(kind)


@functools.lru_cache(maxsize=None)
def injection(steps: int = STEPS):
    return linear_injection(1.02 * float(full_deployment_volume(model("shelled"))[0]), steps)


@functools.lru_cache(maxsize=None)
def run(kind: str, seed: int = 1):
    return simulate(model(kind, seed), injection())


def gent_closed_end(l1, jm=97.2):
    """Closed-form uniform state of a closed-end Gent tube: ``(p, v)`` (numpy, independent of the library).

    ``l2^2 = (l1^2 + sqrt(l1^4 + 8 / l1^2)) / 4``, ``p = w_1 / (l1 l2)`` with
    ``w_1 = Jm (l1 - 1 / (l1^3 l2^2)) / (Jm - I1 + 3)``, ``v = l1^2 l2``.
    """
    l2 = np.sqrt(0.25 * (l1**2 + np.sqrt(l1**4 + 8.0 / l1**2)))
    i1 = l1**2 + l2**2 + 1.0 / (l1 * l2) ** 2
    w1 = jm * (l1 - 1.0 / (l1**3 * l2**2)) / (jm - i1 + 3.0)
    return w1 / (l1 * l2), l1**2 * l2


def rising_volume(p, l1_peak=1.5967629720505057):
    """Volume of the uniform state at dimensionless pressure ``p`` on the rising branch (brentq)."""
    from scipy.optimize import brentq

    l1 = brentq(lambda x: gent_closed_end(x)[0] - p, 1.0, l1_peak, xtol=1e-14)
    return gent_closed_end(l1)[1]


__all__ = ["gent_closed_end", "rising_volume", "RATIO", "SHELL_LENGTH", "STEPS", "injection", "model", "run", "np"]
