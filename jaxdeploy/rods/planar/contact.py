"""Contact forces, gaps and the candidate check of an equilibrium (host side, after a solve).

A declared contact (``Scene.contact``, ``docs/theory/contact.md``) is solved as
inequalities over a static candidate list; this module reads the result back in SI units:

* :func:`contact_report`: per candidate the gap (m, ``< 0`` only within the contact
  compliance) and the force (N; the multiplier times ``B_ref / L_ref^2``), the force on each
  plane, and ``candidates_ok``: whether no node-segment or node-plane gap outside the
  candidate list penetrates (by more than ``1e-9 L_ref``) in this shape. False means the list
  went stale (the shape moved beyond the margin it was built with): rebuild it with
  :func:`refresh_contact` and solve again.
* :func:`candidates_ok`: that check alone (host NumPy, for a loop over frames).
* :func:`element_gap`: the smallest centre-line distance minus ``r_a + r_b`` (m) between two
  elements over all their segment pairs outside the excluded neighbourhoods (not only the
  candidates), by the exact segment-segment distance: negative when they overlap or cross.
* :func:`refresh_contact`: the model with a candidate list rebuilt from an equilibrium's
  shape, and the state to warm-start from (multipliers of candidates kept).
"""

from __future__ import annotations

import numpy as np

from jaxdeploy import _validate as V
from jaxdeploy.rods.planar import discrete as R
from jaxdeploy.rods.core.contact_candidates import contact_candidates, contact_radii, excluded_pairs
from jaxdeploy.rods.core.proximity import point_segment_distance, segment_distance

__all__ = ["contact_report", "candidates_ok", "element_gap", "refresh_contact"]


def _y(model, eq_or_y):
    """The flat state of ``eq_or_y`` (an equilibrium or its ``y``), checked against ``model``."""
    y = getattr(eq_or_y, "y", eq_or_y)
    V.finite("eq_or_y", y)
    y = np.asarray(y, float)
    if y.shape != (model.n_y,):
        raise ValueError(f"eq_or_y must be a state of this model, shape ({model.n_y},), got {y.shape}")
    return y


def _nodes(model, eq_or_y):
    """Node positions (m): an Equilibrium's own ``nodes``, else from the state vector."""
    nodes = getattr(eq_or_y, "nodes", None)
    if nodes is not None:
        V.finite("eq_or_y.nodes", nodes)
        return np.asarray(nodes, float)
    return np.asarray(R.node_positions(model, R.split_state(model, _y(model, eq_or_y))[0]))


def _check(model):
    if not isinstance(model, R.Model):
        raise ValueError(f"model must be a Model (see jaxdeploy.rods.assemble), got {type(model).__name__}")
    if "contact" not in model.effects:
        raise ValueError("the scene declares no contact; add a Contact item to Scene.contact")


def contact_report(model: R.Model, eq_or_y) -> dict:
    """Gaps (m) and forces (N) of every contact candidate of ``model`` at an equilibrium.

    Returns ``{"pairs": [{"contact", "element_a", "node", "element_b", "segment", "gap_m",
    "force_n"}, ...], "planes": [{"contact", "element", "node", "gap_m", "force_n"}, ...],
    "plane_forces_n": {plane name: total force}, "max_penetration_m", "candidates_ok"}``.
    ``gap_m`` is the distance minus the contact distance (``>= 0`` when apart)."""
    _check(model)
    y = _y(model, eq_or_y)
    q, _, mu = R.split_state(model, y)
    g = np.asarray(R.contact_gaps(model, q))
    L_ref, B_ref = (float(v) for v in R.scales(model))
    force = np.asarray(mu[len(model.ties):]) * B_ref / L_ref**2
    sc = model.scene
    names = sc.element_names
    npairs = len(model.contact_pairs)
    pairs = [{"contact": sc.contact[p.contact].name, "element_a": names[p.element_a], "node": p.node,
              "element_b": names[p.element_b], "segment": p.segment, "gap_m": float(-g[i] * L_ref),
              "force_n": float(force[i])} for i, p in enumerate(model.contact_pairs)]
    planes = [{"contact": sc.contact[p.contact].name, "element": names[p.element], "node": p.node,
               "gap_m": float(-g[npairs + i] * L_ref), "force_n": float(force[npairs + i])}
              for i, p in enumerate(model.contact_planes)]
    totals = {c.name: 0.0 for c in sc.contact if c.kind == "plane"}
    for p in planes:
        totals[p["contact"]] += p["force_n"]
    ok = _candidates_ok(model, _nodes(model, eq_or_y), 1e-9 * L_ref)
    return {"pairs": pairs, "planes": planes, "plane_forces_n": totals,
            "max_penetration_m": float(max(0.0, np.max(g, initial=0.0) * L_ref)), "candidates_ok": bool(ok)}


