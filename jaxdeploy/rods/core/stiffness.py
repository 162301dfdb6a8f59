"""Effective bending stiffness of a deployed element, ``B_eq(P)`` (``docs/theory/rods.md#stiffness``).

A deployed core-shell element behaves as an inextensible, unshearable Kirchhoff rod whose
bending stiffness grows with the supply pressure. The paper fits a linear law from
three-point-bending tests in the small-deflection range, where the midspan deflection of a
simply supported beam of span ``L`` under a central force ``F`` is (Euler-Bernoulli)

    F = 48 B delta / L^3.

Laws are ``equinox.Module`` s whose numbers are PyTree leaves (differentiable, vmappable);
``law(P)`` returns ``B`` in N m^2 for ``P`` in Pa. Other laws plug in by subclassing
:class:`AbstractStiffnessLaw` (and, for JSON scenes, :func:`register_law`).
"""

from __future__ import annotations

import abc

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from jaxdeploy import _validate as V

__all__ = [
    "AbstractStiffnessLaw",
    "LinearStiffness",
    "ConstantStiffness",
    "ModulusScaled",
    "StiffnessFit",
    "fit_three_point_bending",
    "three_point_bending_stiffness",
    "register_law",
    "law_from_dict",
    "law_to_dict",
]


class AbstractStiffnessLaw(eqx.Module):
    """A bending-stiffness law ``B(P)``: pressure (Pa) -> stiffness (N m^2)."""

    @abc.abstractmethod
    def __call__(self, pressure):
        """Return ``B`` (N m^2) at gauge pressure ``pressure`` (Pa)."""

    @abc.abstractmethod
    def zero_pressure(self):
        """Pressure (Pa) where the law vanishes (``-inf`` if it never does)."""


def _arr(x):
    return jnp.asarray(x, dtype=float)


class LinearStiffness(AbstractStiffnessLaw):
    """``B(P) = offset + slope * P`` (offset in N m^2, slope in N m^2 / Pa).

    The three-point-bending fit of the paper (Fig. 3b) is of this form.
    """

    offset: jnp.ndarray
    slope: jnp.ndarray

    def __init__(self, offset=0.0, slope=0.0):
        V.finite("LinearStiffness.offset", offset)
        V.finite("LinearStiffness.slope", slope)
        self.offset = _arr(offset)
        self.slope = _arr(slope)

    def __call__(self, pressure):
        return self.offset + self.slope * pressure

    def zero_pressure(self):
        return jnp.where(self.slope != 0, -self.offset / jnp.where(self.slope != 0, self.slope, 1.0), -jnp.inf)


class ConstantStiffness(AbstractStiffnessLaw):
    """Pressure-independent stiffness ``B`` (N m^2): a plain elastic rod."""

    value: jnp.ndarray

    def __init__(self, value):
        V.positive("ConstantStiffness.value", value)
        self.value = _arr(value)

    def __call__(self, pressure):
        return self.value + 0.0 * pressure

    def zero_pressure(self):
        return -jnp.inf


class ModulusScaled(AbstractStiffnessLaw):
    """The law of the same element built from a latex ``factor`` times stiffer:
    ``B'(P) = factor * law(P / factor)`` (dimensionless ``factor = mu' / mu``).

    Why (scale invariance of the core-shell element): the latex core is the element's only
    elastic material (the shell is an inextensible sleeve, docs/theory/rods.md#stiffness), so every
    stress of the deployed tube scales with ``mu`` at a fixed dimensionless pressure
    ``p = P R / (mu H)`` (``jaxdeploy.physics.tube``), and the bending stiffness reads
    ``B_eq = mu H R^3 f(P R / (mu H))``. Hence ``B_eq(P; s mu) = s B_eq(P / s; mu)`` for any law:
    a linear law ``B_0 + b P`` becomes ``s B_0 + b P`` (the core's own bending scales with the
    modulus, the pressure stiffening does not). Used by the tolerance analysis's ``material/mu``
    key (:mod:`jaxdeploy.design.tolerance`); not a JSON scene law."""

    law: AbstractStiffnessLaw
    factor: jnp.ndarray

    def __init__(self, law, factor):
        if not isinstance(law, AbstractStiffnessLaw):
            raise ValueError(f"law must be a stiffness law (AbstractStiffnessLaw), got {type(law).__name__}")
        V.positive("ModulusScaled.factor", factor)
        self.law = law
        self.factor = _arr(factor)

    def __call__(self, pressure):
        return self.factor * self.law(pressure / self.factor)

    def zero_pressure(self):
        return self.factor * self.law.zero_pressure()


_LAWS: dict[str, type] = {"linear": LinearStiffness, "constant": ConstantStiffness}
_LAW_FIELDS = {"linear": ("offset", "slope"), "constant": ("value",)}


def register_law(kind: str, cls: type, fields: tuple[str, ...]) -> None:
    """Register a law class for JSON scenes: ``{"kind": kind, field: value, ...}``."""
    if not (isinstance(cls, type) and issubclass(cls, AbstractStiffnessLaw)):
        raise ValueError(f"law class must subclass AbstractStiffnessLaw, got {cls!r}")
    _LAWS[kind] = cls
    _LAW_FIELDS[kind] = tuple(fields)


def law_to_dict(law: AbstractStiffnessLaw) -> dict:
    for kind, cls in _LAWS.items():
        if type(law) is cls:
            return {"kind": kind, **{f: float(getattr(law, f)) for f in _LAW_FIELDS[kind]}}
    raise ValueError(f"stiffness law {type(law).__name__} is not registered (see register_law)")


