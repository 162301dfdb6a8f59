"""A smooth surface fitted to scattered samples of a user's surface (mesh vertices or a height
grid), for the compass method (``docs/theory/gridshells.md#target-surfaces-from-files``).

The file's surface must be a height field (single valued over its footprint; the loaders check
it), but it is not fitted as ``z = f(x, y)``: a dome's rim is often vertical (a hemisphere), where
``f`` has an infinite slope and ends, while the compass method needs the surface a little beyond
the rim (one ring of nodes outside it). It is fitted as seen from the ``centre`` of its base (the
rim's area centroid at the rim's lowest height): ``X(u, v) = centre + rho(u, v) d(u, v)``, ``d`` the
unit direction with stereographic parameters ``(u, v) = (d_x, d_y) / (1 + d_z)`` (smooth on every
direction but straight down). For a sphere about the centre ``rho`` is constant, so a hemisphere
mesh is fitted to rounding; a vertical rim is an ordinary point; and beyond the rim the surface
continues smoothly. The parameter lines through ``(0, 0)`` are the sections by vertical planes
through the centre (those of the built-in caps). The centre sits below the rim's area centroid at
the centre of the sphere through the rim and the top (:func:`_viewpoint`): a spherical cap is then
fitted to rounding too, and a shallow surface is seen along nearly vertical rays.

``rho`` is a uniform bicubic B-spline (C2, so the compass Newton solves, the Gauss curvature and
the closest-point projections have the derivatives they need; evaluation touches 16
coefficients), fitted by penalised least squares, a P-spline (Eilers and Marx, Statistical
Science 11, 89, 1996):

    min_c  sum_i (rho(u_i, v_i) - rho_i)^2 + lam (|D_u c|^2 + |D_v c|^2),

``D_u``, ``D_v`` the second differences of the coefficient grid, and
``lam = smoothing * trace(A^T A) / trace(D^T D)`` (``smoothing`` is dimensionless; the default
``1e-6`` is close to interpolation and still damps noise between samples). The coefficient grid
covers the rim's parameter box padded by ``pad`` (a fraction of its size, default 0.15), where
the penalty continues ``rho`` linearly. ``knots`` intervals span the larger side of the padded
box (default 32: a coarser grid smooths more; the fit's cost grows like ``knots^2`` unknowns,
milliseconds). The fit error is reported at the samples: RMS and max ``|rho_fit - rho_i|`` (m,
along the rays from the centre, which is the distance to the sample to first order).

The footprint's level function (negative inside) is the signed distance to the rim's polygon in
the parameter plane, its sign by the even-odd rule: it is only evaluated for its sign and its
zero (the boundary attachments are located by bisection on it), so its kinks do not matter. The
rim polygon is the mesh's boundary, so the attachments lie on its straight edges (a 96-gon
circle deviates from the circle by ``R (1 - cos(pi / 96)) = 5e-4 R``).
"""

from __future__ import annotations

import math

import dataclasses

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from jaxdeploy.rods.gridshell.nets._surfaces import AbstractSurface

__all__ = ["FittedHeightSurface", "fit_height_surface", "polygon_level", "principal_axes"]


def _basis(t):
    """The four uniform cubic B-spline weights at the local coordinate ``t`` in [0, 1)."""
    t2, t3 = t * t, t * t * t
    return jnp.stack([(1 - t) ** 3, 3 * t3 - 6 * t2 + 4, -3 * t3 + 3 * t2 + 3 * t + 1, t3]) / 6.0


def _basis_np(t):
    t2, t3 = t * t, t * t * t
    return np.stack([(1 - t) ** 3, 3 * t3 - 6 * t2 + 4, -3 * t3 + 3 * t2 + 3 * t + 1, t3], axis=-1) / 6.0


def polygon_level(polygon, p):
    """Signed distance (m) of the point ``p`` (2,) to the closed polygon ``polygon`` (n, 2)
    (first vertex not repeated): negative inside (even-odd rule), positive outside."""
    a = polygon
    b = jnp.roll(polygon, -1, axis=0)
    ab = b - a
    t = jnp.clip(jnp.sum((p - a) * ab, axis=1) / jnp.sum(ab * ab, axis=1), 0.0, 1.0)
    d = jnp.min(jnp.sqrt(jnp.sum((a + t[:, None] * ab - p) ** 2, axis=1) + 1e-300))
    crosses = ((a[:, 1] > p[1]) != (b[:, 1] > p[1])) & (
        p[0] < a[:, 0] + (p[1] - a[:, 1]) * ab[:, 0] / jnp.where(ab[:, 1] == 0, 1.0, ab[:, 1]))
    inside = jnp.sum(crosses) % 2 == 1
    return jnp.where(inside, -d, d)


