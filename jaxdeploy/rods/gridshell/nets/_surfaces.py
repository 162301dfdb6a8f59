"""Smooth target surfaces for Chebyshev nets: a parametrisation ``X(u, v)`` over a parameter
domain ``{g(u, v) <= 0}`` with a common point (the apex) and two generating directions.

A surface is an ``equinox.Module`` with two methods, ``point(uv) -> (3,)`` (m) and
``level(uv) -> ()`` (negative inside the domain, zero on its boundary curve, positive
outside), plus ``apex`` (parameter point of the generators' common point) and ``generators``
(two parameter directions: the generating curves are the parameter lines ``apex + t d``).
Derivatives are taken by autodiff, so ``point`` must be smooth on a neighbourhood of the
domain (the compass method samples one row of nodes just beyond the boundary).

Built-ins (parameters are pytree leaves: a new radius does not recompile):

* :class:`StereographicCap`: the cap of the ellipsoid ``x^2/A^2 + y^2/B^2 + (z+z0)^2/C^2 = 1``
  above a horizontal cut plane (``z = 0``), parametrised by the stereographic map from the
  bottom pole, ``X = (2 A u, 2 B v, C (1 - rho^2)) / (1 + rho^2) - (0, 0, z0)``,
  ``rho^2 = u^2 + v^2``: smooth everywhere but the bottom pole, so the cap may be higher than
  a half ellipsoid. The cut is the circle ``rho = rho_b`` with
  ``rho_b^2 = (1 - z0/C) / (1 + z0/C)``. The parameter lines ``v = 0``, ``u = 0`` are the
  sections by the planes ``y = 0`` and ``x = 0``. :func:`hemisphere`, :func:`spherical_cap`
  and :func:`ellipsoid_cap` build it.
* :class:`Paraboloid`: ``z = h (1 - (x^2 + y^2) / r^2)`` over the disc of radius ``r``.
* :class:`Cylinder`: ``X = (R sin(u/R), v, R cos(u/R))`` over ``|u| <= U, |v| <= V``
  (developable, ``K = 0``: its Chebyshev net is an exact square lattice).
* :class:`HeightSurface`, :class:`ParametricSurface`: user functions (JAX-traceable).

Gaussian curvature (:func:`gaussian_curvature`) from the fundamental forms,
``K = (L N - M^2) / (E G - F^2)`` (do Carmo, Differential Geometry of Curves and Surfaces,
section 3.3).
"""

from __future__ import annotations

from collections.abc import Callable

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from jaxdeploy import _validate as V

__all__ = [
    "AbstractSurface",
    "StereographicCap",
    "Paraboloid",
    "Cylinder",
    "HeightSurface",
    "ParametricSurface",
    "hemisphere",
    "spherical_cap",
    "ellipsoid_cap",
    "paraboloid",
    "cylinder",
    "gaussian_curvature",
    "area_element",
]


class AbstractSurface(eqx.Module):
    """Interface: ``point(uv)`` (m), ``level(uv)`` (< 0 inside), ``apex``, ``generators``."""

    def point(self, uv):
        raise NotImplementedError

    def level(self, uv):
        raise NotImplementedError

    @property
    def apex(self):
        return (0.0, 0.0)

    @property
    def generators(self):
        return ((1.0, 0.0), (0.0, 1.0))


