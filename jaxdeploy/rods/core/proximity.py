"""Distances between points and segments, and a broad phase over rod segments (any dimension).

Everything here works on points of shape ``(..., d)`` for any ``d`` (2 for the planar rods,
3 for the spatial ones): nothing assumes a plane. The distance functions take an array
namespace ``xp`` (``numpy`` on the host, ``jax.numpy`` inside traced code) so that the broad
phase (host, between solves) and the contact constraints (traced) share one formula.

* :func:`point_segment_distance`: ``|x - (a + t (b - a))|`` with ``t`` the clamped projection,
  ``t = clip((x - a).(b - a) / |b - a|^2, 0, 1)``. C^1 in all arguments away from ``x`` on the
  segment (its gradient is the unit vector from the closest point, continuous across the
  clamp), which is what a Newton solve of the contact complementarity needs.
* :func:`segment_distance`: the distance between two segments, from the closest pair of points
  (clamped parameters, the standard two-clamp algorithm, e.g. Ericson, *Real-Time Collision
  Detection*, 2005, sec. 5.1.9); parallel segments handled by fixing one parameter. In the
  plane, for segments that do not cross, it equals the smallest of the four endpoint-to-segment
  distances; in space the closest points of skew segments may both be interior
  (:func:`segment_closest_parameters` gives them).
* :func:`candidate_segment_pairs`: all pairs of segments (from a list of polylines) whose
  distance is below a threshold, by a uniform grid on segment bounding boxes (cell = the
  largest inflated box, each segment hashed by its box centre, neighbours in ``3^d`` cells):
  ``O(n_segments)`` expected work for rods of bounded density, then an exact
  :func:`segment_distance` filter.
"""

from __future__ import annotations

import itertools

import numpy as np

__all__ = ["point_segment_distance", "segment_distance", "segment_closest_parameters", "candidate_segment_pairs"]

_TINY = 1e-300


def point_segment_distance(x, a, b, xp=np):
    """Distance from points ``x`` to segments ``[a, b]`` (broadcast over ``(..., d)``)."""
    ab = b - a
    t = xp.clip(xp.sum((x - a) * ab, axis=-1) / xp.maximum(xp.sum(ab * ab, axis=-1), _TINY), 0.0, 1.0)
    r = x - a - t[..., None] * ab
    return xp.sqrt(xp.sum(r * r, axis=-1) + _TINY)


def segment_distance(p0, p1, q0, q1, xp=np):
    """Distance between segments ``[p0, p1]`` and ``[q0, q1]`` (broadcast over ``(..., d)``)."""
    s, t = segment_closest_parameters(p0, p1, q0, q1, xp)
    w = p0 + s[..., None] * (p1 - p0) - q0 - t[..., None] * (q1 - q0)
    return xp.sqrt(xp.sum(w * w, axis=-1) + _TINY)


def segment_closest_parameters(p0, p1, q0, q1, xp=np):
    """``(s, t)`` in ``[0, 1]``: the closest points ``p0 + s (p1 - p0)`` and ``q0 + t (q1 - q0)``
    of two segments (the two-clamp algorithm of :func:`segment_distance`; ``s = 0`` first for
    parallel segments)."""
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a = xp.sum(d1 * d1, axis=-1)
    e = xp.sum(d2 * d2, axis=-1)
    b = xp.sum(d1 * d2, axis=-1)
    c = xp.sum(d1 * r, axis=-1)
    f = xp.sum(d2 * r, axis=-1)
    den = a * e - b * b
    a_ = xp.maximum(a, _TINY)
    e_ = xp.maximum(e, _TINY)
    # closest point of the infinite lines, clamped on the first segment (s = 0 if parallel)
    s = xp.where(den > 1e-14 * a_ * e_, xp.clip((b * f - c * e) / xp.maximum(den, _TINY), 0.0, 1.0), 0.0)
    t = (b * s + f) / e_
    # clamp t and recompute s for the clamped t
    t_c = xp.clip(t, 0.0, 1.0)
    s = xp.where(t != t_c, xp.clip((b * t_c - c) / a_, 0.0, 1.0), s)
    return s, t_c


