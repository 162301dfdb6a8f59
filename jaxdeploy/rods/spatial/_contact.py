"""Frictionless contact of spatial rods: candidates (host), gaps and Fischer-Burmeister rows (traced).

The planar contact's code path (``docs/theory/contact.md``) on the spatial model: the same
declaration (:class:`jaxdeploy.rods.planar.scene.Contact`, with 3-component planes), the same
candidate records (:class:`~jaxdeploy.rods.core.contact_candidates.PairCandidate`,
:class:`~jaxdeploy.rods.core.contact_candidates.PlaneCandidate`), the same broad phase
(:func:`jaxdeploy.rods.core.proximity.candidate_segment_pairs` on the rods' polylines), the same
exclusions (along a rod: arc-length intervals closer than ``pi r``; at a joint: both intervals
within ``exclusion (r_a + r_b)`` of the joint point), the same ``per_node = 2`` nearest segments,
the same smoothed Fischer-Burmeister row ``FB(mu, c mu - g)`` with the planar
``CONTACT_COMPLIANCE`` and ``eps``, and the same report fields.

Narrow phase in 3D (``docs/theory/contact.md#narrow-phase-3d``). Gaps ``g <= 0`` (m):

* node against segment, both ways round: ``r_a + r_b - dist(x_j, [x_l, x_{l+1}])`` (C^1 away
  from the node lying on the segment);
* **segment against segment** for skew segments whose closest points are both interior in the
  shape the list is built from (parameters in ``(INTERIOR, 1 - INTERIOR)`` and
  ``|sin angle| >= SKEW_MIN_SIN``): ``r_a + r_b - dist([p0, p1], [q0, q1])`` by the clamped
  two-parameter closest points. Where both parameters are interior this is the distance of the
  two lines along their common normal, smooth; where a parameter reaches a clamp it equals a
  node-segment distance (the clamped pair is again the unique minimiser, so the envelope
  theorem makes the gap C^1 across the clamp), and that node-segment gap is in the list too
  (redundant there: the compliance splits the force). It is not C^1 at parallel segments (the
  minimiser is then an interval), which is why parallel-ish pairs get node-segment gaps only,
  as in the plane, where a line contact of parallel segments is exactly the node-segment set;
* node against plane: ``r - n_hat . (x_j - p)``.

``candidates_ok`` in the report checks the list afterwards: no segment pair outside the
exclusions (exact segment distance) and no node against a plane penetrates by more than
``1e-9 L_ref`` in the solved shape; false means rebuild (:func:`refresh_contact3`) and solve again.

Scaling: multipliers are dimensionless, ``mu = force / F_ref`` with ``F_ref = B_ref / L_ref^2``
(``B_ref = max B`` over the bending pairs, ``L_ref`` the mean rod length); the Lagrangian term is
``(B_ref / L_ref) mu . g / L_ref`` (J).
"""

from __future__ import annotations

from typing import NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from jaxdeploy import _validate as V
from jaxdeploy.rods.core.contact_candidates import PairCandidate, PlaneCandidate, nearest_candidates, node_segment_candidates
from jaxdeploy.rods.core.proximity import (candidate_segment_pairs, point_segment_distance, segment_closest_parameters,
                                      segment_distance)
from jaxdeploy.rods.core.newton import CONTACT_COMPLIANCE, fischer_burmeister

__all__ = ["SKEW_MIN_SIN", "INTERIOR", "SegmentCandidate", "ContactItem3", "ContactSet3", "with_contact",
           "contact_candidates3", "contact_gaps3", "contact_scales", "contact_lagrangian", "contact_fb_rows",
           "contact_report3", "refresh_contact3", "rod_polylines"]

#: A segment-segment candidate needs ``|sin|`` of the angle between the segments at least this.
SKEW_MIN_SIN = 0.05
#: ... and both closest-point parameters in ``(INTERIOR, 1 - INTERIOR)``.
INTERIOR = 1e-6


class SegmentCandidate(NamedTuple):
    """Segment ``segment_a`` of element ``element_a`` against segment ``segment_b`` of
    ``element_b`` (declared by contact item ``contact``): the interior segment-segment gap."""

    element_a: int
    segment_a: int
    element_b: int
    segment_b: int
    contact: int


class ContactItem3(NamedTuple):
    """One declared contact in index form: ``rods`` (member rod indices), ``radii`` (m, one per
    member), ``point``/``normal`` (3,) for a plane (None otherwise), ``exclusion``."""

    name: str
    kind: str
    rods: tuple
    radii: tuple
    point: tuple | None
    normal: tuple | None
    exclusion: float


