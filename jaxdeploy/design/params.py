"""Design parameters: named scalars with bounds kept by smooth transforms, and freezing.

A design is a flat mapping ``key -> scalar`` with keys ``"family/name"``:

* ``"length/<element>"``: deployed element length ``L_s`` (m) of a scene element;
* ``"pressure/<supply>"``: supply pressure ``P`` (Pa), acting through each element's ``B_eq(P)``;
* ``"shell_ratio/<tube>"``: shell radius over core radius ``R_s / R`` (dimensionless), acting
  through the bulging layer (peak and propagation pressure, drop, synchrony margin);
* any other family (``"x/a"``): a free parameter read by a user evaluator.

The optimiser works on unconstrained variables ``u`` (one per free parameter). Bounds
``[lower, upper]`` are kept *exactly* by the transform ``x = T(u)`` chosen from the bounds:

===================  ==============================================  ===========================
bounds               transform ``x = T(u)``                          inverse ``u = T^-1(x)``
===================  ==============================================  ===========================
both finite          ``lower + (upper - lower) sigmoid(u)``           ``logit((x - lower)/(upper - lower))``
lower only           ``lower + exp(u)`` (log transform)               ``log(x - lower)``
upper only           ``upper - exp(u)``                               ``log(upper - x)``
none                 ``scale * u``                                    ``x / scale``
===================  ==============================================  ===========================

All transforms are scale free (a unit step in ``u`` is a relative change in ``x`` or a fixed
fraction of the range), which is what first-order optimisers (Adam) want when lengths
(~0.1 m) and pressures (~1e5 Pa) share one design. The initial value must lie strictly
inside the bounds (the transforms reach the bounds only at ``u = +-inf``).

Frozen parameters keep their value: they are not optimisation variables (not in ``u``) but
still enter the evaluation, so freezing never changes what the model sees.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Mapping

import jax
import jax.numpy as jnp
import numpy as np

__all__ = ["Param", "DesignSpace", "length_params", "pressure_params", "apply_to_scene", "check_scene_keys",
           "SCENE_FAMILIES"]

#: Families bound to scene leaves by :func:`apply_to_scene`.
SCENE_FAMILIES = ("length", "pressure")


def _float(name, value) -> float:
    try:
        out = float(value)
    except (TypeError, ValueError) as err:
        raise ValueError(f"{name} must be a real number, got {value!r}") from err
    return out


@dataclasses.dataclass(frozen=True)
class Param:
    """One scalar design parameter (hashable: it is static configuration of a compiled step).

    ``key``: ``"family/name"``; ``value``: initial physical value (SI); ``lower``, ``upper``:
    bounds (``-inf``/``inf`` for none); ``frozen``: keep ``value``; ``scale``: unit of ``u``
    for unbounded parameters (ignored otherwise).
    """

    key: str
    value: float
    lower: float = -math.inf
    upper: float = math.inf
    frozen: bool = False
    scale: float = 1.0

    def __post_init__(self):
        if not isinstance(self.key, str) or self.key.count("/") != 1 or not all(self.key.split("/")):
            raise ValueError(f"parameter key must read 'family/name', got {self.key!r}")
        k = self.key
        for field in ("value", "lower", "upper", "scale"):
            object.__setattr__(self, field, _float(f"parameter {k!r} {field}", getattr(self, field)))
        if math.isnan(self.lower) or math.isnan(self.upper):
            raise ValueError(f"parameter {k!r} bounds must not be NaN, got [{self.lower}, {self.upper}]")
        if self.lower > self.upper:
            raise ValueError(f"parameter {k!r} bounds must have lower <= upper, got lower={self.lower} > upper={self.upper}")
        if not math.isfinite(self.value):
            raise ValueError(f"parameter {k!r} value must be finite, got {self.value}")
        if not (math.isfinite(self.scale) and self.scale > 0):
            raise ValueError(f"parameter {k!r} scale must be finite and > 0, got {self.scale}")
        if not self.frozen and not (self.lower < self.value < self.upper):
            raise ValueError(
                f"parameter {k!r} value must lie strictly inside its bounds ({self.lower}, {self.upper}) "
                f"for the bounding transform, got {self.value} (freeze it to hold it on a bound)"
            )
        if self.frozen and not (self.lower <= self.value <= self.upper):
            raise ValueError(f"parameter {k!r} value must lie in [{self.lower}, {self.upper}], got {self.value}")

    @property
    def family(self) -> str:
        return self.key.split("/")[0]

    @property
    def name(self) -> str:
        return self.key.split("/")[1]

    @property
    def transform(self) -> str:
        """``"sigmoid"``, ``"log"``, ``"neglog"`` or ``"affine"`` (see the module table)."""
        lo, hi = math.isfinite(self.lower), math.isfinite(self.upper)
        return "sigmoid" if lo and hi else "log" if lo else "neglog" if hi else "affine"

    def forward(self, u):
        """Physical value ``x = T(u)`` (traceable)."""
        t = self.transform
        if t == "sigmoid":
            return self.lower + (self.upper - self.lower) * jax.nn.sigmoid(u)
        if t == "log":
            return self.lower + jnp.exp(u)
        if t == "neglog":
            return self.upper - jnp.exp(u)
        return self.scale * u

    def inverse(self, x):
        """Unconstrained ``u = T^-1(x)``; ``x`` strictly inside the bounds."""
        t = self.transform
        if t == "sigmoid":
            r = (x - self.lower) / (self.upper - self.lower)
            return jnp.log(r) - jnp.log1p(-r)
        if t == "log":
            return jnp.log(x - self.lower)
        if t == "neglog":
            return jnp.log(self.upper - x)
        return x / self.scale

    def to_dict(self) -> dict:
        d = {"key": self.key, "value": self.value, "frozen": self.frozen}
        d["lower"] = self.lower if math.isfinite(self.lower) else None
        d["upper"] = self.upper if math.isfinite(self.upper) else None
        if self.scale != 1.0:
            d["scale"] = self.scale
        return d

    @classmethod
    def from_dict(cls, d) -> "Param":
        if not isinstance(d, Mapping) or "key" not in d or "value" not in d:
            raise ValueError(f"a parameter must be an object with 'key' and 'value', got {d!r}")
        lo = d.get("lower")
        hi = d.get("upper")
        return cls(d["key"], d["value"], -math.inf if lo is None else lo, math.inf if hi is None else hi,
                   bool(d.get("frozen", False)), d.get("scale", 1.0))


@dataclasses.dataclass(frozen=True)
class DesignSpace:
    """An ordered set of :class:`Param` (hashable; a static part of every compiled step).

    ``values(u)`` maps the unconstrained variables (a dict over the free keys) to the full
    physical design (a dict over all keys); ``initial()`` is ``u`` of the initial values.
    """

    params: tuple

    def __post_init__(self):
        params = tuple(self.params)
        for i, p in enumerate(params):
            if not isinstance(p, Param):
                raise ValueError(f"design params[{i}] must be a Param, got {type(p).__name__}")
        keys = [p.key for p in params]
        dup = sorted({k for k in keys if keys.count(k) > 1})
        if dup:
            raise ValueError(f"design parameter keys must be unique, got duplicates {dup}")
        if not params:
            raise ValueError("a design space must hold at least one parameter, got 0")
        object.__setattr__(self, "params", params)

    # -- lookups -------------------------------------------------------------------------
    @property
    def keys(self) -> tuple:
        return tuple(p.key for p in self.params)

    @property
    def free_keys(self) -> tuple:
        return tuple(p.key for p in self.params if not p.frozen)

    def __getitem__(self, key) -> Param:
        for p in self.params:
            if p.key == key:
                return p
        raise ValueError(f"no design parameter {key!r}; parameters are {list(self.keys)}")

    def family(self, family: str) -> tuple:
        """Keys of one family, in order."""
        return tuple(p.key for p in self.params if p.family == family)

    # -- maps ----------------------------------------------------------------------------
    def initial(self) -> dict:
        """Unconstrained variables ``u`` of the initial values (free parameters only)."""
        return {p.key: jnp.asarray(p.inverse(p.value), float) for p in self.params if not p.frozen}

    def initial_values(self) -> dict:
        return {p.key: jnp.asarray(p.value, float) for p in self.params}

    def values(self, u: Mapping) -> dict:
        """Physical design ``{key: x}`` from ``u`` (traceable; frozen keys are constants)."""
        missing = [k for k in self.free_keys if k not in u]
        if missing:
            raise ValueError(f"unconstrained variables are missing {missing}")
        out = {}
        for p in self.params:
            out[p.key] = jnp.asarray(p.value, float) if p.frozen else p.forward(u[p.key])
        return out

    def unconstrain(self, values: Mapping) -> dict:
        """``u`` from physical values (each strictly inside its bounds)."""
        out = {}
        for p in self.params:
            if p.frozen:
                continue
            if p.key not in values:
                raise ValueError(f"values are missing the free parameter {p.key!r}")
            x = values[p.key]
            if _concrete(x) and not (p.lower < float(x) < p.upper):
                raise ValueError(f"parameter {p.key!r} value must lie strictly inside ({p.lower}, {p.upper}), got {float(x)}")
            out[p.key] = jnp.asarray(p.inverse(jnp.asarray(x, float)), float)
        return out

    # -- derived spaces ------------------------------------------------------------------
    def with_values(self, values: Mapping) -> "DesignSpace":
        """Same bounds and freezing, new initial values (e.g. a result as the next start)."""
        unknown = sorted(set(values) - set(self.keys))
        if unknown:
            raise ValueError(f"values name unknown parameters {unknown}; parameters are {list(self.keys)}")
        return DesignSpace(tuple(dataclasses.replace(p, value=float(values.get(p.key, p.value))) for p in self.params))

    def freeze(self, keys: Iterable[str], frozen: bool = True) -> "DesignSpace":
        """Freeze (or with ``frozen=False`` unfreeze) the given keys."""
        keys = list(keys)
        for k in keys:
            self[k]  # raises for unknown keys
        return DesignSpace(tuple(dataclasses.replace(p, frozen=frozen) if p.key in keys else p for p in self.params))

    def to_dict(self) -> dict:
        return {"params": [p.to_dict() for p in self.params]}

    @classmethod
    def from_dict(cls, d) -> "DesignSpace":
        if not isinstance(d, Mapping) or not isinstance(d.get("params"), list):
            raise ValueError(f"a design space must be an object with a 'params' list, got {d!r}")
        return cls(tuple(Param.from_dict(p) for p in d["params"]))


def _concrete(x) -> bool:
    return not isinstance(x, jax.core.Tracer)


# -- scene binding ---------------------------------------------------------------------------
def _bounds(bounds, key, default):
    if bounds is None:
        return default
    if isinstance(bounds, Mapping):
        return bounds.get(key, default)
    return bounds


def length_params(scene, names=None, *, bounds=(0.0, math.inf), frozen=()) -> list:
    """:class:`Param` for element lengths (m) at the scene's current values.

    ``names``: element names (default all); ``bounds``: one ``(lower, upper)`` pair for all,
    or a dict ``name -> (lower, upper)``; ``frozen``: names to freeze.
    """
    names = list(scene.element_names if names is None else names)
    out = []
    for n in names:
        if n not in scene.element_names:
            raise ValueError(f"parameter names element {n!r}, which does not exist; "
                             f"elements are {list(scene.element_names)}")
        el = scene.element(n)
        lo, hi = _bounds(bounds, n, (0.0, math.inf))
        out.append(Param(f"length/{n}", float(el.length), lo, hi, frozen=n in frozen))
    return out


def pressure_params(scene, names=None, *, bounds=(0.0, math.inf), frozen=()) -> list:
    """:class:`Param` for supply pressures (Pa) at the scene's current values."""
    supplies = {s.name: s for s in scene.supplies}
    names = list(supplies if names is None else names)
    out = []
    for n in names:
        if n not in supplies:
            raise ValueError(f"parameter names supply {n!r}, which does not exist; supplies are {sorted(supplies)}")
        lo, hi = _bounds(bounds, n, (0.0, math.inf))
        out.append(Param(f"pressure/{n}", float(supplies[n].pressure), lo, hi, frozen=n in frozen))
    return out


