"""Composable, weighted design objectives and the outline distances they are built on.

Every term is an ``equinox.Module`` called as ``term(values, outputs) -> scalar`` where
``values`` is the physical design (``{key: x}``, see :mod:`jaxdeploy.design.params`) and
``outputs`` is whatever the evaluator computed (a dict: ``"outline"`` (M, 2) points in m,
``"points"`` ``{name: (2,)}``, ``"amplitude"`` (m), ``"drop"`` ...). An :class:`Objective` is
a weighted sum ``J = sum_i w_i J_i`` and also returns each ``J_i`` for the history.

Outline distances (no hand-made correspondences). For a point ``p`` and a polyline ``C`` with
segments ``[c_j, c_{j+1}]``, the squared distance to segment ``j`` is

    d_j(p)^2 = |p - c_j - t (c_{j+1} - c_j)|^2,   t = clip(((p - c_j).(c_{j+1} - c_j)) / |c_{j+1} - c_j|^2, 0, 1),

and the smoothed squared distance to the curve is the soft minimum

    D_tau(p, C)^2 = -tau log sum_j exp(-d_j^2 / tau)   (tau = smoothing^2, m^2),

which tends to ``min_j d_j^2`` as ``tau -> 0`` from below (``D^2 >= min d^2 - tau log n``).
The *curve-to-curve* objective is the symmetric mean
``(mean_i D(a_i, B)^2 + mean_k D(b_k, A)^2) / 2`` (m^2); the *Chamfer* objective is the same
with point sets instead of polylines (``d_j`` = distance to the point ``c_j``). The reported
metric :func:`rms_outline_distance` uses the hard minimum (``tau = 0``).

The *arc-length distance* (:func:`arclength_distance`, the default of :class:`OutlineTerm`) is
a true distance between curves: the hard minimum (``tau = 0``) and, instead of a mean over
vertices, a trapezoidal integral along each curve's arc length,

    D(A, B) = (int_A d(a, B)^2 ds_A / |A| + int_B d(b, A)^2 ds_B / |B|) / 2   (m^2),

with ``d(p, C)`` the distance from ``p`` to the nearest point of polyline ``C``. It is ``>= 0``
and ``0`` only when each curve's vertices lie on the other, and it does not depend on how
densely a curve is sampled (vertices inserted on a polyline's segments change neither the
polyline nor, to quadrature accuracy, the integrals; zero-length segments, such as the joint
points repeated between elements of an outline, get zero weight). ``d^2`` to a polyline is
continuously differentiable away from the polyline's medial axis (the nearest point is
unique), which holds near a match, so no smoothing is needed; the old soft minimum with
``tau > 0`` under-estimates ``min d^2`` by up to ``tau ln K`` (``K`` segments) and can make a
perfect match read below zero (``-tau ln 2`` at a shared vertex): that is why the default is
``smoothing = 0``.
"""

from __future__ import annotations

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

__all__ = [
    "check_target", "softmin", "point_set_sq_distances", "polyline_sq_distances", "chamfer", "curve_distance",
    "rms_outline_distance", "outline_span", "resample_polyline", "arclength_weights", "arclength_distance",
    "Term", "OutlineTerm", "PointTargets", "TargetValue", "OutputValue", "Margin", "RangePenalty", "Smoothness", "Objective",
]


def check_target(target, name: str = "target", *, min_points: int = 2) -> np.ndarray:
    """Validate a planar target (K, 2) eagerly: finite, at least ``min_points``, not degenerate.

    Raises ``ValueError`` for an empty target, a wrong shape, non-finite entries, or points that
    all coincide (zero extent: no outline to match).
    """
    try:
        raw = np.asarray(target)
        if raw.size and raw.dtype.kind not in "iuf":  # "1.5" and true are not coordinates
            raise TypeError(f"dtype {raw.dtype}")
        arr = np.asarray(raw, dtype=float)
    except (TypeError, ValueError) as err:
        raise ValueError(f"{name} must be an array of planar points (K, 2), got {target!r}") from err
    if arr.size == 0:
        raise ValueError(f"{name} must hold at least {min_points} points, got an empty array")
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ValueError(f"{name} must have shape (K, 2), got {arr.shape}")
    if arr.shape[0] < min_points:
        raise ValueError(f"{name} must hold at least {min_points} points, got {arr.shape[0]}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got non-finite entries at rows {np.where(~np.isfinite(arr).all(1))[0].tolist()}")
    extent = np.max(np.ptp(arr, axis=0))
    if not extent > 0:
        raise ValueError(f"{name} is degenerate: all {arr.shape[0]} points coincide at {arr[0].tolist()}")
    return arr


