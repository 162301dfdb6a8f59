"""The fields every rod equilibrium carries, planar or spatial: one result vocabulary.

:class:`Equilibrium` is the common base of :class:`jaxdeploy.rods.planar.solve.Equilibrium` and
:class:`jaxdeploy.rods.spatial.Equilibrium` (what :func:`jaxdeploy.rods.solve` returns):

* ``y``: the flat solver state (primal unknowns, then the constraint multipliers, then the
  tie and contact multipliers), the warm start of the next solve (pass the equilibrium itself
  as ``guess``);
* ``nodes``: node positions in m; planar ``(n_elements, n_segments + 1, 2)`` (one row of nodes
  per element), spatial ``(n_nodes, 3)`` (the rods' nodes one after the other, a joint's shared
  node once per member);
* ``result``: a :class:`jaxdeploy.results.RESULTS` member, ``converged`` derived from it;
* ``iterations``: Newton steps (both phases of the damped Newton, and any fallback);
* ``residual``: max-norm of the KKT residual at the returned state (dimensionless on the
  planar and the spatial sparse path; see each model for its units);
* ``stable``, ``min_eigenvalue``, ``mode``: the reduced-Hessian stability verdict, its
  smallest eigenvalue and eigenvector in primal coordinates; ``min_eigenvalue`` and ``mode``
  are ``None`` when stability was not computed (``solve(..., stability=False)``), see
  :attr:`stability_computed`.
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp

from jaxdeploy.results import RESULTS, is_successful

__all__ = ["Equilibrium", "DENSE_STABILITY_MAX"]

#: One stability policy for planar and spatial models: on the sparse linear-solver path, a model
#: with more primal (reduced) unknowns than this gets its verdict from the inertia of the KKT
#: factorisation and ``min_eigenvalue``, ``mode`` from shift-invert Lanczos on one sparse
#: factorisation (:func:`jaxdeploy.rods.core.sparse.inertia_min_eig`); smaller ones (and every
#: dense-path solve) keep the dense reduced-Hessian eigenpair. Measured (jitted verdict alone,
#: shared 2-core machine; ``benchmarks/bench_stability_switch.py``): planar (LAPACK eigenpair)
#: dense 0.35 ms vs sparse 1.3 ms at 27 primal unknowns, 1.4 vs 1.7 ms at 51, 6.5 vs 2.5 ms at
#: 147, 16 vs 1.7 ms at 400; spatial (JAX QR + eigh) 0.31 vs 2.9 ms at 27, 0.71 vs 2.5 ms at 51,
#: 148 vs 7.3 ms at 99, 578 vs 4.1 ms at 195. Both cross between 51 and 99 unknowns.
DENSE_STABILITY_MAX = 64


class Equilibrium(eqx.Module):
    """Base of the planar and spatial equilibria (module docstring for the fields)."""

    y: jnp.ndarray
    nodes: jnp.ndarray
    result: RESULTS
    iterations: jnp.ndarray
    residual: jnp.ndarray
    stable: jnp.ndarray | None
    min_eigenvalue: jnp.ndarray | None
    mode: jnp.ndarray | None

    @property
    def converged(self) -> jnp.ndarray:
        """The solve succeeded (derived from ``result``; batched under a continuation)."""
        return is_successful(self.result)

    @property
    def stability_computed(self) -> bool:
        """Whether the stability verdict was computed (``solve(..., stability=True)``)."""
        return self.min_eigenvalue is not None