class ContactSet3(eqx.Module):
    """The compiled contact of a :class:`~jaxdeploy.rods.spatial.SpatialModel`: the declared
    items, the candidate records (static topology) with their global index arrays, and the
    numbers as leaves (contact distances, plane points and unit normals, ``L_ref``)."""

    items: tuple = eqx.field(static=True)
    element_names: tuple = eqx.field(static=True)
    pairs: tuple = eqx.field(static=True)  # PairCandidate (local node / segment indices)
    segments: tuple = eqx.field(static=True)  # SegmentCandidate
    planes: tuple = eqx.field(static=True)  # PlaneCandidate
    pair_node: tuple = eqx.field(static=True)  # global ids
    pair_edge: tuple = eqx.field(static=True)
    seg_a: tuple = eqx.field(static=True)
    seg_b: tuple = eqx.field(static=True)
    plane_node: tuple = eqx.field(static=True)
    rad_pair: jnp.ndarray  # (n_pairs,) r_a + r_b, m
    rad_seg: jnp.ndarray
    rad_plane: jnp.ndarray  # (n_planes,) r, m
    plane_point: jnp.ndarray  # (n_planes, 3) m
    plane_normal: jnp.ndarray  # (n_planes, 3) unit
    length_scale: jnp.ndarray  # L_ref, m

    @property
    def n(self) -> int:
        """Number of candidates (rows): node-segment, segment-segment, node-plane."""
        return len(self.pairs) + len(self.segments) + len(self.planes)


def ix(t):
    return np.asarray(t, dtype=int).reshape(-1)


def _rods(model):
    """Per rod: ``(global node ids, global edge ids, node arc lengths (m))`` (host)."""
    node_rod = np.asarray(model.node_rod, int)
    lo = np.asarray(model.edge_lo, int)
    h = np.asarray(model.h, float)
    out = []
    for r in range(model.n_rods):
        nid = np.flatnonzero(node_rod == r)
        eid = np.flatnonzero(node_rod[lo] == r)
        out.append((nid, eid, np.concatenate([[0.0], np.cumsum(h[eid])])))
    return out


def rod_polylines(model, X):
    """Node arrays of each rod, a list of ``(n_r + 1, 3)`` (m), from all nodes ``X`` (n_nodes, 3)."""
    X = np.asarray(X, float)
    return [X[nid] for nid, _, _ in _rods(model)]


def _interval_gap(s0, s1, s):
    """Distance (m) from arc-length intervals ``[s0, s1]`` to the point ``s``."""
    return np.maximum(0.0, np.maximum(s0 - s, s - s1))


def _excluded(model, rods, item, seg):
    """Mask over rows ``(a, k, b, l)`` (rod, segment): the along-rod and joint exclusions."""
    a, k, b, l = seg.T
    rad = dict(zip(item.rods, item.radii))
    ra = np.asarray([rad[int(e)] for e in a])
    rb = np.asarray([rad[int(e)] for e in b])
    arc = [s for _, _, s in rods]
    sa0 = np.asarray([arc[int(e)][int(i)] for e, i in zip(a, k)])
    sa1 = np.asarray([arc[int(e)][int(i) + 1] for e, i in zip(a, k)])
    sb0 = np.asarray([arc[int(e)][int(i)] for e, i in zip(b, l)])
    sb1 = np.asarray([arc[int(e)][int(i) + 1] for e, i in zip(b, l)])
    gap = np.maximum(0.0, np.maximum(sb0 - sa1, sa0 - sb1))
    out = (a == b) & (gap < np.pi * ra)
    # joints: nodes that coincide (match_a[i] == match_b[i]); local (rod, arc) of each
    where = {}
    for r, (nid, _, s) in enumerate(rods):
        for j, g in enumerate(nid):
            where[int(g)] = (r, s[j])
    reach = item.exclusion * (ra + rb)
    for ga, gb in zip(model.match_a, model.match_b):
        (r1, s1), (r2, s2) = where[int(ga)], where[int(gb)]
        for (e1, t1), (e2, t2) in (((r1, s1), (r2, s2)), ((r2, s2), (r1, s1))):
            sel = (a == e1) & (b == e2)
            if sel.any():
                out |= sel & (_interval_gap(sa0, sa1, t1) < reach) & (_interval_gap(sb0, sb1, t2) < reach)
    return out