def stereographic(d):
    """Parameters ``(u, v) = (d_x, d_y) / (1 + d_z)`` (n, 2) of unit directions ``d`` (n, 3): the
    stereographic map of the unit sphere from its bottom pole (smooth for ``d_z > -1``)."""
    d = np.asarray(d, float)
    return d[:, :2] / (1.0 + d[:, 2:3])


def _direction(uv):
    r2 = uv[0] * uv[0] + uv[1] * uv[1]
    return jnp.stack([2 * uv[0], 2 * uv[1], 1 - r2]) / (1 + r2)


class FittedHeightSurface(AbstractSurface):
    """``X(u, v) = centre + rho(u, v) d(u, v)``: the surface seen from ``centre``, ``d`` the unit
    direction of stereographic parameters ``(u, v)`` (:func:`stereographic`), ``rho`` a bicubic
    P-spline (module docstring), over the footprint ``polygon`` (the rim's parameters).

    ``coef`` (nu + 3, nv + 3): B-spline coefficients of ``rho`` (m); ``origin`` (2,) and
    ``spacing``: the knot grid in the parameter plane; ``centre`` (3,) (m); ``polygon`` (n, 2):
    the rim in parameters; ``rim`` (n, 3): the rim (m); ``apex_uv``, ``dirs``: the compass net's
    apex and generator directions (parameters); ``fit_rms``, ``fit_max``: the fit error at the
    samples (m, along the rays from the centre); ``sample_spacing``: median sample edge length
    in the plane (m)."""

    coef: jnp.ndarray
    origin: jnp.ndarray
    spacing: jnp.ndarray
    centre: jnp.ndarray
    polygon: jnp.ndarray
    rim: np.ndarray
    # static fields: a new apex or generators recompiles the compass net (they fix its lattice)
    apex_uv: tuple = eqx.field(static=True)
    dirs: tuple = eqx.field(static=True)
    fit_rms: float = eqx.field(static=True)
    fit_max: float = eqx.field(static=True)
    sample_spacing: float = eqx.field(static=True)

    def radius(self, uv):
        """``rho(u, v)`` (m), the bicubic B-spline."""
        s = (uv - self.origin) / self.spacing
        n = jnp.asarray(self.coef.shape, s.dtype) - 3
        cell = jnp.clip(jnp.floor(s), 0, n - 1)
        t = s - cell
        i, j = cell.astype(jnp.int32)
        c = jax.lax.dynamic_slice(self.coef, (i, j), (4, 4))
        return _basis(t[0]) @ c @ _basis(t[1])

    def point(self, uv):
        return self.centre + self.radius(uv) * _direction(uv)

    def level(self, uv):
        return polygon_level(self.polygon, uv)

    @property
    def apex(self):
        return self.apex_uv

    @property
    def generators(self):
        return self.dirs

    def reframed(self, apex=None, generators=None) -> "FittedHeightSurface":
        """The same surface with another apex and/or generators, both given in the plane: ``apex``
        (x, y) in m (a point of the footprint), ``generators`` two plane directions; the parameter
        directions are those whose tangents at the apex project onto them. Checked: apex inside
        the footprint, directions at least 5 degrees apart."""
        ap = self.apex_uv if apex is None else _apex_parameters(self, apex)
        if generators is None and apex is None:
            return self
        g = self.plane_generators() if generators is None else _check_generators(generators)
        J = np.asarray(_xy_jacobian(self, jnp.asarray(ap)))
        dirs = [np.linalg.solve(J, np.asarray(d)) for d in g]
        dirs = tuple(tuple(float(c) for c in d / np.linalg.norm(d)) for d in dirs)
        return dataclasses.replace(self, apex_uv=tuple(float(c) for c in ap), dirs=dirs)

    def plane_generators(self):
        """The generators' tangent directions at the apex, projected on the plane (unit)."""
        J = np.asarray(_xy_jacobian(self, jnp.asarray(self.apex_uv)))
        out = [J @ np.asarray(d) for d in self.dirs]
        return tuple(tuple(float(c) for c in d / np.linalg.norm(d)) for d in out)

    @property
    def apex_point(self):
        """The apex (m)."""
        return np.asarray(self.point(jnp.asarray(self.apex_uv)))


