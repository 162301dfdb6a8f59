"""Boundary and joint conditions of planar Kirchhoff rods.

State convention (shared by the whole continuum solver). Along arc length ``s`` an
element carries the state ``(x, y, theta, n_x, n_y, m)``:

- ``x, y`` [m]: centreline position; ``theta`` [rad]: tangent angle, ``r' = (cos theta, sin theta)``;
- ``n = (n_x, n_y)`` [N]: internal force, the force that the material on ``(s, L]`` exerts on
  the material on ``[0, s]``;
- ``m`` [N m]: internal bending moment, same convention, ``m = B (theta' - kappa0)``.

Kinematic component ``i`` (``x``, ``y``, ``theta``) is work-conjugate to static component
``i`` (``n_x``, ``n_y``, ``m``). At an end, each of the three pairs is either *fixed*
(the kinematic value is imposed, the static one is an unknown reaction) or *loaded*
(the external force / moment is imposed, the kinematic value is unknown).

Sign of loads: a tiny end segment in equilibrium gives ``n(0) = -F_0, m(0) = -M_0`` at the
start and ``n(L) = F_L, m(L) = M_L`` at the end, where ``F, M`` are the external force [N] and
moment [N m] applied on the rod at that end.
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from jaxdeploy import _validate

__all__ = ["KINEMATIC", "STATIC", "EndCondition", "pinned", "clamped", "free", "roller"]

KINEMATIC = ("x", "y", "theta")
STATIC = ("force_x", "force_y", "moment")


class EndCondition(eqx.Module):
    """Conditions at one end of an element (or at a joint node, for an element with children).

    Fields:
    - ``fixed``: static ``(bool, bool, bool)``: whether ``x``, ``y``, ``theta`` are imposed.
    - ``value``: ``(3,)`` imposed ``(x [m], y [m], theta [rad])``; entries with ``fixed`` False are unused.
    - ``load``: ``(3,)`` external ``(F_x [N], F_y [N], M [N m])`` applied at the end; entries with
      ``fixed`` True are unused (the reaction there is an unknown of the solve).

    Use the constructors :func:`pinned`, :func:`clamped`, :func:`free`, :func:`roller`.
    """

    value: Float[Array, "3"]
    load: Float[Array, "3"]
    fixed: tuple[bool, bool, bool] = eqx.field(static=True)

    def __check_init__(self):
        if len(self.fixed) != 3 or not all(isinstance(f, bool) for f in self.fixed):
            raise ValueError(f"EndCondition.fixed must be three bools (x, y, theta), got {self.fixed!r}")
        _validate.finite("EndCondition.value", self.value)
        _validate.finite("EndCondition.load", self.load)


def _vec3(a, b, c):
    """Stack three scalars: NumPy on the host when all are concrete (no device dispatch per call),
    ``jnp`` when any is traced (so that conditions stay differentiable)."""
    if _validate.is_concrete((a, b, c)):
        return np.array([float(a), float(b), float(c)])
    return jnp.stack([jnp.asarray(a, float), jnp.asarray(b, float), jnp.asarray(c, float)])


def _xy(name, position):
    _validate.finite(name, position)
    p = np.asarray(position, float) if _validate.is_concrete(position) else jnp.asarray(position, float)
    if p.shape != (2,):
        raise ValueError(f"{name} must have shape (2,) (x, y) [m], got shape {p.shape}")
    return p


def pinned(position=(0.0, 0.0), moment=0.0) -> EndCondition:
    """Pinned end: position [m] imposed, angle free, applied moment ``M`` [N m] (0: torque free)."""
    p = _xy("position", position)
    _validate.finite("moment", moment)
    return EndCondition(_vec3(p[0], p[1], 0.0), _vec3(0.0, 0.0, moment), (True, True, False))


def clamped(position=(0.0, 0.0), angle=0.0) -> EndCondition:
    """Clamped end: position [m] and tangent angle [rad] imposed."""
    p = _xy("position", position)
    _validate.finite("angle", angle)
    return EndCondition(_vec3(p[0], p[1], angle), _vec3(0.0, 0.0, 0.0), (True, True, True))


def free(force=(0.0, 0.0), moment=0.0) -> EndCondition:
    """Free end (or a free joint node) loaded by an external force [N] and moment [N m]."""
    f = _xy("force", force)
    _validate.finite("moment", moment)
    return EndCondition(_vec3(0.0, 0.0, 0.0), _vec3(f[0], f[1], moment), (False, False, False))


def roller(y=0.0, force_x=0.0, moment=0.0) -> EndCondition:
    """End sliding on the line ``y = const`` [m]: ``y`` imposed, axial force ``F_x`` [N] and moment
    [N m] applied (a compressive end load on an end at ``x > 0`` is ``force_x = -F``)."""
    for name, v in (("y", y), ("force_x", force_x), ("moment", moment)):
        _validate.finite(name, v)
    return EndCondition(_vec3(0.0, y, 0.0), _vec3(force_x, 0.0, moment), (False, True, False))
