"""Index-based specifications of a spatial rod network and their assembly into a
:class:`~jaxdeploy.rods.spatial.SpatialModel` (eager validation, NumPy index arrays).

A rod is a chain of elements between consecutive layout points; element ``e`` has the
deployed length ``lengths[e]`` (m), bending stiffness ``B[e]`` (N m^2) and twist stiffness
``C[e]`` (default ``(2/3) B``: ``C/B = GJ/EI = 1/(1 + nu)`` for a thin tube, ``nu = 1/2`` for an
incompressible wall; ``docs/theory/gridshells.md#spatial-rods``) and is cut into ``n_segments`` straight edges.
Points of a rod are named by their layout index ``node`` (element ends, 0 .. n_elements).
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from jaxdeploy._deprecate import keyword
from jaxdeploy import _validate as V
from jaxdeploy.rods.spatial._frames import darboux, frame_from_tangent
from jaxdeploy.rods.spatial._model import SpatialModel

__all__ = ["Rod3", "Support3", "Joint3", "Load3", "Torque3", "assemble", "TWIST_RATIO"]

TWIST_RATIO = 2.0 / 3.0  # C / B = 1 / (1 + nu), nu = 1/2 (thin incompressible tube)
SUPPORT_KINDS = ("clamped", "pinned", "roller")
JOINT_KINDS = ("ball", "scissor", "rigid")


def _arr(name, x, shape=None):
    V.finite(name, x)
    a = np.asarray(x, float)
    if shape is not None and a.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {a.shape}")
    return a


class Rod3(eqx.Module):
    """One rod: layout ``points`` (k+1, 3) m, element ``lengths`` (k,) m (default: the layout
    distances), ``B`` (k,) N m^2, ``C`` (k,) (default ``TWIST_RATIO B``), ``normal``: layout
    hint (3,) or (k, 3) for ``d1``; ``kappa0`` (k, 3) 1/m natural Darboux vector in material
    components (None: straight, not compiled); ``weight`` (k,) N/m (None: weightless)."""

    points: np.ndarray
    lengths: np.ndarray
    B: np.ndarray
    C: np.ndarray
    normal: np.ndarray
    kappa0: np.ndarray | None
    weight: np.ndarray | None

    def __init__(self, points, B, lengths=None, C=None, normal=(0.0, 0.0, 1.0), kappa0=None, weight=None):
        P = _arr("rod points", points)
        if P.ndim != 2 or P.shape[1] != 3 or P.shape[0] < 2:
            raise ValueError(f"rod points must have shape (k + 1, 3) with k >= 1, got {P.shape}")
        k = P.shape[0] - 1
        chord = np.linalg.norm(np.diff(P, axis=0), axis=1)
        if lengths is None:
            lengths = chord
        V.positive("rod lengths", lengths)
        self.points = P
        self.lengths = np.broadcast_to(np.asarray(lengths, float), (k,)).copy()
        V.positive("rod B", B)
        self.B = np.broadcast_to(np.asarray(B, float), (k,)).copy()
        if C is None:
            C = TWIST_RATIO * self.B
        V.positive("rod C", C)
        self.C = np.broadcast_to(np.asarray(C, float), (k,)).copy()
        self.normal = np.broadcast_to(_arr("rod normal", normal), (k, 3)).copy()
        if np.any(chord <= 0):
            raise ValueError(f"rod points must be distinct (layout element lengths {chord.tolist()})")
        self.kappa0 = None if kappa0 is None else np.broadcast_to(_arr("rod kappa0", kappa0), (k, 3)).copy()
        if weight is not None:
            V.nonnegative("rod weight", weight)
            weight = np.broadcast_to(np.asarray(weight, float), (k,)).copy()
        self.weight = weight

    @property
    def n_elements(self) -> int:
        return self.points.shape[0] - 1


class Support3(eqx.Module):
    """``kind``: ``"pinned"`` (position), ``"clamped"`` (position and frame: ``tangent``,
    ``normal`` give the clamp's d3 and d1), ``"roller"`` (position free along ``axis`` only)."""

    kind: str = eqx.field(static=True)
    rod: int = eqx.field(static=True)
    node: int = eqx.field(static=True)
    position: np.ndarray
    tangent: np.ndarray | None = None
    normal: np.ndarray | None = None
    axis: np.ndarray | None = None


class Joint3(eqx.Module):
    """``kind`` in ``ball`` / ``scissor`` / ``rigid``; ``members``: ((rod, node), ...) (scissor:
    exactly two)."""

    kind: str = eqx.field(static=True)
    members: tuple = eqx.field(static=True)


class Load3(eqx.Module):
    """Dead point force ``force`` (3,) N at ``(rod, node)``."""

    rod: int = eqx.field(static=True)
    node: int = eqx.field(static=True)
    force: np.ndarray


class Torque3(eqx.Module):
    """End torque ``torque`` (3,) N m (lab components) at the end ``node`` (0 or the last layout
    node) of ``rod``, acting on the rod's end edge: the semi-tangential couple of potential
    ``-M . phi`` (:func:`jaxdeploy.rods.spatial.torque_energy`)."""

    rod: int = eqx.field(static=True)
    node: int = eqx.field(static=True)
    torque: np.ndarray


def _basis_normal_to(axis):
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    t = np.array([1.0, 0.0, 0.0]) if abs(a[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    n1 = np.cross(a, t)
    n1 /= np.linalg.norm(n1)
    return np.stack([n1, np.cross(a, n1)])


def assemble(rods, supports=(), joints=(), loads=(), *, torques=(), n_segments: int = 4,
             **deprecated) -> SpatialModel:
    """Assemble the network (module docstring); ``n_segments`` edges per element (>= 1; the former
    keyword ``segments=`` still works, deprecated); ``torques``: :class:`Torque3` end torques (None
    of them: the term is not compiled). The index-level builder: a JSON scene
    (:class:`jaxdeploy.rods.spatial.scene.Scene3D`) goes through :func:`jaxdeploy.rods.assemble`."""
    n_segments = keyword(deprecated, "segments", "n_segments", n_segments, 4, "jaxdeploy.rods.spatial.assemble")
    if deprecated:
        raise TypeError(f"assemble() got unexpected keyword arguments {sorted(deprecated)}")
    if isinstance(n_segments, bool) or not isinstance(n_segments, (int, np.integer)) or n_segments < 1:
        raise ValueError(f"n_segments must be an integer >= 1, got {n_segments!r}")
    rods = list(rods)
    if not rods:
        raise ValueError("rods must contain at least one Rod3")
    n = int(n_segments)
    h, qref, x0, B, C, k0, w = [], [], [], [], [], [], []
    node_rod, node_lo, node_hi, edge_lo, edge_hi = [], [], [], [], []
    pa, pb, plen, pB, pC, pk = [], [], [], [], [], []
    rod_edge0, rod_node0 = [], []
    any_k0 = any(r.kappa0 is not None for r in rods)
    any_w = any(r.weight is not None for r in rods)
    E = 0
    N = 0
    for ri, r in enumerate(rods):
        if not isinstance(r, Rod3):
            raise ValueError(f"rods[{ri}] must be a Rod3, got {r!r}")
        rod_edge0.append(E)
        rod_node0.append(N)
        x0.append(r.points[0])
        for e in range(r.n_elements):
            t = r.points[e + 1] - r.points[e]
            q = frame_from_tangent(t, r.normal[e])
            for _ in range(n):
                h.append(r.lengths[e] / n)
                qref.append(q)
                B.append(r.B[e])
                C.append(r.C[e])
                k0.append(np.zeros(3) if r.kappa0 is None else r.kappa0[e])
                w.append(0.0 if r.weight is None else r.weight[e])
        ne = r.n_elements * n
        for k in range(ne + 1):
            node_rod.append(ri)
            node_lo.append(E)
            node_hi.append(E + k)
        for k in range(ne):
            edge_lo.append(N + k)
            edge_hi.append(N + k + 1)
            if k + 1 < ne:
                pa.append(E + k)
                pb.append(E + k + 1)
        E += ne
        N += ne + 1
    h = np.asarray(h)
    B, C, k0 = np.asarray(B), np.asarray(C), np.asarray(k0)
    pa, pb = np.asarray(pa, int), np.asarray(pb, int)
    plen = 0.5 * (h[pa] + h[pb])
    pB, pC, pk = 0.5 * (B[pa] + B[pb]), 0.5 * (C[pa] + C[pb]), 0.5 * (k0[pa] + k0[pb])
    pa, pb, plen, pB, pC, pk = list(pa), list(pb), list(plen), list(pB), list(pC), list(pk)

    def node_id(rod, node, what):
        if not (isinstance(rod, (int, np.integer)) and 0 <= rod < len(rods)):
            raise ValueError(f"{what} rod must be an index in [0, {len(rods) - 1}], got {rod!r}")
        k = rods[rod].n_elements
        if not (isinstance(node, (int, np.integer)) and 0 <= node <= k):
            raise ValueError(f"{what} node must be an index in [0, {k}] of rod {rod}, got {node!r}")
        return rod_node0[rod] + node * n

    def edges_at(rod, node):
        """Global edge ids before/after layout node ``node`` of ``rod`` (-1: none)."""
        ne = rods[rod].n_elements * n
        k = node * n
        return (rod_edge0[rod] + k - 1 if k > 0 else -1, rod_edge0[rod] + k if k < ne else -1)

    fixed_q, fix_node, fix_dir, fix_val = [], [], [], []
    for si, s in enumerate(supports):
        V.one_of(f"supports[{si}].kind", s.kind, SUPPORT_KINDS)
        m = node_id(s.rod, s.node, f"supports[{si}]")
        p = _arr(f"supports[{si}].position", s.position, (3,))
        if s.kind == "roller":
            if s.axis is None:
                raise ValueError(f"supports[{si}] (roller) needs an axis")
            dirs = _basis_normal_to(_arr(f"supports[{si}].axis", s.axis, (3,)))
        else:
            dirs = np.eye(3)
        for d in dirs:
            fix_node.append(m)
            fix_dir.append(d)
            fix_val.append(d @ p)
        if s.kind == "clamped":
            if s.tangent is None:
                raise ValueError(f"supports[{si}] (clamped) needs a tangent")
            tq = _arr(f"supports[{si}].tangent", s.tangent, (3,))
            nq = np.array([0.0, 0.0, 1.0]) if s.normal is None else _arr(f"supports[{si}].normal", s.normal, (3,))
            before, after = edges_at(s.rod, s.node)
            if (before >= 0) == (after >= 0):
                raise ValueError(f"supports[{si}] (clamped) must sit at an end of rod {s.rod}")
            e = after if after >= 0 else before
            qf = frame_from_tangent(tq, nq)
            fi = E + len(fixed_q)
            fixed_q.append(qf)
            # clamp frame at the rod's end, its edge half an edge away
            if after >= 0:
                pa.append(fi), pb.append(e)
            else:
                pa.append(e), pb.append(fi)
            plen.append(0.5 * h[e])
            pB.append(B[e])
            pC.append(C[e])
            pk.append(k0[e])

    match_a, match_b = [], []
    sh_a, sh_b = ([], []), ([], [])
    rig_a, rig_b, rig_k = [], [], []
    qref_arr = np.asarray(qref)
    for ji, j in enumerate(joints):
        V.one_of(f"joints[{ji}].kind", j.kind, JOINT_KINDS)
        mem = list(j.members)
        if len(mem) < 2 or (j.kind == "scissor" and len(mem) != 2):
            raise ValueError(f"joints[{ji}] ({j.kind}) members must list {'two' if j.kind == 'scissor' else 'two or more'}"
                             f" (rod, node) pairs, got {mem!r}")
        ids = [node_id(r, k, f"joints[{ji}]") for r, k in mem]
        for m in ids[1:]:
            match_a.append(ids[0])
            match_b.append(m)
        if j.kind == "scissor":
            for dst, (r, k) in zip((sh_a, sh_b), mem):
                bef, aft = edges_at(r, k)
                dst[0].append(bef)
                dst[1].append(aft)
        if j.kind == "rigid":
            (r0_, k0_) = mem[0]
            b0, a0 = edges_at(r0_, k0_)
            e0 = a0 if a0 >= 0 else b0
            for r, k in mem[1:]:
                b1, a1 = edges_at(r, k)
                e1 = a1 if a1 >= 0 else b1
                rig_a.append(e0)
                rig_b.append(e1)
                rig_k.append(np.asarray(darboux(jnp.asarray(qref_arr[e0][None]), jnp.asarray(qref_arr[e1][None])))[0])

    load_node, load_force = [], []
    for li, ld in enumerate(loads):
        load_node.append(node_id(ld.rod, ld.node, f"loads[{li}]"))
        load_force.append(_arr(f"loads[{li}].force", ld.force, (3,)))

    torque_edge, torque_vec = [], []
    for ti, tq in enumerate(torques):
        if not isinstance(tq, Torque3):
            raise ValueError(f"torques[{ti}] must be a Torque3, got {tq!r}")
        node_id(tq.rod, tq.node, f"torques[{ti}]")
        before, after = edges_at(tq.rod, tq.node)
        if (before >= 0) == (after >= 0):
            raise ValueError(f"torques[{ti}] node must be an end of rod {tq.rod} (0 or {rods[tq.rod].n_elements}), "
                             f"got {tq.node}")
        torque_edge.append(after if after >= 0 else before)
        torque_vec.append(_arr(f"torques[{ti}].torque", tq.torque, (3,)))

    f = lambda a, shape: jnp.asarray(np.asarray(a, float).reshape(shape))  # noqa: E731
    i = lambda a: tuple(int(v) for v in np.asarray(a, int).reshape(-1))  # noqa: E731
    return SpatialModel(
        n_rods=len(rods), n_edges=E, h=f(h, (-1,)), q_ref=f(qref, (-1, 4)), x0_ref=f(x0, (-1, 3)),
        fixed_q=f(fixed_q, (-1, 4)), node_rod=i(node_rod), node_lo=i(node_lo), node_hi=i(node_hi),
        edge_lo=i(edge_lo), edge_hi=i(edge_hi), pair_a=i(pa), pair_b=i(pb), pair_len=f(plen, (-1,)),
        pair_B=f(pB, (-1,)), pair_C=f(pC, (-1,)), pair_k0=f(pk, (-1, 3)) if any_k0 else None,
        weight=f(w, (-1,)) if any_w else None, load_node=i(load_node),
        load_force=f(load_force, (-1, 3)) if load_node else None,
        torque_edge=i(torque_edge), torque=f(torque_vec, (-1, 3)) if torque_edge else None,
        fix_node=i(fix_node), fix_dir=f(fix_dir, (-1, 3)), fix_val=f(fix_val, (-1,)),
        match_a=i(match_a), match_b=i(match_b), share_a=(i(sh_a[0]), i(sh_a[1])), share_b=(i(sh_b[0]), i(sh_b[1])),
        rigid_a=i(rig_a), rigid_b=i(rig_b), rigid_k=f(rig_k, (-1, 3)),
    )


def initial_guess(model: SpatialModel):
    """The layout: starts at the first layout points, frames at the layout frames (and zero
    axial strains with declared stretching)."""
    return jnp.concatenate([model.x0_ref.ravel(), jnp.zeros(model.n_x - 3 * model.n_rods, model.h.dtype)])