@eqx.filter_jit
def _xy_jacobian(surface, uv):
    return jax.jacfwd(lambda p: surface.point(p)[:2])(uv)


@eqx.filter_jit
def _height_derivatives(surface, uv):
    z = lambda p: surface.point(p)[2]  # noqa: E731
    return jax.grad(z)(uv), jax.hessian(z)(uv)


@eqx.filter_jit
def _xy_residual_step(surface, uv, target):
    J = jax.jacfwd(lambda p: surface.point(p)[:2])(uv)
    return uv - jnp.linalg.solve(J, surface.point(uv)[:2] - target)


def _apex_parameters(surface, apex):
    """Parameters of the surface point above the plane point ``apex`` (x, y) (Newton)."""
    a = np.asarray(apex, float)
    if a.shape != (2,) or not np.all(np.isfinite(a)):
        raise ValueError(f"apex must be a finite point [x, y] in m, got {np.asarray(apex).tolist()}")
    c = np.asarray(surface.centre)
    uv = jnp.asarray(stereographic(np.array([[a[0] - c[0], a[1] - c[1], 1.0]]) /
                                   np.linalg.norm([a[0] - c[0], a[1] - c[1], 1.0]))[0])
    for _ in range(50):
        uv = _xy_residual_step(surface, uv, jnp.asarray(a))
    off = float(np.linalg.norm(np.asarray(surface.point(uv))[:2] - a))
    if not (off < 1e-9 * (1 + np.abs(a).max()) and float(surface.level(uv)) < 0):
        raise ValueError(f"apex must be a point [x, y] (m) inside the surface's footprint, got {a.tolist()}")
    return tuple(float(x) for x in uv)


def _check_generators(generators):
    g = np.asarray(generators, float)
    if g.shape != (2, 2) or not np.all(np.isfinite(g)):
        raise ValueError(f"generators must be two plane directions [[dx, dy], [dx, dy]], got {np.asarray(generators).tolist()}")
    n = np.linalg.norm(g, axis=1)
    if np.any(n == 0) or abs(np.linalg.det(g / n[:, None])) < math.sin(math.radians(5.0)):
        raise ValueError(f"generators must be two directions at least 5 degrees apart, got {g.tolist()}")
    return tuple(tuple(float(c) for c in d / np.linalg.norm(d)) for d in g)


def principal_axes(polygon):
    """The footprint polygon's principal axes (two unit vectors, major first) from its area second
    moments about its centroid, or ``((1, 0), (0, 1))`` when the moments are equal to 1e-3
    (a round or square footprint has no preferred axes: the coordinate axes are kept)."""
    P = np.asarray(polygon, float)
    x, y = P[:, 0], P[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cr = x * yn - xn * y
    A = 0.5 * cr.sum()
    cx = ((x + xn) * cr).sum() / (6 * A)
    cy = ((y + yn) * cr).sum() / (6 * A)
    x, y, xn, yn = x - cx, y - cy, xn - cx, yn - cy
    Ixx = ((y * y + y * yn + yn * yn) * cr).sum() / 12
    Iyy = ((x * x + x * xn + xn * xn) * cr).sum() / 12
    Ixy = ((x * yn + 2 * x * y + 2 * xn * yn + xn * y) * cr).sum() / 24
    M = np.array([[Iyy, Ixy], [Ixy, Ixx]]) / A  # second moments of x and y
    w, v = np.linalg.eigh(M)
    if abs(w[1] - w[0]) <= 1e-3 * abs(w[1]):
        return ((1.0, 0.0), (0.0, 1.0))
    major, minor = v[:, 1], v[:, 0]
    if major[np.argmax(np.abs(major))] < 0:
        major = -major
    minor = np.array([-major[1], major[0]])
    return (tuple(float(c) for c in major), tuple(float(c) for c in minor))


def _design(xy, origin, h, n):
    """Sparse design matrix (m, (nx+3)(ny+3)) of the bicubic B-spline at ``xy``."""
    from scipy import sparse

    s = (xy - origin) / h
    cell = np.clip(np.floor(s), 0, n - 1).astype(int)
    t = s - cell
    bx, by = _basis_np(t[:, 0]), _basis_np(t[:, 1])
    ny3 = n[1] + 3
    rows, cols, vals = [], [], []
    m = np.arange(len(xy))
    for a in range(4):
        for b in range(4):
            rows.append(m)
            cols.append((cell[:, 0] + a) * ny3 + cell[:, 1] + b)
            vals.append(bx[:, a] * by[:, b])
    return sparse.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                             shape=(len(xy), (n[0] + 3) * ny3))


