"""Contact candidates of a scene: which point-segment and point-plane gaps a solve checks.

Narrow phase (what a candidate is): frictionless non-penetration of two rods' centre lines is
written as one inequality per *node of one element against a segment of the other*
(``docs/theory/contact.md``): ``r_a + r_b - dist(x_j^a, [x_l^b, x_{l+1}^b]) <= 0``, both ways
round. In the plane this is exactly the segment-segment distance condition for polylines
that do not cross (the distance of two non-crossing planar segments is attained at an
endpoint of one of them), and each gap is C^1 (a segment-pair minimum is not: it switches
endpoint as the segments pass parallel, which a line contact does all the time). A plane
candidate is one node against one plane, exact for a polyline.

Broad phase (which candidates exist): segment pairs closer than ``r_a + r_b + margin`` in
a given shape (:func:`jaxdeploy.rods.core.proximity.candidate_segment_pairs`, a uniform grid:
expected ``O(n_segments)``), minus the excluded pairs, expanded into their four
node-segment candidates, of which each node keeps its ``per_node`` nearest segments of each
other element (default 2: the segment it faces and its neighbour; a node facing a tube of
radius ``R_s`` sees ``~4 R_s / h`` segments within reach, and all but the nearest are
implied by them); nodes closer than ``r + margin`` to a plane. The list is static
topology of the assembled model (a jitted solve has static shapes): it is built on the
host, between solves, from a shape (the layout by default, or shapes the caller passes,
e.g. the frames of a continuation), and rebuilding it recompiles the solve once.
:func:`jaxdeploy.rods.planar.contact.contact_report` checks afterwards that no pair outside the
list came within its contact distance.

Exclusions (documented neighbourhoods): a segment pair of one element whose arc-length
intervals are closer than ``pi r`` (a tube of radius ``r`` needs a loop of circumference
``2 pi r`` to touch itself), and a segment pair of two members of one joint (two elements,
or one element twice, as the loop's outer element at its joined ends) whose intervals both
lie within arc length ``exclusion (r_a + r_b)`` of the joint's point on each member.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from jaxdeploy.rods.core.proximity import candidate_segment_pairs, point_segment_distance
from jaxdeploy.rods.planar.scene import Scene

__all__ = ["PairCandidate", "PlaneCandidate", "contact_candidates", "contact_radii", "excluded_pairs", "node_segment_candidates",
           "nearest_candidates"]


class PairCandidate(NamedTuple):
    """Node ``node`` of element ``element_a`` against segment ``segment`` of ``element_b``
    (declared by contact item ``contact``)."""

    element_a: int
    node: int
    element_b: int
    segment: int
    contact: int


class PlaneCandidate(NamedTuple):
    """Node ``node`` of element ``element`` against the plane of contact item ``contact``."""

    element: int
    node: int
    contact: int


def _radius(scene: Scene, e: int, c: int) -> float:
    el, it = scene.elements[e], scene.contact[c]
    return float(el.radius if el.radius is not None else it.radius)


def contact_radii(scene: Scene, e: int, c: int) -> float:
    """Contact radius (m) of element ``e`` under contact item ``c``: its own, else the item's."""
    return _radius(scene, e, c)


def _members(scene: Scene, c: int):
    names = scene.contact[c].elements
    idx = {e.name: i for i, e in enumerate(scene.elements)}
    return sorted(idx[n] for n in names) if names is not None else list(range(len(scene.elements)))


def _interval_distance(k, f, n):
    """Distance (in segment lengths) from interval ``[k, k+1]`` to the point ``f n``."""
    x = f * n
    return np.maximum(0.0, np.maximum(k - x, x - (k + 1)))