def softmin(x, tau, axis=-1):
    """``-tau log sum exp(-x / tau)`` along ``axis`` (``tau = 0``: the hard minimum)."""
    if isinstance(tau, (int, float)) and tau == 0:
        return jnp.min(x, axis=axis)
    return -tau * jax.nn.logsumexp(-x / tau, axis=axis)


def point_set_sq_distances(points, target):
    """Squared distances (M, K) from each point (M, 2) to each target point (K, 2)."""
    d = points[:, None, :] - target[None, :, :]
    return jnp.sum(d**2, axis=-1)


def polyline_sq_distances(points, polyline):
    """Squared distances (M, K-1) from each point (M, 2) to each segment of ``polyline`` (K, 2).

    Degenerate (zero-length) segments are handled (distance to their end point), NaN-free."""
    a = polyline[:-1]
    e = polyline[1:] - a
    ee = jnp.sum(e**2, axis=-1)
    rel = points[:, None, :] - a[None, :, :]
    t = jnp.sum(rel * e[None], axis=-1) / jnp.where(ee > 0, ee, 1.0)[None]
    t = jnp.clip(t, 0.0, 1.0)
    d = rel - t[..., None] * e[None]
    return jnp.sum(d**2, axis=-1)


def _sym(da, db, tau):
    return 0.5 * (jnp.mean(softmin(da, tau)) + jnp.mean(softmin(db, tau)))


def chamfer(a, b, smoothing=0.0):
    """Symmetric smoothed Chamfer distance (m^2) between point sets ``a`` (M, 2), ``b`` (K, 2).

    ``smoothing`` (m): soft-min width, ``tau = smoothing^2``; 0 gives the classical Chamfer."""
    d = point_set_sq_distances(a, b)
    return _sym(d, d.T, smoothing**2)


def curve_distance(a, b, smoothing=0.0):
    """Symmetric smoothed curve-to-curve distance (m^2) between polylines ``a`` and ``b``.

    Each vertex of one polyline is measured to the *segments* of the other, so sampling
    density does not bias the match (unlike point-set Chamfer)."""
    tau = smoothing**2
    return _sym(polyline_sq_distances(a, b), polyline_sq_distances(b, a), tau)


def arclength_weights(polyline):
    """Trapezoidal arc-length weights (K,) of a polyline's vertices, summing to 1 (traceable).

    ``w_k = (l_{k-1} + l_k) / (2 sum l)`` with ``l_k`` the segment lengths; NaN-free gradients
    for zero-length segments (repeated points)."""
    e = jnp.diff(polyline, axis=0)
    s2 = jnp.sum(e**2, axis=-1)
    pos = s2 > 0
    seg = jnp.where(pos, jnp.sqrt(jnp.where(pos, s2, 1.0)), 0.0)
    zero = jnp.zeros((1,), seg.dtype)
    w = jnp.concatenate([seg, zero]) + jnp.concatenate([zero, seg])
    return w / jnp.maximum(2.0 * jnp.sum(seg), jnp.finfo(seg.dtype).tiny)


def arclength_distance(a, b, smoothing=0.0, b_weights=None):
    """Arc-length-weighted symmetric curve distance (m^2) between polylines ``a`` and ``b``
    (module docstring): ``>= 0``, ``0`` only on a match, independent of sampling density.

    ``smoothing`` (m) > 0 replaces the hard minimum by the soft minimum (then a lower bound,
    off by at most ``smoothing^2 ln K``); ``b_weights``: precomputed weights of ``b``."""
    tau = smoothing**2
    wa = arclength_weights(a)
    wb = arclength_weights(b) if b_weights is None else b_weights
    da = softmin(polyline_sq_distances(a, b), tau)
    db = softmin(polyline_sq_distances(b, a), tau)
    return 0.5 * (jnp.sum(wa * da) + jnp.sum(wb * db))


def rms_outline_distance(a, b):
    """RMS (m) of the hard point-to-curve distances, symmetric:
    ``sqrt((sum_i d(a_i, B)^2 + sum_k d(b_k, A)^2) / (M + K))``. Zero iff the polylines' vertices
    lie on each other."""
    da = jnp.min(polyline_sq_distances(a, b), axis=1)
    db = jnp.min(polyline_sq_distances(b, a), axis=1)
    return jnp.sqrt((jnp.sum(da) + jnp.sum(db)) / (da.size + db.size))


def outline_span(target) -> float:
    """Span (m) of an outline: the largest side of its bounding box (the wing's x extent)."""
    arr = check_target(target)
    return float(np.max(np.ptp(arr, axis=0)))