def contact_candidates3(model, items, shapes, margin: float, per_node: int | None = 2):
    """``(pairs, segments, planes)``: sorted tuples of :class:`PairCandidate`,
    :class:`SegmentCandidate`, :class:`PlaneCandidate` over every shape in ``shapes`` (node
    arrays ``(n_nodes, 3)``, m; the union), within ``margin`` (m) of touching (module doc)."""
    rods = _rods(model)
    pairs, segs, planes = set(), set(), set()
    for c, item in enumerate(items):
        r = np.asarray(item.radii, float)
        for X in shapes:
            polys = rod_polylines(model, X)
            if item.kind == "plane":
                p0, nrm = np.asarray(item.point, float), np.asarray(item.normal, float)
                nrm = nrm / np.linalg.norm(nrm)
                for ri, e in enumerate(item.rods):
                    for j in np.flatnonzero((polys[e] - p0) @ nrm - r[ri] < margin):
                        planes.add(PlaneCandidate(int(e), int(j), c))
                continue
            els = np.asarray(item.rods, int)
            seg = candidate_segment_pairs([polys[e] for e in els], r + margin / 2)
            if not len(seg):
                continue
            seg = np.stack([els[seg[:, 0]], seg[:, 1], els[seg[:, 2]], seg[:, 3]], axis=1)
            seg = seg[~_excluded(model, rods, item, seg)]
            found = node_segment_candidates(seg, c)
            for a, k, b, l in seg.tolist():
                p0, p1, q0, q1 = polys[a][k], polys[a][k + 1], polys[b][l], polys[b][l + 1]
                s, t = segment_closest_parameters(p0, p1, q0, q1)
                u, v = p1 - p0, q1 - q0
                sin = np.linalg.norm(np.cross(u, v)) / (np.linalg.norm(u) * np.linalg.norm(v))
                if INTERIOR < s < 1 - INTERIOR and INTERIOR < t < 1 - INTERIOR and sin >= SKEW_MIN_SIN:
                    segs.add(SegmentCandidate(a, k, b, l, c))
            found = {p for p in found if not (p.element_a == p.element_b and p.node in (p.segment, p.segment + 1))}
            width = max(len(p) for p in polys)
            padded = np.stack([np.concatenate([p, np.repeat(p[-1:], width - len(p), 0)]) for p in polys])
            pairs |= nearest_candidates(found, padded, per_node)
    return tuple(sorted(pairs)), tuple(sorted(segs)), tuple(sorted(planes))


def with_contact(model, items, element_names, shapes=None, margin=None):
    """``model`` with its contact compiled: candidates from ``shapes`` (node arrays
    ``(n_nodes, 3)`` m, their union; default: the layout) within ``margin`` (m; default a tenth
    of the mean rod length) of touching. ``items``: :class:`ContactItem3`, non-empty."""
    items = tuple(items)
    if not items:
        raise ValueError("contact items must name at least one ContactItem3 (no contact: do not call with_contact)")
    rods = _rods(model)
    L_ref = float(np.mean([s[-1] for _, _, s in rods]))
    if margin is None:
        margin = 0.1 * L_ref
    V.nonnegative("contact_margin", margin)
    if shapes is None:
        from jaxdeploy.rods.spatial._assemble import initial_guess
        from jaxdeploy.rods.spatial._model import nodes

        shapes = [np.asarray(nodes(model, initial_guess(model)))]
    shapes = list(shapes) if isinstance(shapes, (list, tuple)) else [shapes]
    for i, s in enumerate(shapes):
        V.finite(f"contact_shapes[{i}]", s)
        shapes[i] = s = np.asarray(s, float)
        if s.shape != (model.n_nodes, 3):
            raise ValueError(f"contact_shapes[{i}] must have shape ({model.n_nodes}, 3), got {list(s.shape)}")
    pairs, segs, planes = contact_candidates3(model, items, shapes, float(margin))
    edge0 = {r: eid for r, (_, eid, _) in enumerate(rods)}
    node0 = {r: nid for r, (nid, _, _) in enumerate(rods)}

    def rad(item, e):
        return dict(zip(item.rods, item.radii))[e]

    f = lambda v, shape: jnp.asarray(np.asarray(v, float).reshape(shape))  # noqa: E731
    pl_pt = [items[p.contact].point for p in planes]
    pl_n = [np.asarray(items[p.contact].normal, float) / np.linalg.norm(items[p.contact].normal) for p in planes]
    cs = ContactSet3(
        items=items, element_names=tuple(element_names), pairs=pairs, segments=segs, planes=planes,
        pair_node=tuple(int(node0[p.element_a][p.node]) for p in pairs),
        pair_edge=tuple(int(edge0[p.element_b][p.segment]) for p in pairs),
        seg_a=tuple(int(edge0[p.element_a][p.segment_a]) for p in segs),
        seg_b=tuple(int(edge0[p.element_b][p.segment_b]) for p in segs),
        plane_node=tuple(int(node0[p.element][p.node]) for p in planes),
        rad_pair=f([rad(items[p.contact], p.element_a) + rad(items[p.contact], p.element_b) for p in pairs], (-1,)),
        rad_seg=f([rad(items[p.contact], p.element_a) + rad(items[p.contact], p.element_b) for p in segs], (-1,)),
        rad_plane=f([rad(items[p.contact], p.element) for p in planes], (-1,)),
        plane_point=f(pl_pt, (-1, 3)), plane_normal=f(pl_n, (-1, 3)), length_scale=jnp.asarray(L_ref),
    )
    return eqx.tree_at(lambda m: m.contact, model, cs, is_leaf=lambda x: x is None)