def candidates_ok(model: R.Model, eq_or_y) -> bool:
    """Whether no node-segment or node-plane gap outside ``model``'s candidate list penetrates
    (by more than ``1e-9 L_ref``) in the shape of ``eq_or_y`` (host NumPy; the
    ``candidates_ok`` of :func:`contact_report` without its gaps and forces)."""
    _check(model)
    L_ref = float(R.scales(model)[0])
    return bool(_candidates_ok(model, _nodes(model, eq_or_y), 1e-9 * L_ref))


def _candidates_ok(model, nodes, tol):
    """No gap outside the candidate list penetrates by more than ``tol`` (m)."""
    sc = model.scene
    now, now_planes = contact_candidates(sc, model.n, [nodes], 0.0, per_node=None)
    have, have_planes = set(model.contact_pairs), set(model.contact_planes)
    for p in now:
        if p not in have:
            d = point_segment_distance(nodes[p.element_a, p.node], nodes[p.element_b, p.segment],
                                       nodes[p.element_b, p.segment + 1])
            if d - contact_radii(sc, p.element_a, p.contact) - contact_radii(sc, p.element_b, p.contact) < -tol:
                return False
    for p in now_planes:
        if p not in have_planes:
            it = sc.contact[p.contact]
            nrm = np.asarray(it.normal, float) / np.linalg.norm(np.asarray(it.normal, float))
            if (nodes[p.element, p.node] - np.asarray(it.point, float)) @ nrm - contact_radii(sc, p.element, p.contact) < -tol:
                return False
    return True


def element_gap(model: R.Model, eq_or_y, a: str, b: str) -> float:
    """Smallest centre-line distance minus the contact distance (m) between elements ``a``
    and ``b`` (names; ``a == b`` for self-contact), over every segment pair outside the
    excluded neighbourhoods of the first contact item covering both."""
    _check(model)
    sc = model.scene
    idx = {e.name: i for i, e in enumerate(sc.elements)}
    for name in (a, b):
        if name not in idx:
            raise ValueError(f"element {name!r} does not exist; elements are {list(idx)}")
    ia, ib = idx[a], idx[b]
    items = [c for c, it in enumerate(sc.contact) if it.kind == "elements"
             and (it.elements is None or (a in it.elements and b in it.elements))]
    if not items:
        raise ValueError(f"no contact item of kind 'elements' covers elements {a!r} and {b!r}")
    c = items[0]
    nodes = _nodes(model, eq_or_y)
    n = model.n
    k, l = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    seg = np.stack([np.full(k.size, ia), k.ravel(), np.full(k.size, ib), l.ravel()], axis=1)
    if ia == ib:
        seg = seg[seg[:, 1] < seg[:, 3]]
    seg = seg[~excluded_pairs(sc, n, c, seg)]
    if not len(seg):
        return float("inf")
    P, Q = nodes[ia], nodes[ib]
    d = segment_distance(P[seg[:, 1]], P[seg[:, 1] + 1], Q[seg[:, 3]], Q[seg[:, 3] + 1])
    return float(np.min(d) - contact_radii(sc, ia, c) - contact_radii(sc, ib, c))


def refresh_contact(model: R.Model, eq_or_y, margin=None):
    """``(model, guess)``: candidates rebuilt from the shape of ``eq_or_y`` within ``margin``
    (m, default as :func:`jaxdeploy.rods.planar.discrete.with_contact_candidates`), and that state
    with the multipliers of the candidates present in both lists carried over."""
    _check(model)
    y = _y(model, eq_or_y)
    q, lam, mu = R.split_state(model, y)
    nodes = np.asarray(R.node_positions(model, q))
    new = R.with_contact_candidates(model, [nodes], margin)
    nt = len(model.ties)
    old = {c: float(m) for c, m in zip(model.contact_pairs + model.contact_planes, np.asarray(mu[nt:]))}
    carried = [old.get(c, 0.0) for c in new.contact_pairs + new.contact_planes]
    guess = np.concatenate([np.asarray(q), np.asarray(lam), np.asarray(mu[:nt]), np.asarray(carried, float)])
    return new, guess