def resample_polyline(polyline, n: int) -> np.ndarray:
    """``n`` points equally spaced in arc length along ``polyline`` (K, 2), ends included."""
    arr = check_target(polyline, "polyline")
    if not (isinstance(n, (int, np.integer)) and n >= 2):
        raise ValueError(f"n must be an integer >= 2, got {n!r}")
    seg = np.linalg.norm(np.diff(arr, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    t = np.linspace(0.0, s[-1], n)
    return np.stack([np.interp(t, s, arr[:, 0]), np.interp(t, s, arr[:, 1])], axis=1)


# -- terms ---------------------------------------------------------------------------------
class Term(eqx.Module):
    """Base class: ``term(values, outputs) -> scalar`` (dimensionless, or documented units)."""

    def __call__(self, values, outputs):  # pragma: no cover - abstract
        raise NotImplementedError


#: Outline distance modes of :class:`OutlineTerm`.
OUTLINE_MODES = ("distance", "curve", "chamfer")


class OutlineTerm(Term):
    """Outline match ``D / span^2`` between ``outputs[key]`` (M, 2) and a target polyline (K, 2).

    ``mode``: ``"distance"`` (default: :func:`arclength_distance`, a true distance, >= 0 and
    independent of the sampling density of either curve), ``"curve"`` (vertex means,
    :func:`curve_distance`) or ``"chamfer"`` (point sets). ``smoothing``: soft-min width as a
    fraction of the span (default 0: the hard minimum; ``s > 0`` biases the term low by up to
    ``s^2 ln K``, e.g. ``-s^2 ln 2`` at a perfect match). Dividing by ``span^2`` makes the
    term the mean squared outline distance in units of the span.
    """

    target: jax.Array
    span: float = eqx.field(static=True)
    key: str = eqx.field(static=True, default="outline")
    mode: str = eqx.field(static=True, default="distance")
    smoothing: float = eqx.field(static=True, default=0.0)

    def __init__(self, target, key="outline", mode="distance", smoothing=0.0):
        arr = check_target(target)
        if mode not in OUTLINE_MODES:
            raise ValueError(f"mode must be one of {OUTLINE_MODES}, got {mode!r}")
        if not (float(smoothing) >= 0):
            raise ValueError(f"smoothing must be >= 0, got {smoothing!r}")
        self.target = jnp.asarray(arr)
        self.span = outline_span(arr)
        self.key = key
        self.mode = mode
        self.smoothing = float(smoothing)

    def __call__(self, values, outputs):
        pts = outputs[self.key]
        s = self.smoothing * self.span
        fn = {"distance": arclength_distance, "curve": curve_distance, "chamfer": chamfer}[self.mode]
        return fn(pts, self.target, s) / self.span**2

    def rms(self, points):
        """Hard RMS outline distance over the span (dimensionless)."""
        return rms_outline_distance(points, self.target) / self.span


class PointTargets(Term):
    """``sum_n |x_n - x_n*|^2 / scale^2`` over named points ``outputs["points"][name]`` (m)."""

    targets: dict
    scale: float = eqx.field(static=True, default=1.0)

    def __init__(self, targets, scale=1.0):
        if not targets:
            raise ValueError("point targets must name at least one point, got none")
        out = {}
        for name, t in targets.items():
            arr = np.asarray(t, float)
            if arr.shape != (2,) or not np.all(np.isfinite(arr)):
                raise ValueError(f"point target {name!r} must be a finite pair (x, y), got {np.asarray(t).tolist()}")
            out[name] = jnp.asarray(arr)
        if not (float(scale) > 0):
            raise ValueError(f"scale must be > 0, got {scale!r}")
        self.targets = out
        self.scale = float(scale)

    def __call__(self, values, outputs):
        pts = outputs["points"]
        return sum(jnp.sum((pts[n] - t) ** 2) for n, t in self.targets.items()) / self.scale**2


class TargetValue(Term):
    """``((outputs[key] - target) / scale)^2`` summed over entries (amplitude, drop, ...)."""

    target: jax.Array
    key: str = eqx.field(static=True)
    scale: float = eqx.field(static=True, default=1.0)

    def __init__(self, key, target, scale=1.0):
        arr = np.asarray(target, float)
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"target for {key!r} must be finite, got {arr.tolist()}")
        if not (float(scale) > 0):
            raise ValueError(f"scale must be > 0, got {scale!r}")
        self.key = key
        self.target = jnp.asarray(arr)
        self.scale = float(scale)

    def __call__(self, values, outputs):
        return jnp.sum(((outputs[self.key] - self.target) / self.scale) ** 2)


class OutputValue(Term):
    """``sum(outputs[key]) / scale``: an output that is itself the quantity to minimise (e.g. a
    mean squared distance, m^2, over ``scale`` in m^2)."""

    key: str = eqx.field(static=True)
    scale: float = eqx.field(static=True, default=1.0)

    def __check_init__(self):
        if not (isinstance(self.scale, (int, float)) and math.isfinite(self.scale) and self.scale > 0):
            raise ValueError(f"scale must be a finite number > 0, got {self.scale!r}")

    def __call__(self, values, outputs):
        return jnp.sum(outputs[self.key]) / self.scale


class Margin(Term):
    """One-sided margin: zero when ``outputs[key] <= level - margin`` (``side="below"``).

    Penalty ``sum softplus((x - (level - margin)) / width)^2 * width^2 / scale^2`` -- a
    smooth squared hinge (``width -> 0``: ``relu(x - level + margin)^2 / scale^2``). With
    ``side="above"`` it asks ``x >= level + margin``. Used for the synchronised-deployment
    margin: the pressure drop must stay below the supply's fluctuation level.
    """

    key: str = eqx.field(static=True)
    level: float = eqx.field(static=True)
    margin: float = eqx.field(static=True, default=0.0)
    side: str = eqx.field(static=True, default="below")
    width: float = eqx.field(static=True, default=1e-3)
    scale: float = eqx.field(static=True, default=1.0)

    def __check_init__(self):
        if self.side not in ("below", "above"):
            raise ValueError(f"side must be 'below' or 'above', got {self.side!r}")
        if not (self.width > 0 and self.scale > 0):
            raise ValueError(f"width and scale must be > 0, got width={self.width}, scale={self.scale}")
        if not np.isfinite(self.level) or not np.isfinite(self.margin):
            raise ValueError(f"level and margin must be finite, got {self.level}, {self.margin}")

    def violation(self, x):
        """Signed violation (> 0 when the margin is not met)."""
        if self.side == "below":
            return x - (self.level - self.margin)
        return (self.level + self.margin) - x

    def __call__(self, values, outputs):
        v = self.violation(outputs[self.key])
        return jnp.sum((self.width * jax.nn.softplus(v / self.width)) ** 2) / self.scale**2


class RangePenalty(Term):
    """Keep a family's values in ``[lower, upper]``: ``sum (relu(lo - x)^2 + relu(x - hi)^2) / scale^2``.

    A soft regulariser on top of (or instead of) the hard bounds of the transforms."""

    family: str = eqx.field(static=True)
    lower: float = eqx.field(static=True)
    upper: float = eqx.field(static=True)
    scale: float = eqx.field(static=True, default=1.0)

    def __check_init__(self):
        if self.lower > self.upper:
            raise ValueError(f"range for {self.family!r} must have lower <= upper, got [{self.lower}, {self.upper}]")
        if not self.scale > 0:
            raise ValueError(f"scale must be > 0, got {self.scale}")

    def __call__(self, values, outputs):
        xs = [v for k, v in values.items() if k.split("/")[0] == self.family]
        if not xs:
            return jnp.zeros(())
        x = jnp.stack(xs)
        return jnp.sum(jax.nn.relu(self.lower - x) ** 2 + jax.nn.relu(x - self.upper) ** 2) / self.scale**2


class Smoothness(Term):
    """``sum_i (x_{i+1} - x_i)^2 / scale^2`` over an ordered list of keys (e.g. lengths along a wing)."""

    keys: tuple = eqx.field(static=True)
    scale: float = eqx.field(static=True, default=1.0)

    def __check_init__(self):
        if len(self.keys) < 2:
            raise ValueError(f"smoothness needs at least 2 keys, got {list(self.keys)}")

    def __call__(self, values, outputs):
        x = jnp.stack([values[k] for k in self.keys])
        return jnp.sum(jnp.diff(x) ** 2) / self.scale**2


class Objective(eqx.Module):
    """Weighted sum of named terms: ``J = sum_i w_i J_i``; returns ``(J, {name: J_i})``."""

    names: tuple = eqx.field(static=True)
    weights: tuple = eqx.field(static=True)
    terms: tuple

    def __init__(self, terms: dict):
        if not terms:
            raise ValueError("an objective needs at least one term, got none")
        names, weights, ts = [], [], []
        for name, spec in terms.items():
            w, t = spec if isinstance(spec, tuple) else (1.0, spec)
            if not isinstance(t, Term):
                raise ValueError(f"objective term {name!r} must be a Term, got {type(t).__name__}")
            w = float(w)
            if not (np.isfinite(w) and w >= 0):
                raise ValueError(f"objective term {name!r} weight must be finite and >= 0, got {w}")
            names.append(str(name))
            weights.append(w)
            ts.append(t)
        self.names, self.weights, self.terms = tuple(names), tuple(weights), tuple(ts)

    def __call__(self, values, outputs):
        parts = {n: t(values, outputs) for n, t in zip(self.names, self.terms)}
        total = sum(w * parts[n] for n, w in zip(self.names, self.weights))
        return total, parts
