"""The planar KKT residual: stationarity of the Lagrangian, the equality constraints, and the
smoothed complementarity rows of the ties and declared contacts (``docs/theory/rods.md``,
``docs/theory/contact.md``):

    grad_q L(q, lam, mu) = 0,   c(q) = 0,   FB(mu, -g) = 0,   FB(mu, c_contact mu - g) = 0.

Its own module because the solve (:mod:`jaxdeploy.rods.planar.solve`) and the stability verdict
(:mod:`jaxdeploy.rods.planar.stability`) both need it and neither imports the other.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from jaxdeploy.rods.core.newton import CONTACT_COMPLIANCE, fischer_burmeister
from jaxdeploy.rods.planar import discrete as R

__all__ = ["kkt_residual"]


def kkt_residual(y, model: R.Model):
    """KKT residual (dimensionless) of the flat solver vector ``y``; a module-level function
    so that optimistix and jit see the same object on every call."""
    q, lam, mu = R.split_state(model, y)
    gq = jax.grad(R.lagrangian, argnums=1)(model, q, lam, mu)
    parts = [gq]
    if model.n_eq:
        parts.append(R.constraints(model, q))
    nt = len(model.ties)
    if nt:
        parts.append(fischer_burmeister(mu[:nt], -R.tie_gaps(model, q)))
    if model.n_contacts:
        m = mu[nt:]
        parts.append(fischer_burmeister(m, CONTACT_COMPLIANCE * m - R.contact_gaps(model, q)))
    return jnp.concatenate(parts)