def contact_gaps3(model, X):
    """Gaps ``g <= 0`` (m) of the candidates at nodes ``X`` (n_nodes, 3): node-segment, then
    segment-segment, then node-plane (module doc)."""
    cs = model.contact
    lo, hi = ix(model.edge_lo), ix(model.edge_hi)
    parts = []
    if cs.pairs:
        e = ix(cs.pair_edge)
        parts.append(cs.rad_pair - point_segment_distance(X[ix(cs.pair_node)], X[lo[e]], X[hi[e]], xp=jnp))
    if cs.segments:
        a, b = ix(cs.seg_a), ix(cs.seg_b)
        parts.append(cs.rad_seg - segment_distance(X[lo[a]], X[hi[a]], X[lo[b]], X[hi[b]], xp=jnp))
    if cs.planes:
        parts.append(cs.rad_plane - jnp.sum((X[ix(cs.plane_node)] - cs.plane_point) * cs.plane_normal, axis=1))
    if not parts:
        return jnp.zeros((0,), X.dtype)
    return jnp.concatenate(parts)


def contact_scales(model):
    """``(L_ref (m), F_ref = B_ref / L_ref^2 (N))``, gradient-stopped (module doc)."""
    L = jax.lax.stop_gradient(model.contact.length_scale)
    B = jax.lax.stop_gradient(jnp.max(model.pair_B))
    return L, B / L**2


def contact_lagrangian(model, X, mu):
    """The contact term of the Lagrangian, ``(B_ref / L_ref) mu . g / L_ref`` (J)."""
    L, F = contact_scales(model)
    return F * L * jnp.dot(mu, contact_gaps3(model, X) / L)


def contact_fb_rows(model, X, mu):
    """Smoothed Fischer-Burmeister rows ``FB(mu, c mu - g / L_ref)`` (dimensionless), with the
    planar solver's compliance ``c`` and ``eps``."""
    L, _ = contact_scales(model)
    return fischer_burmeister(mu, CONTACT_COMPLIANCE * mu - contact_gaps3(model, X) / L)


def _check(model):
    from jaxdeploy.rods.spatial._model import SpatialModel

    if not isinstance(model, SpatialModel):
        raise ValueError(f"model must be a SpatialModel, got {type(model).__name__}")
    if model.contact is None:
        raise ValueError("the model declares no contact; add a Contact item to Scene3D.contact")


def _check_eq(model, eq):
    """The node positions (m) of ``eq``, an :class:`~jaxdeploy.rods.spatial.Equilibrium` of ``model``."""
    nodes = getattr(eq, "nodes", None)
    if nodes is None or getattr(eq, "contact_forces", None) is None:
        raise ValueError(f"eq must be an Equilibrium of a model with contact (from solve), got {type(eq).__name__}")
    X = np.asarray(nodes, float)
    if X.shape != (model.n_nodes, 3) or np.shape(eq.contact_forces) != (model.n_contacts,):
        raise ValueError(f"eq must be an equilibrium of this model: nodes ({model.n_nodes}, 3) and "
                         f"{model.n_contacts} contact forces, got {list(X.shape)} and {list(np.shape(eq.contact_forces))}")
    V.finite("eq.nodes", X)
    return X