class StereographicCap(AbstractSurface):
    """Cap of the ellipsoid of semi-axes ``(A, B, C)`` (m) of height ``height`` (m) above its
    base plane ``z = 0``, ``0 < height < 2 C``; apex at ``(0, 0, height)``."""

    axes: jnp.ndarray
    height: jnp.ndarray

    def __init__(self, axes, height):
        V.positive("axes", axes)
        a = np.asarray(axes, float) if V.is_concrete(axes) else None
        if a is not None and a.shape != (3,):
            raise ValueError(f"axes must be three semi-axes (A, B, C), got {a.tolist()}")
        V.positive("height", height)
        if a is not None and V.is_concrete(height) and not float(height) < 2 * a[2]:
            raise ValueError(f"height must lie in (0, 2 C) = (0, {2 * a[2]}), got {float(height)}")
        self.axes = jnp.asarray(axes, float)
        self.height = jnp.asarray(height, float)

    def point(self, uv):
        A, B, C = self.axes
        u, v = uv
        r2 = u * u + v * v
        z0 = C - self.height
        return jnp.stack([2 * A * u, 2 * B * v, C * (1 - r2)]) / (1 + r2) - jnp.stack(
            [jnp.zeros_like(z0), jnp.zeros_like(z0), z0]
        )

    def level(self, uv):
        C = self.axes[2]
        z0 = C - self.height
        rb2 = (1 - z0 / C) / (1 + z0 / C)
        return (uv[0] ** 2 + uv[1] ** 2) / rb2 - 1.0


def hemisphere(radius) -> StereographicCap:
    """Hemisphere of radius ``radius`` (m) on the base plane ``z = 0``."""
    V.positive("radius", radius)
    return StereographicCap((radius, radius, radius), radius)


def spherical_cap(radius, height) -> StereographicCap:
    """Spherical cap of sphere radius ``radius`` (m) and height ``height`` in (0, 2 radius)."""
    V.positive("radius", radius)
    return StereographicCap((radius, radius, radius), height)


def ellipsoid_cap(axes, height) -> StereographicCap:
    """Cap of the ellipsoid with semi-axes ``axes = (A, B, C)`` (m), height in (0, 2 C)."""
    return StereographicCap(axes, height)


class Paraboloid(AbstractSurface):
    """``z = height (1 - (x^2 + y^2) / radius^2)`` over the disc ``x^2 + y^2 <= radius^2`` (m)."""

    radius: jnp.ndarray
    height: jnp.ndarray

    def __init__(self, radius, height):
        V.positive("radius", radius)
        V.positive("height", height)
        self.radius = jnp.asarray(radius, float)
        self.height = jnp.asarray(height, float)

    def point(self, uv):
        x, y = uv
        return jnp.stack([x, y, self.height * (1 - (x * x + y * y) / self.radius**2)])

    def level(self, uv):
        return (uv[0] ** 2 + uv[1] ** 2) / self.radius**2 - 1.0


def paraboloid(radius, height) -> Paraboloid:
    """Paraboloid of base radius ``radius`` (m) and height ``height`` (m)."""
    return Paraboloid(radius, height)


class Cylinder(AbstractSurface):
    """``X = (R sin(u/R), v, R cos(u/R))`` over ``|u| <= half_arc``, ``|v| <= half_length`` (m)."""

    radius: jnp.ndarray
    half_arc: jnp.ndarray
    half_length: jnp.ndarray

    def __init__(self, radius, half_arc, half_length):
        V.positive("radius", radius)
        V.positive("half_arc", half_arc)
        V.positive("half_length", half_length)
        self.radius = jnp.asarray(radius, float)
        self.half_arc = jnp.asarray(half_arc, float)
        self.half_length = jnp.asarray(half_length, float)

    def point(self, uv):
        u, v = uv
        R = self.radius
        return jnp.stack([R * jnp.sin(u / R), v, R * jnp.cos(u / R)])

    def level(self, uv):
        return jnp.maximum(jnp.abs(uv[0]) / self.half_arc, jnp.abs(uv[1]) / self.half_length) - 1.0


def cylinder(radius, half_arc, half_length) -> Cylinder:
    """Cylinder patch (axis along y) for tests: developable, Chebyshev net = square lattice."""
    return Cylinder(radius, half_arc, half_length)


