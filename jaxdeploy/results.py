"""One failure convention for every result type: the :class:`RESULTS` enumeration.

Every result of the library (bulging constructions, tube extrema, equilibria, continuum
solves, inflation sequences, design runs) carries a ``result`` field holding a member of
:class:`RESULTS`; its ``converged`` (or ``ok``) flag is derived from it by :func:`is_successful`.
The bulging layer's *regimes* are members too: they are outcomes, not failures (a tube with
no peak has a well-defined answer, documented in ``docs/theory/bulging.md``).

Usage (inside or outside ``jit``)::

    res = jd.bulge(tube, 2.46)
    res.result == RESULTS.shell_active        # boolean array
    RESULTS[res.result]                        # message of a concrete (non-traced) result

Every public solver takes ``throw: bool = False``: with ``throw=True`` a failure raises
(``eqx.error_if``, also under ``jit``) with the member's message; with the default the result
is returned and its flag says what happened. Nothing in the library drops a solver's result.
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp

__all__ = ["RESULTS", "SUCCESSFUL", "REGIME_MEMBERS", "is_successful", "where", "from_regime", "from_optimistix",
           "raise_if_failed", "name"]


class RESULTS(eqx.Enumeration):
    """Outcome codes. ``successful`` and the bulging regimes are successes; the rest are failures."""

    successful = ""
    # bulging regimes (successful outcomes with their own meaning; see jaxdeploy.physics.bulging)
    bulging = "Free core with a propagating bulge."
    no_peak = "p(l1) is monotone: no instability, no bulge (p_prop is +inf by convention)."
    no_propagation = "A pressure peak but no stiffening branch: the bulge never stops growing (p_prop = 0)."
    shell_below_peak = "The core fills the shell before the pressure peak: no bulging instability in the shell."
    shell_inactive = "The shell is wider than the free bulge: it never acts (free results apply)."
    shell_active = "The shell sets the bulged state."
    # failures
    max_steps_reached = "The solver reached its maximum number of steps without converging."
    nonfinite = "A non-finite value (NaN or inf) appeared: the input may be outside the model's domain."
    singular = "A linear system was singular (a mechanism, or a structure at a bifurcation)."
    residual_too_large = "The solver stopped but the residual is above its convergence tolerance."
    nonpositive_stiffness = "A bending stiffness is not positive at the given pressure."
    bracket_failed = "A root was not bracketed (no sign change in the search interval)."
    not_converged = "The iterative solve did not converge (see the iteration count and residual)."


#: Members that count as success (the regimes included).
SUCCESSFUL = (RESULTS.successful, RESULTS.bulging, RESULTS.no_peak, RESULTS.no_propagation,
              RESULTS.shell_below_peak, RESULTS.shell_inactive, RESULTS.shell_active)
#: The bulging regimes in the order of :data:`jaxdeploy.physics.bulging.REGIMES`.
REGIME_MEMBERS = (RESULTS.bulging, RESULTS.no_peak, RESULTS.no_propagation, RESULTS.shell_below_peak,
                  RESULTS.shell_inactive, RESULTS.shell_active)


def is_successful(result) -> jnp.ndarray:
    """Boolean array: ``result`` (a :class:`RESULTS` item, possibly batched) is a success.

    One comparison: the successful members are declared first, so they hold the lowest codes
    (``tests/test_results.py`` checks it)."""
    return result._value < len(SUCCESSFUL)


def where(pred, a, b) -> RESULTS:
    """Elementwise ``a if pred else b`` for :class:`RESULTS` items and a boolean array ``pred``
    of any shape (``RESULTS.where`` accepts only a scalar predicate)."""
    value = jnp.where(pred, a._value, b._value)
    return eqx.tree_at(lambda r: r._value, RESULTS.successful, value)


def from_regime(regime, converged) -> RESULTS:
    """The regime member for integer ``regime`` (index into ``REGIMES``) where ``converged``,
    else :attr:`RESULTS.not_converged` (traceable, any batch shape)."""
    regime = jnp.asarray(regime)
    value = jnp.asarray([m._value for m in REGIME_MEMBERS])[jnp.clip(regime, 0, len(REGIME_MEMBERS) - 1)]
    return where(converged, eqx.tree_at(lambda r: r._value, RESULTS.successful, value), RESULTS.not_converged)


def from_optimistix(result) -> RESULTS:
    """Map an ``optimistix.RESULTS`` item onto :class:`RESULTS` (traceable, any batch shape)."""
    import optimistix as optx  # imported on use: a cached command line kernel never needs it

    out = where(result == optx.RESULTS.successful, RESULTS.successful, RESULTS.not_converged)
    out = where(result == optx.RESULTS.max_steps_reached, RESULTS.max_steps_reached, out)
    out = where(result == optx.RESULTS.singular, RESULTS.singular, out)
    return where(result == optx.RESULTS.nonlinear_divergence, RESULTS.nonfinite, out)


def raise_if_failed(tree, result, throw: bool, where: str):
    """``tree`` unchanged; with ``throw`` an ``eqx.error_if`` (works under ``jit``) on failure,
    naming ``where``."""
    if not throw:
        return tree
    return eqx.error_if(tree, ~is_successful(result), f"{where}: the solve failed (see its result field)")


def name(result) -> str | list:
    """Member name(s) of a concrete (non-traced) result: ``"shell_active"``, or a list when batched."""
    import numpy as np

    index = {int(item._value): key for key, item in RESULTS._name_to_item.items()}
    values = np.asarray(result._value)
    if values.ndim == 0:
        return index[int(values)]
    return [index[int(v)] for v in values.ravel()]