def _second_differences(n):
    from scipy import sparse

    def d2(k):
        return sparse.diags([1.0, -2.0, 1.0], [0, 1, 2], shape=(k - 2, k))

    Ix, Iy = sparse.identity(n[0] + 3), sparse.identity(n[1] + 3)
    return sparse.vstack([sparse.kron(d2(n[0] + 3), Iy), sparse.kron(Ix, d2(n[1] + 3))]).tocsr()


def fit_height_surface(samples, rim, *, knots: int = 32, smoothing: float = 1e-6, pad: float = 0.15,
                       apex=None, generators=None, sample_spacing: float | None = None,
                       faces=None) -> FittedHeightSurface:
    """Fit :class:`FittedHeightSurface` to ``samples`` (m, 3) (m) with the boundary ``rim`` (n, 3)
    (m, in order around the footprint; module docstring for the fit and its knobs).

    ``apex``: the compass net's apex as a plane point (x, y) in m (default: the highest point of
    the fitted surface, from the highest sample by Newton); ``generators``: two plane directions
    (default: the footprint's principal axes, :func:`principal_axes`); ``faces`` (t, 3): the
    samples' triangles, if any: then each must keep its orientation seen from the centre (else a
    ray from the centre meets the surface twice and ``rho`` is not single valued)."""
    from scipy.sparse.linalg import spsolve

    X = np.asarray(samples, float)
    if X.ndim != 2 or X.shape[1] != 3 or len(X) < 16:
        raise ValueError(f"samples must be at least 16 points (x, y, z), got shape {X.shape}")
    if not np.all(np.isfinite(X)):
        raise ValueError("samples must be finite")
    if isinstance(knots, bool) or not isinstance(knots, (int, np.integer)) or knots < 4:
        raise ValueError(f"knots must be an integer >= 4, got {knots!r}")
    if not (isinstance(smoothing, (int, float)) and math.isfinite(smoothing) and smoothing > 0):
        raise ValueError(f"smoothing must be a number > 0, got {smoothing!r}")
    if not (isinstance(pad, (int, float)) and 0.05 <= pad <= 1.0):
        raise ValueError(f"pad must be a number in [0.05, 1], got {pad!r}")
    rim = np.asarray(rim, float)
    centre = _viewpoint(rim, X)
    w = X - centre
    rho = np.linalg.norm(w, axis=1)
    if np.any(rho <= 1e-9 * np.ptp(X, axis=0).max()):
        raise ValueError("samples are degenerate: a sample sits at the centre of the rim's base")
    d = w / rho[:, None]
    if np.any(d[:, 2] <= -1 + 1e-6):
        raise ValueError("samples are not seen from the rim's base centre: a sample lies straight below it")
    UV = stereographic(d)
    if faces is not None:
        T = UV[np.asarray(faces, int)]
        sa = (T[:, 1, 0] - T[:, 0, 0]) * (T[:, 2, 1] - T[:, 0, 1]) - (T[:, 2, 0] - T[:, 0, 0]) * (T[:, 1, 1] - T[:, 0, 1])
        sa = sa * np.sign(sa.sum())
        if np.any(sa < -1e-9 * np.abs(sa).sum()):
            raise ValueError(f"samples are not seen once from the centre {np.round(centre, 6).tolist()} m below the "
                             "rim: the surface folds as seen from there (an overhang towards its base); it cannot be "
                             "fitted as a radial surface")
    wr = rim - centre
    poly = stereographic(wr / np.linalg.norm(wr, axis=1, keepdims=True))
    lo, hi = poly.min(axis=0), poly.max(axis=0)
    size = (hi - lo).max()
    lo, hi = lo - pad * size, hi + pad * size
    h = float((hi - lo).max() / knots)
    n = np.maximum(np.ceil((hi - lo) / h).astype(int), 4)
    A = _design(UV, lo, h, n)
    D = _second_differences(n)
    AtA, DtD = (A.T @ A).tocsc(), (D.T @ D).tocsc()
    lam = smoothing * AtA.diagonal().sum() / DtD.diagonal().sum()
    c = spsolve((AtA + lam * DtD).tocsc(), A.T @ rho)
    if not np.all(np.isfinite(c)):
        raise ValueError("samples do not determine a surface (the least-squares fit is singular): they are degenerate")
    res = A @ c - rho
    surf = FittedHeightSurface(
        coef=jnp.asarray(c.reshape(n[0] + 3, n[1] + 3)), origin=jnp.asarray(lo), spacing=jnp.asarray(h),
        centre=jnp.asarray(centre), polygon=jnp.asarray(poly), rim=rim, apex_uv=(0.0, 0.0),
        dirs=((1.0, 0.0), (0.0, 1.0)), fit_rms=float(np.sqrt(np.mean(res**2))), fit_max=float(np.max(np.abs(res))),
        sample_spacing=float(h if sample_spacing is None else sample_spacing),
    )
    inside = np.asarray(jax.vmap(lambda p: polygon_level(surf.polygon, p))(jnp.asarray(UV))) < 0
    if not inside.any():
        raise ValueError("samples are degenerate: none lies inside the rim")
    if apex is None:
        surf = dataclasses.replace(surf, apex_uv=_highest_point(surf, UV, X, inside))
        return surf.reframed(None, principal_axes(rim[:, :2]) if generators is None else generators)
    return surf.reframed(apex, principal_axes(rim[:, :2]) if generators is None else generators)