def law_from_dict(d, where: str = "law") -> AbstractStiffnessLaw:
    if not isinstance(d, dict):
        raise ValueError(f"{where} must be an object with a 'kind', got {d!r}")
    kind = d.get("kind")
    V.one_of(f"{where}.kind", kind, tuple(_LAWS))
    fields = _LAW_FIELDS[kind]
    extra = set(d) - set(fields) - {"kind"}
    if extra:
        raise ValueError(f"{where} has unknown fields {sorted(extra)}; allowed {list(fields)}")
    missing = [f for f in fields if f not in d]
    if missing:
        raise ValueError(f"{where} (kind {kind!r}) is missing fields {missing}")
    return _LAWS[kind](**{f: d[f] for f in fields})


def three_point_bending_stiffness(span, force, deflection):
    """Small-deflection stiffness ``B = F L^3 / (48 delta)`` (N m^2) of a simply supported beam.
    ``deflection`` must be finite and nonzero (a zero deflection has no stiffness to read)."""
    V.positive("span", span)
    V.finite("force", force)
    V.finite("deflection", deflection)
    if V.is_concrete(deflection) and np.any(np.asarray(deflection, float) == 0):
        raise ValueError(f"deflection must be nonzero, got {np.asarray(deflection, float).tolist()}")
    return force * span**3 / (48.0 * deflection)


class StiffnessFit(eqx.Module):
    """Result of :func:`fit_three_point_bending`.

    ``law`` is the fitted :class:`LinearStiffness`; ``offset_std``/``slope_std`` are the
    one-sigma standard errors of its coefficients; ``pressures`` (Pa), ``stiffness`` and
    ``stiffness_std`` (N m^2) are the per-pressure stiffnesses from the force-deflection slopes.
    """

    law: LinearStiffness
    offset_std: float
    slope_std: float
    pressures: np.ndarray
    stiffness: np.ndarray
    stiffness_std: np.ndarray


def _line_fit(x, y, w=None, through_origin=False):
    """Weighted least squares ``y = a + b x`` (or ``y = b x``); returns (a, b, sa, sb)."""
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    w = np.ones_like(x) if w is None else np.asarray(w, float)
    if through_origin:
        b = np.sum(w * x * y) / np.sum(w * x * x)
        res = y - b * x
        dof = max(len(x) - 1, 1)
        s2 = np.sum(w * res**2) / dof
        return 0.0, b, 0.0, float(np.sqrt(s2 / np.sum(w * x * x)))
    A = np.stack([np.ones_like(x), x], axis=1)
    Aw = A * w[:, None]
    N = A.T @ Aw
    coef = np.linalg.solve(N, Aw.T @ y)
    res = y - A @ coef
    dof = max(len(x) - 2, 1)
    s2 = np.sum(w * res**2) / dof
    cov = s2 * np.linalg.inv(N)
    return float(coef[0]), float(coef[1]), float(np.sqrt(cov[0, 0])), float(np.sqrt(cov[1, 1]))


def fit_three_point_bending(span, pressures, deflections, forces, max_deflection_ratio=0.05):
    """Fit ``B_eq(P) = offset + slope P`` from three-point-bending force-deflection data.

    For each pressure ``pressures[i]`` (Pa), ``deflections[i]`` (m) and ``forces[i]`` (N) are
    the measured curve. Points with ``delta/span <= max_deflection_ratio`` (the
    small-deflection range where ``F = 48 B delta / L^3`` holds) are fitted by a line through
    the origin, giving ``B_i = slope_i L^3 / 48`` and its standard error. The ``B_i`` are then
    fitted against ``P`` by weighted least squares (weights ``1/std^2`` where the stds are
    positive, else uniform), giving offset and slope with standard errors.
    """
    V.positive("span", span)
    V.in_range("max_deflection_ratio", max_deflection_ratio, 0.0, 1.0, lower_open=True)
    V.finite("pressures", pressures)
    pressures = np.asarray(pressures, float)
    if pressures.ndim != 1 or len(np.unique(pressures)) < 2:
        raise ValueError(f"pressures must be a list of at least 2 distinct values to fit a line, got "
                         f"{pressures.tolist()}")
    if len(deflections) != len(pressures) or len(forces) != len(pressures):
        raise ValueError(
            f"deflections and forces must hold one curve per pressure ({len(pressures)}), "
            f"got {len(deflections)} and {len(forces)}"
        )
    B, sB = [], []
    for i, (d, f) in enumerate(zip(deflections, forces)):
        d = np.asarray(d, float)
        f = np.asarray(f, float)
        V.finite(f"deflections[{i}]", d)
        V.finite(f"forces[{i}]", f)
        if d.shape != f.shape:
            raise ValueError(f"deflections[{i}] and forces[{i}] must have the same shape, got {d.shape}, {f.shape}")
        mask = (np.abs(d) <= max_deflection_ratio * span) & (d != 0)
        if mask.sum() < 2:
            raise ValueError(
                f"curve {i} has {int(mask.sum())} points with 0 < |delta|/span <= {max_deflection_ratio}; need >= 2"
            )
        _, k, _, sk = _line_fit(d[mask], f[mask], through_origin=True)
        B.append(k * span**3 / 48.0)
        sB.append(sk * span**3 / 48.0)
    B = np.asarray(B)
    sB = np.asarray(sB)
    w = 1.0 / sB**2 if np.all(sB > 0) else None
    a, b, sa, sb = _line_fit(pressures, B, w)
    return StiffnessFit(LinearStiffness(a, b), sa, sb, pressures, B, sB)