def excluded_pairs(scene: Scene, n: int, c: int, seg_pairs) -> np.ndarray:
    """Boolean mask over segment pairs ``(a, k, b, l)`` (rows of ``seg_pairs``): excluded
    by the along-rod and the joint neighbourhoods of contact item ``c`` (module doc)."""
    seg_pairs = np.asarray(seg_pairs, np.int64).reshape(-1, 4)
    out = np.zeros(len(seg_pairs), bool)
    if not len(seg_pairs):
        return out
    a, k, b, l = seg_pairs.T
    L = np.asarray([float(e.length) for e in scene.elements])
    h = L / n
    ex = scene.contact[c].exclusion
    ra = np.asarray([_radius(scene, int(e), c) for e in a])
    rb = np.asarray([_radius(scene, int(e), c) for e in b])
    same = a == b
    gap = np.maximum(0, np.abs(k - l) - 1) * h[a]
    out |= same & (gap < np.pi * ra)
    idx = {e.name: i for i, e in enumerate(scene.elements)}
    for j in scene.joints:
        mem = [(idx[e], f) for e, f in j.members]
        for i1, (e1, f1) in enumerate(mem):
            for i2, (e2, f2) in enumerate(mem):
                if i1 == i2:
                    continue
                sel = (a == e1) & (b == e2)
                if not sel.any():
                    continue
                reach = ex * (ra + rb)
                near_a = _interval_distance(k, f1, n) * h[a] < reach
                near_b = _interval_distance(l, f2, n) * h[b] < reach
                out |= sel & near_a & near_b
    return out


def nearest_candidates(cands, nodes, per_node):
    """Keep, per (element_a, node, element_b, contact), the ``per_node`` nearest segments."""
    if per_node is None or not cands:
        return set(cands)
    arr = np.asarray(sorted(cands), np.int64)
    ea, nd, eb, sg, _ = arr.T
    d = point_segment_distance(nodes[ea, nd], nodes[eb, sg], nodes[eb, sg + 1])
    groups: dict = {}
    for row, dist in zip(arr.tolist(), d.tolist()):
        groups.setdefault((row[0], row[1], row[2], row[4]), []).append((dist, row))
    keep = set()
    for rows in groups.values():
        rows.sort()
        keep.update(PairCandidate(*r) for _, r in rows[:per_node])
    return keep


def node_segment_candidates(seg, item: int) -> set:
    """Node-against-segment candidates of contact item ``item`` from segment pairs ``seg``
    (rows ``(element_a, segment_k, element_b, segment_l)``): both nodes of each segment against
    the other segment, both ways round (``docs/theory/contact.md#narrow-phase``)."""
    found = set()
    for a, k, b, l in np.asarray(seg).tolist():
        for node in (k, k + 1):
            found.add(PairCandidate(a, node, b, l, item))
        for node in (l, l + 1):
            found.add(PairCandidate(b, node, a, k, item))
    return found


def contact_candidates(scene: Scene, n: int, shapes, margin: float, per_node: int | None = 2):
    """``(pairs, planes)``: tuples of :class:`PairCandidate` and :class:`PlaneCandidate` for
    every shape in ``shapes`` (a list of node arrays ``(n_elements, n + 1, d)``, m; the union
    is returned), within ``margin`` (m) of touching; ``per_node`` nearest segments per node
    and other element (None: all within reach)."""
    pairs, planes = set(), set()
    for c, item in enumerate(scene.contact):
        els = _members(scene, c)
        r = np.asarray([_radius(scene, e, c) for e in els])
        for nodes in shapes:
            nodes = np.asarray(nodes, float)
            if item.kind == "plane":
                nrm = np.asarray(item.normal, float)
                nrm = nrm / np.linalg.norm(nrm)
                p0 = np.asarray(item.point, float)
                for ei, e in enumerate(els):
                    height = (nodes[e] - p0[: nodes.shape[-1]]) @ nrm[: nodes.shape[-1]]
                    for j in np.flatnonzero(height - r[ei] < margin):
                        planes.add(PlaneCandidate(int(e), int(j), c))
                continue
            seg = candidate_segment_pairs([nodes[e] for e in els], r + margin / 2)
            if not len(seg):
                continue
            seg = np.stack([np.asarray(els)[seg[:, 0]], seg[:, 1], np.asarray(els)[seg[:, 2]], seg[:, 3]], axis=1)
            seg = seg[~excluded_pairs(scene, n, c, seg)]
            found = node_segment_candidates(seg, c)
            # a node of one element against a segment that ends at that node never separates
            found = {p for p in found if not (p.element_a == p.element_b and p.node in (p.segment, p.segment + 1))}
            pairs |= nearest_candidates(found, nodes, per_node)
    return tuple(sorted(pairs)), tuple(sorted(planes))