def candidate_segment_pairs(polylines, reach, allowed=None):
    """Pairs of segments closer than ``reach`` (host, NumPy).

    ``polylines``: a list of node arrays, each ``(n_i + 1, d)`` (one per rod); ``reach``: a
    scalar or one value per rod; segment ``k`` of rod ``i`` and segment ``l`` of rod ``j``
    are reported when their distance is below ``reach_i + reach_j`` (give each rod
    ``r_i + margin / 2`` to get ``dist < r_i + r_j + margin``);
    ``allowed(i, j)`` (``i <= j``): whether rod pair ``(i, j)`` is considered (default all, a
    rod with itself included). Returns an int array ``(M, 4)`` of ``(i, k, j, l)``, segment
    ``k`` of rod ``i`` and segment ``l`` of rod ``j``, ``(i, k) < (j, l)``, sorted.
    """
    pts = [np.asarray(p, float) for p in polylines]
    if not pts:
        return np.zeros((0, 4), np.int64)
    d = pts[0].shape[-1]
    reach = np.broadcast_to(np.asarray(reach, float), (len(pts),))
    rod = np.concatenate([np.full(len(p) - 1, i) for i, p in enumerate(pts)])
    seg = np.concatenate([np.arange(len(p) - 1) for p in pts])
    a = np.concatenate([p[:-1] for p in pts])
    b = np.concatenate([p[1:] for p in pts])
    inflate = reach[rod][:, None]
    lo = np.minimum(a, b) - inflate
    hi = np.maximum(a, b) + inflate
    cell = float(np.max(hi - lo)) if len(lo) else 1.0
    key = np.floor((lo + hi) / 2 / cell).astype(np.int64)
    # hash cells -> segment ids (one pass), then visit the 3^d neighbour cells of each cell
    order = np.lexsort(key.T[::-1])
    keys_sorted = key[order]
    starts = np.flatnonzero(np.concatenate([[True], np.any(np.diff(keys_sorted, axis=0) != 0, axis=1)]))
    bounds = np.append(starts, len(order))
    table = {tuple(keys_sorted[s0]): order[s0:s1] for s0, s1 in zip(bounds[:-1], bounds[1:])}
    I, J = [], []
    offsets = [np.asarray(o) for o in itertools.product((-1, 0, 1), repeat=d)]
    for ck, members in table.items():
        ckey = np.asarray(ck)
        for off in offsets:
            other = table.get(tuple(ckey + off))
            if other is None:
                continue
            ii = np.repeat(members, len(other))
            jj = np.tile(other, len(members))
            keep = ii < jj
            I.append(ii[keep])
            J.append(jj[keep])
    if not I:
        return np.zeros((0, 4), np.int64)
    I, J = np.concatenate(I), np.concatenate(J)
    if allowed is not None:
        ri, rj = np.minimum(rod[I], rod[J]), np.maximum(rod[I], rod[J])
        ok = np.fromiter((allowed(int(x), int(y)) for x, y in zip(ri, rj)), bool, len(ri))
        I, J = I[ok], J[ok]
    # box overlap, then the exact distance
    ov = np.all((lo[I] <= hi[J]) & (lo[J] <= hi[I]), axis=1)
    I, J = I[ov], J[ov]
    dist = segment_distance(a[I], b[I], a[J], b[J])
    keep = dist < reach[rod[I]] + reach[rod[J]]
    I, J = I[keep], J[keep]
    out = np.stack([rod[I], seg[I], rod[J], seg[J]], axis=1).astype(np.int64)
    swap = (out[:, 0] > out[:, 2]) | ((out[:, 0] == out[:, 2]) & (out[:, 1] > out[:, 3]))
    out[swap] = out[swap][:, [2, 3, 0, 1]]
    return out[np.lexsort(out.T[::-1])] if len(out) else out