def _stale(model, X, tol):
    """Whether a segment pair outside the exclusions, or a node against a plane, penetrates by
    more than ``tol`` (m) in the shape ``X``: the candidate list missed it."""
    cs = model.contact
    rods = _rods(model)
    polys = rod_polylines(model, X)
    for item in cs.items:
        r = np.asarray(item.radii, float)
        if item.kind == "plane":
            nrm = np.asarray(item.normal, float) / np.linalg.norm(item.normal)
            for ri, e in enumerate(item.rods):
                if np.min((polys[e] - np.asarray(item.point, float)) @ nrm) - r[ri] < -tol:
                    return True
            continue
        els = np.asarray(item.rods, int)
        seg = candidate_segment_pairs([polys[e] for e in els], r)
        if not len(seg):
            continue
        seg = np.stack([els[seg[:, 0]], seg[:, 1], els[seg[:, 2]], seg[:, 3]], axis=1)
        seg = seg[~_excluded(model, rods, item, seg)]
        rad = dict(zip(item.rods, item.radii))
        for a, k, b, l in seg.tolist():
            d = segment_distance(polys[a][k], polys[a][k + 1], polys[b][l], polys[b][l + 1])
            if d - rad[a] - rad[b] < -tol:
                return True
    return False


def contact_report3(model, eq) -> dict:
    """Gaps (m) and forces (N) of every candidate at an :class:`~jaxdeploy.rods.spatial.Equilibrium`.

    The planar report's fields (:func:`jaxdeploy.rods.planar.contact.contact_report`): ``pairs``
    (node-segment: ``contact``, ``element_a``, ``node``, ``element_b``, ``segment``, ``gap_m``,
    ``force_n``), ``planes`` (``contact``, ``element``, ``node``, ``gap_m``, ``force_n``),
    ``plane_forces_n`` (plane name: total force), ``max_penetration_m``, ``candidates_ok``;
    and ``segments`` (segment-segment: ``contact``, ``element_a``, ``segment_a``, ``element_b``,
    ``segment_b``, ``gap_m``, ``force_n``), ``forces_n`` (every contact item: its total force, N)
    and ``total_force_n``."""
    _check(model)
    X = _check_eq(model, eq)
    cs = model.contact
    g = np.asarray(contact_gaps3(model, jnp.asarray(X)))
    force = np.asarray(eq.contact_forces, float)
    names, items = cs.element_names, cs.items
    n1, n2 = len(cs.pairs), len(cs.pairs) + len(cs.segments)
    pairs = [{"contact": items[p.contact].name, "element_a": names[p.element_a], "node": p.node,
              "element_b": names[p.element_b], "segment": p.segment, "gap_m": float(-g[i]), "force_n": float(force[i])}
             for i, p in enumerate(cs.pairs)]
    segments = [{"contact": items[p.contact].name, "element_a": names[p.element_a], "segment_a": p.segment_a,
                 "element_b": names[p.element_b], "segment_b": p.segment_b, "gap_m": float(-g[n1 + i]),
                 "force_n": float(force[n1 + i])} for i, p in enumerate(cs.segments)]
    planes = [{"contact": items[p.contact].name, "element": names[p.element], "node": p.node,
               "gap_m": float(-g[n2 + i]), "force_n": float(force[n2 + i])} for i, p in enumerate(cs.planes)]
    totals = {it.name: 0.0 for it in items}
    for row in pairs + segments + planes:
        totals[row["contact"]] += row["force_n"]
    L_ref = float(cs.length_scale)
    return {"pairs": pairs, "segments": segments, "planes": planes,
            "plane_forces_n": {it.name: totals[it.name] for it in items if it.kind == "plane"},
            "forces_n": totals, "total_force_n": float(sum(totals.values())),
            "max_penetration_m": float(max(0.0, np.max(g, initial=0.0))),
            "candidates_ok": not _stale(model, X, 1e-9 * L_ref)}


def refresh_contact3(model, eq, margin=None):
    """``(model, guess)``: candidates rebuilt from the shape of ``eq`` (an
    :class:`~jaxdeploy.rods.spatial.Equilibrium`) within ``margin`` (m, default as
    :func:`with_contact`), and the guess ``(x, multipliers, contact multipliers)`` with the
    multipliers of candidates present in both lists carried over."""
    _check(model)
    X = _check_eq(model, eq)
    cs = model.contact
    new = with_contact(model, cs.items, cs.element_names, [X], margin)
    _, F = contact_scales(model)
    old = dict(zip(cs.pairs + cs.segments + cs.planes, np.asarray(eq.contact_forces, float) / float(F)))
    ncs = new.contact
    mu = jnp.asarray([old.get(c, 0.0) for c in ncs.pairs + ncs.segments + ncs.planes], float)
    return new, (eq.x, eq.multipliers, mu)