class HeightSurface(AbstractSurface):
    """``z = height(x, y)`` over ``{boundary(x, y) <= 0}``; user callables (JAX-traceable)."""

    height_fn: Callable = eqx.field(static=True)
    boundary_fn: Callable = eqx.field(static=True)
    apex_uv: tuple = eqx.field(static=True)

    def __init__(self, height, boundary, apex=(0.0, 0.0)):
        for name, fn in (("height", height), ("boundary", boundary)):
            if not callable(fn):
                raise ValueError(f"{name} must be a callable of (x, y), got {fn!r}")
        V.finite("apex", apex)
        self.height_fn, self.boundary_fn = height, boundary
        self.apex_uv = tuple(float(c) for c in apex)

    def point(self, uv):
        return jnp.stack([uv[0], uv[1], self.height_fn(uv[0], uv[1])])

    def level(self, uv):
        return self.boundary_fn(uv[0], uv[1])

    @property
    def apex(self):
        return self.apex_uv


class ParametricSurface(AbstractSurface):
    """``X = point(u, v)`` (a (3,) array) over ``{boundary(u, v) <= 0}``; generators are the
    parameter lines through ``apex`` along ``generators`` (two parameter directions)."""

    point_fn: Callable = eqx.field(static=True)
    boundary_fn: Callable = eqx.field(static=True)
    apex_uv: tuple = eqx.field(static=True)
    dirs: tuple = eqx.field(static=True)

    def __init__(self, point, boundary, apex=(0.0, 0.0), generators=((1.0, 0.0), (0.0, 1.0))):
        for name, fn in (("point", point), ("boundary", boundary)):
            if not callable(fn):
                raise ValueError(f"{name} must be a callable of (u, v), got {fn!r}")
        V.finite("apex", apex)
        V.finite("generators", generators)
        g = np.asarray(generators, float)
        if g.shape != (2, 2) or abs(np.linalg.det(g)) < 1e-12:
            raise ValueError(f"generators must be two independent parameter directions, got {g.tolist()}")
        self.point_fn, self.boundary_fn = point, boundary
        self.apex_uv = tuple(float(c) for c in apex)
        self.dirs = tuple(tuple(float(c) for c in d / np.linalg.norm(d)) for d in g)

    def point(self, uv):
        return jnp.asarray(self.point_fn(uv[0], uv[1]))

    def level(self, uv):
        return self.boundary_fn(uv[0], uv[1])

    @property
    def apex(self):
        return self.apex_uv

    @property
    def generators(self):
        return self.dirs


@eqx.filter_jit
def points(surface: AbstractSurface, uv):
    """``X`` (n, 3) at the parameter points ``uv`` (n, 2) (jitted, vectorised)."""
    return jax.vmap(surface.point)(uv)


@eqx.filter_jit
def levels(surface: AbstractSurface, uv):
    """Boundary level (n,) at ``uv`` (n, 2) (jitted, vectorised)."""
    return jax.vmap(surface.level)(uv)


@eqx.filter_jit
def tangents(surface: AbstractSurface, uv):
    """``(X, dX/duv)``: (n, 3) and (n, 3, 2) at ``uv`` (n, 2) (jitted, vectorised)."""
    return jax.vmap(surface.point)(uv), jax.vmap(jax.jacfwd(surface.point))(uv)


def gaussian_curvature(surface: AbstractSurface, uv):
    """Gauss curvature ``K`` (1/m^2) at the parameter point ``uv`` (do Carmo, section 3.3)."""
    J = jax.jacfwd(surface.point)(uv)  # (3, 2)
    H = jax.jacfwd(jax.jacfwd(surface.point))(uv)  # (3, 2, 2)
    Xu, Xv = J[:, 0], J[:, 1]
    n = jnp.cross(Xu, Xv)
    n = n / jnp.linalg.norm(n)
    E, F, G = Xu @ Xu, Xu @ Xv, Xv @ Xv
    L, M, N = H[:, 0, 0] @ n, H[:, 0, 1] @ n, H[:, 1, 1] @ n
    return (L * N - M * M) / (E * G - F * F)


def area_element(surface: AbstractSurface, uv):
    """``|X_u x X_v|`` (m^2 per unit parameter area) at ``uv``."""
    J = jax.jacfwd(surface.point)(uv)
    return jnp.linalg.norm(jnp.cross(J[:, 0], J[:, 1]))