def check_scene_keys(space: DesignSpace, scene) -> None:
    """Raise ``ValueError`` when a scene-family parameter names a missing element or supply."""
    elements = set(scene.element_names)
    supplies = {s.name for s in scene.supplies}
    for p in space.params:
        if p.family == "length" and p.name not in elements:
            raise ValueError(
                f"parameter {p.key!r} names element {p.name!r}, which does not exist; elements are {sorted(elements)}"
            )
        if p.family == "pressure" and p.name not in supplies:
            raise ValueError(
                f"parameter {p.key!r} names supply {p.name!r}, which does not exist; supplies are {sorted(supplies)}"
            )


def apply_to_scene(scene, values: Mapping, overrides: Mapping | None = None):
    """A new scene with ``length/*`` and ``pressure/*`` values set (traceable, no recompilation).

    ``overrides`` (same keys) take precedence, e.g. a fixed pressure of a second load state.
    Other families are ignored here (they belong to other layers).
    """
    import equinox as eqx

    vals = dict(values)
    if overrides:
        vals.update(overrides)
    el_idx = {e.name: i for i, e in enumerate(scene.elements)}
    sp_idx = {s.name: i for i, s in enumerate(scene.supplies)}
    lengths = {k.split("/")[1]: v for k, v in vals.items() if k.startswith("length/")}
    pressures = {k.split("/")[1]: v for k, v in vals.items() if k.startswith("pressure/")}
    for n in lengths:
        if n not in el_idx:
            raise ValueError(f"parameter 'length/{n}' names element {n!r}, which does not exist; elements are {sorted(el_idx)}")
    for n in pressures:
        if n not in sp_idx:
            raise ValueError(f"parameter 'pressure/{n}' names supply {n!r}, which does not exist; supplies are {sorted(sp_idx)}")
    if lengths:
        idx = [el_idx[n] for n in lengths]
        scene = eqx.tree_at(lambda s: [s.elements[i].length for i in idx], scene,
                            [jnp.asarray(v, float) for v in lengths.values()])
    if pressures:
        idx = [sp_idx[n] for n in pressures]
        scene = eqx.tree_at(lambda s: [s.supplies[i].pressure for i in idx], scene,
                            [jnp.asarray(v, float) for v in pressures.values()])
    return scene


def as_numpy(values: Mapping) -> dict:
    """Plain floats (for JSON and printing)."""
    return {k: float(np.asarray(v)) for k, v in values.items()}