def _viewpoint(rim, X):
    """The centre the surface is seen from: below the rim's area centroid, at the centre of the
    sphere through the rim's mean circle (radius ``a``: RMS distance of the rim from the centroid)
    and the highest sample (height ``H`` above the rim's lowest point), depth
    ``(a^2 - H^2) / (2 H)`` below the rim (zero for a hemisphere), clipped to ``[-H / 2, 10 a]``."""
    cx, cy = _centroid(rim[:, :2])
    a = float(np.sqrt(np.mean((rim[:, 0] - cx) ** 2 + (rim[:, 1] - cy) ** 2)))
    base = float(rim[:, 2].min())
    H = float(X[:, 2].max()) - base
    if not H > 0:
        raise ValueError("samples are degenerate: no sample lies above the rim's lowest point")
    depth = min(max((a * a - H * H) / (2 * H), -0.5 * H), 10 * a)
    return np.array([cx, cy, base - depth])


def _centroid(P):
    x, y = P[:, 0], P[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cr = x * yn - xn * y
    A = 0.5 * cr.sum()
    if abs(A) <= 1e-300:
        raise ValueError("the rim encloses no area: the surface is degenerate")
    return ((x + xn) * cr).sum() / (6 * A), ((y + yn) * cr).sum() / (6 * A)


def _highest_point(surf, UV, X, inside):
    """Parameters of the highest point: the highest sample inside the rim, refined by Newton on
    the height's gradient (kept when it converges nearby to a maximum inside the footprint)."""
    k = int(np.argmax(np.where(inside, X[:, 2], -np.inf)))
    p = jnp.asarray(UV[k])
    q = p
    for _ in range(30):
        g, H = _height_derivatives(surf, q)
        if not bool(jnp.all(jnp.linalg.eigvalsh(H) < 0)):
            return tuple(float(c) for c in UV[k])
        q = q - jnp.linalg.solve(H, g)
    g, _ = _height_derivatives(surf, q)
    if (float(jnp.linalg.norm(q - p)) < 4 * float(surf.spacing) and float(surf.level(q)) < 0
            and float(jnp.linalg.norm(g)) < 1e-9 * (1 + float(jnp.abs(surf.coef).max()))):
        return tuple(float(c) for c in q)
    return tuple(float(c) for c in UV[k])
