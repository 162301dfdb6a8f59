"""Effect ``"fluctuations"``: seeded noise on the plateau (front propagation) pressure.

The pressure needed to advance a bulge front on supply ``k`` is
``P_front,i = P_p,i (1 + F xi_k(V))``, where ``xi_k`` is a stationary Gaussian process of unit
variance in the supply's injected volume ``V`` with exponential correlation
``<xi(V) xi(V')> = exp(-|V - V'| / ell)`` (Ornstein-Uhlenbeck), sampled exactly on the step
grid: ``xi_{n+1} = a xi_n + sqrt(1 - a^2) eta_n``, ``a = exp(-|dV| / ell)``. ``F`` is the
fluctuation amplitude (the standard deviation of the plateau as a fraction of ``P_p``) and
``ell`` the correlation length (m^3). The factor ``1 + F xi`` is floored at 0.05 so that the
front pressure stays positive. Only the plateau fluctuates: nucleation still needs the
supply pressure to reach a tube's ``P_m`` (Jones et al. 2023, Fig. 2d text: the fluctuations let the
pressure exceed ``P_m`` after bulging, so that further bulges nucleate).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from jaxdeploy import _validate

__all__ = ["FLOOR", "Fluctuations", "NoiseParams", "params", "path", "front_factor"]

#: Floor of ``1 + F xi``.
FLOOR = 0.05


class Fluctuations(eqx.Module):
    """``amplitude`` ``F`` (>= 0, fraction of ``P_p``), ``correlation`` ``ell`` (m^3, > 0), ``seed`` (int)."""

    amplitude: float = 0.15
    correlation: float = 2e-6
    seed: int = eqx.field(default=0, static=True)

    def __check_init__(self):
        _validate.in_range("Fluctuations.amplitude", self.amplitude, 0.0, 10.0)
        _validate.positive("Fluctuations.correlation", self.correlation)
        if not isinstance(self.seed, (int, np.integer)):
            raise ValueError(f"Fluctuations.seed must be an int, got {self.seed!r}")


class NoiseParams(eqx.Module):
    """Compiled form: amplitude, correlation in reference volumes, and the PRNG key."""

    amplitude: jax.Array
    correlation: jax.Array
    key: jax.Array


def params(fl: Fluctuations, volume_ref: float) -> NoiseParams:
    return NoiseParams(
        jnp.asarray(float(fl.amplitude)),
        jnp.asarray(float(fl.correlation) / volume_ref),
        jax.random.PRNGKey(int(fl.seed)),
    )


def path(noise: NoiseParams, injected):
    """Unit-variance OU samples ``xi`` of shape ``injected.shape`` (steps, supplies)."""
    eta = jax.random.normal(noise.key, injected.shape, dtype=injected.dtype)
    dv = jnp.abs(jnp.diff(injected, axis=0, prepend=injected[:1]))
    a = jnp.exp(-dv / noise.correlation)

    def step(xi, inp):
        a_n, eta_n = inp
        new = a_n * xi + jnp.sqrt(1.0 - a_n**2) * eta_n
        return new, new

    _, xi = jax.lax.scan(step, eta[0], (a[1:], eta[1:]))
    return jnp.concatenate([eta[:1], xi], axis=0)


def front_factor(noise: NoiseParams, xi):
    """``max(1 + F xi, FLOOR)``."""
    return jnp.maximum(1.0 + noise.amplitude * xi, FLOOR)
