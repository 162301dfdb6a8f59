"""Sensitivities: Jacobians of outputs with respect to design parameters, ranked.

For outputs ``y(x)`` (node positions, amplitude, drop, ...) of the physical design ``x``
the Jacobian ``J_ij = dy_i / dx_j`` is computed by reverse mode (``jax.jacrev``; one VJP per
output entry, through the implicit-function-theorem derivative of each solve) or forward
mode (``jax.jacfwd``). Parameters of
different units are compared by the *normalised* sensitivity

    S_ij = J_ij * delta_j,   delta_j = |x_j|   (``normalise="value"``: change of y_i per
                                               100 % change of x_j, first order)

or ``delta_j = upper_j - lower_j`` (``"range"``), or ``delta_j = 1`` (``None``: raw units).
:func:`rank` orders parameters by ``|S_ij|`` for one output (or by the Euclidean norm over a
vector output, e.g. a tip position).
"""

from __future__ import annotations

import dataclasses

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from jaxdeploy.design.params import DesignSpace

__all__ = ["Sensitivity", "jacobian", "rank", "evaluate"]


@dataclasses.dataclass
class Sensitivity:
    """``jac[output]``: array of shape ``output.shape + (n_params,)``; ``keys``: parameter keys;
    ``values``: the design; ``outputs``: output values at the design."""

    keys: tuple
    values: dict
    outputs: dict
    jac: dict

    def normalised(self, output, space: DesignSpace | None = None, normalise="value") -> np.ndarray:
        J = np.asarray(self.jac[output])
        if normalise is None:
            return J
        if normalise == "value":
            scale = np.array([abs(self.values[k]) for k in self.keys])
        elif normalise == "range":
            if space is None:
                raise ValueError("normalise='range' needs the design space (bounds)")
            scale = np.array([space[k].upper - space[k].lower for k in self.keys])
            if not np.all(np.isfinite(scale)):
                raise ValueError("normalise='range' needs finite bounds for every parameter")
        else:
            raise ValueError(f"normalise must be None, 'value' or 'range', got {normalise!r}")
        return J * scale

    def to_dict(self) -> dict:
        return {"keys": list(self.keys), "values": self.values,
                "outputs": {k: np.asarray(v).tolist() for k, v in self.outputs.items()},
                "jacobian": {k: np.asarray(v).tolist() for k, v in self.jac.items()}}


def _with(base, keys, x):
    v = dict(base)
    v.update({k: x[i] for i, k in enumerate(keys)})
    return v


@eqx.filter_jit
def _outputs(fn, keys, base, x):
    return fn(_with(base, keys, x))


@eqx.filter_jit
def _jacobian(fn, keys, base, x, mode):
    jac = jax.jacrev if mode == "rev" else jax.jacfwd
    return jac(lambda y: fn(_with(base, keys, y)))(x)


def evaluate(fn, values: dict, keys=None):
    """``fn(values)`` through the same compiled path as :func:`jacobian` (for finite differences)."""
    keys, base, x0 = _prepare(values, keys)
    return jax.device_get(_outputs(fn, keys, base, x0))


def _prepare(values, keys):
    keys = tuple(values) if keys is None else tuple(keys)
    if not keys:
        raise ValueError("keys must name at least one parameter, got none")
    missing = [k for k in keys if k not in values]
    if missing:
        raise ValueError(f"keys {missing} are not in the design values {sorted(values)}")
    base = {k: jnp.asarray(v, float) for k, v in values.items()}
    return keys, base, jnp.stack([base[k] for k in keys])


def jacobian(fn, values: dict, keys=None, mode: str = "rev") -> Sensitivity:
    """Jacobians of ``fn(values) -> {name: array}`` w.r.t. the parameters ``keys`` (default all).

    ``fn`` must be traceable (e.g. a solve inside) and stable (a module-level function or
    one object reused across calls: it keys the compiled code). Other keys stay fixed.
    ``mode``: ``"rev"`` (``jax.jacrev``, one VJP per output entry; works with the scene
    evaluator's custom implicit VJP) or ``"fwd"`` (``jax.jacfwd``, one JVP per parameter; needs
    an evaluator with ``adjoint="optimistix"`` or ``"unrolled"``).
    Returns a :class:`Sensitivity`. Raises ``ValueError`` for keys missing from ``values``.
    """
    if mode not in ("rev", "fwd"):
        raise ValueError(f"mode must be 'rev' or 'fwd', got {mode!r}")
    keys, base, x0 = _prepare(values, keys)
    outputs = _outputs(fn, keys, base, x0)
    jac = _jacobian(fn, keys, base, x0, mode)
    return Sensitivity(keys, {k: float(base[k]) for k in keys}, jax.device_get(outputs), jax.device_get(jac))


def rank(sens: Sensitivity, output: str, *, space: DesignSpace | None = None, normalise="value"):
    """Parameters ordered by ``|S|`` for ``output`` (a vector output ranks by the norm over
    its entries): a list of ``(key, magnitude, signed_or_vector_sensitivity)``."""
    if output not in sens.jac:
        raise ValueError(f"no output {output!r}; outputs are {sorted(sens.jac)}")
    S = sens.normalised(output, space, normalise)
    flat = S.reshape(-1, len(sens.keys))
    mag = np.sqrt(np.sum(flat**2, axis=0))
    order = np.argsort(-mag, kind="stable")
    out = []
    for j in order:
        vec = flat[:, j]
        out.append((sens.keys[j], float(mag[j]), float(vec[0]) if vec.size == 1 else vec.tolist()))
    return out
