"""The discrete spatial rod network: unknowns, reconstruction, energies and constraints.

Discretisation (reduced coordinates, exactly inextensible and unshearable). Rod ``r`` is a
chain of straight edges ``e`` of fixed length ``h_e`` whose material frames ``q_e`` (unit
quaternions) are the unknowns, as Cayley vectors ``phi_e`` relative to the layout frame:
``q_e = cayley(phi_e) q_ref_e``. Its nodes are ``x_k = x_0 + sum_{e<k} h_e d3(q_e)`` with
the start ``x_0`` a further unknown, so every edge keeps its length and every tangent is
the frame's ``d3`` by construction (axial strain zero to rounding; reported).

Elastic energy (``docs/theory/gridshells.md#spatial-rods``), a sum over *pairs* of frames ``(a, b)`` at dual length
``l`` (consecutive edges of a rod, ``l = (h_a + h_b) / 2``; a clamp's fixed frame and its edge,
``l = h / 2``): ``U = sum (1 / 2 l) [B (k1^2 + k2^2) + C k3^2]`` with ``k = darboux(q_a, q_b) -
l kappa0`` (rad; ``kappa0`` the natural Darboux vector in material components, 1/m). Gravity
(declared by a weight per length ``w``, N/m, along -z): ``sum_e w_e h_e z_mid,e``. Dead point
loads ``F`` at nodes: ``-F . x``. End torques ``M`` (N m) on an end edge ``e``: ``-M . phi_e``,
the couple conjugate to the edge's Cayley vector from its layout frame (a *semi-tangential*
torque, conservative; see :func:`torque_energy`). Each term is a small pure function over index arrays.

Constraints ``c(x) = 0`` (Lagrange multipliers in the solve): fixed node components
(``n . x_k = n . p`` for the fixed directions ``n`` of a support), coinciding nodes (ball,
scissor and rigid joints), shared normals (scissor: ``d1_A . t_B = d1_B . t_A = 0`` with the
node's mean tangent ``t`` and mean ``d1`` over its two edges, so both rods' ``d1`` lie along
the common normal ``t_A x t_B``) and a fixed relative frame (rigid joint: the Darboux
vector between the two rods' edges keeps its layout value). Declared contact (``contact``, a
``ContactSet3``) adds inequalities ``g(X) <= 0`` on the node positions
(:mod:`jaxdeploy.rods.spatial._contact`, ``docs/theory/contact.md``).
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from jaxdeploy._deprecate import model_first
from jaxdeploy.rods.spatial._frames import cayley, darboux, directors, qmul
from jaxdeploy.rods.spatial._stretch import stretch_energy

def ix(t):
    """Index array from a static (hashable) tuple of ints."""
    return np.asarray(t, dtype=int).reshape(-1)


__all__ = ["SpatialModel", "pair_energy", "gravity_energy", "load_energy", "torque_energy", "unpack", "frames",
           "nodes", "stretches", "edge_lengths", "pair_lengths", "energy", "energy_of", "constraints", "constraints_of", "axial_strain", "edge_strain"]


class SpatialModel(eqx.Module):
    """Assembled spatial rod network (see module docstring). Built by
    :func:`jaxdeploy.rods.spatial.assemble`; every number is a leaf (lengths, stiffnesses,
    loads, support positions: new values do not recompile), index arrays are static."""

    n_rods: int = eqx.field(static=True)
    n_edges: int = eqx.field(static=True)
    h: jnp.ndarray  # (E,) edge lengths, m
    q_ref: jnp.ndarray  # (E, 4) layout frames
    x0_ref: jnp.ndarray  # (R, 3) layout starts, m
    fixed_q: jnp.ndarray  # (F, 4) clamp frames
    # node reconstruction: x_k = x0[rod] + C[hi] - C[lo], C = [0, cumsum(h d3)]
    node_rod: tuple = eqx.field(static=True)
    node_lo: tuple = eqx.field(static=True)
    node_hi: tuple = eqx.field(static=True)
    edge_lo: tuple = eqx.field(static=True)  # node ids at the two ends of every edge
    edge_hi: tuple = eqx.field(static=True)
    # bending / twist pairs over frames [edges; fixed]
    pair_a: tuple = eqx.field(static=True)
    pair_b: tuple = eqx.field(static=True)
    pair_len: jnp.ndarray
    pair_B: jnp.ndarray
    pair_C: jnp.ndarray
    pair_k0: jnp.ndarray | None
    # effects
    weight: jnp.ndarray | None  # (E,) N/m along -z; None: no gravity term
    load_node: tuple = eqx.field(static=True)
    load_force: jnp.ndarray | None = None
    torque_edge: tuple = eqx.field(static=True, default=())  # edges carrying an end torque
    torque: jnp.ndarray | None = None  # (T, 3) N m, lab components
    # constraints
    fix_node: tuple = eqx.field(static=True, default=None)
    fix_dir: jnp.ndarray | None = None
    fix_val: jnp.ndarray | None = None
    match_a: tuple = eqx.field(static=True, default=None)
    match_b: tuple = eqx.field(static=True, default=None)
    share_a: tuple = eqx.field(static=True, default=None)  # (edges before, edges after) of rod A's node
    share_b: tuple = eqx.field(static=True, default=None)
    rigid_a: tuple = eqx.field(static=True, default=None)
    rigid_b: tuple = eqx.field(static=True, default=None)
    rigid_k: jnp.ndarray | None = None
    # declared contact (a ContactSet3, jaxdeploy.rods.spatial._contact; None: not compiled)
    contact: object | None = None
    # declared stretching (jaxdeploy.rods.spatial._stretch; None: inextensible, not compiled)
    axial_EA: jnp.ndarray | None = None  # (E,) N

    @property
    def n_x(self) -> int:
        return 3 * self.n_rods + 3 * self.n_edges + (0 if self.axial_EA is None else self.n_edges)

    @property
    def n_constraints(self) -> int:
        return (len(self.fix_node) + 3 * len(self.match_a) + 2 * len(self.share_a[0]) + 3 * len(self.rigid_a))

    @property
    def effects(self) -> tuple:
        """The declared effects compiled into the energy."""
        out = ["bending", "twist"]
        if self.pair_k0 is not None:
            out.append("natural_curvature")
        if self.weight is not None:
            out.append("gravity")
        if len(self.load_node):
            out.append("point_loads")
        if len(self.torque_edge):
            out.append("end_torques")
        if self.contact is not None:
            out.append("contact")
        if self.axial_EA is not None:
            out.append("stretching")
        return tuple(out)

    @property
    def n_contacts(self) -> int:
        """Contact candidates (inequality rows; 0 without a declared contact)."""
        return 0 if self.contact is None else self.contact.n

    @property
    def n_nodes(self) -> int:
        return len(self.node_rod)

    @property
    def needs_nodes(self) -> bool:
        """The energy has a term in the node positions (gravity or point loads)."""
        return self.weight is not None or bool(len(self.load_node))


def unpack(model: SpatialModel, x):
    """``(x0 (R, 3), phi (E, 3))`` from the unknown vector ``x`` (n_x,)."""
    R = model.n_rods
    return x[: 3 * R].reshape(R, 3), x[3 * R : 3 * R + 3 * model.n_edges].reshape(model.n_edges, 3)


def stretches(model: SpatialModel, x):
    """Axial strains ``eps`` (E,) of the unknowns (None: stretching not declared)."""
    return None if model.axial_EA is None else x[3 * model.n_rods + 3 * model.n_edges:]


def edge_lengths(model: SpatialModel, eps=None):
    """Current edge lengths ``h (1 + eps)`` (m); ``h`` without declared stretching."""
    return model.h if eps is None else model.h * (1.0 + eps)


def frames(model: SpatialModel, x):
    """Edge frames ``q (E, 4)``."""
    _, phi = unpack(model, x)
    return qmul(cayley(phi), model.q_ref)


def nodes(model: SpatialModel, x, q=None):
    """Node positions (n_nodes, 3), m."""
    x0, _ = unpack(model, x)
    if q is None:
        q = frames(model, x)
    t = directors(q)[2]
    h = edge_lengths(model, stretches(model, x))
    C = jnp.concatenate([jnp.zeros((1, 3), t.dtype), jnp.cumsum(h[:, None] * t, axis=0)])
    return x0[ix(model.node_rod)] + C[ix(model.node_hi)] - C[ix(model.node_lo)]


def pair_energy(qa, qb, length, B, C, k0=None):
    """Bending and twist energy (J) of frame pairs (module docstring)."""
    k = darboux(qa, qb)
    if k0 is not None:
        k = k - length[:, None] * k0
    return jnp.sum((B * (k[:, 0] ** 2 + k[:, 1] ** 2) + C * k[:, 2] ** 2) / (2 * length))


def gravity_energy(X, h, weight, node_lo_of_edge, node_hi_of_edge):
    """``sum w h z_mid`` (J): weight per length ``w`` (N/m) along -z."""
    zmid = 0.5 * (X[node_lo_of_edge, 2] + X[node_hi_of_edge, 2])
    return jnp.sum(weight * h * zmid)


def load_energy(X, node, force):
    """Potential of dead point loads, ``-sum F . x`` (J)."""
    return -jnp.sum(force * X[node])


def torque_energy(phi, edge, torque):
    """Potential (J) of end torques ``M`` (N m, lab components) on edges ``edge``: ``-sum M . phi_e``.

    ``phi_e`` is the Cayley (Gibbs) vector ``2 tan(theta / 2) n`` of the edge's rotation from
    its layout frame (``q_e = cayley(phi_e) q_ref_e``; the same in lab and material
    components, since a rotation fixes its axis). Its virtual work ``M . dphi`` is that of the
    moment ``m = M + (theta / 2) x M + O(theta^2)`` (Argyris, Comput. Methods Appl. Mech. Eng.
    32, 85, 1982: the moment conjugate to the semi-tangential rotation): a *semi-tangential*
    torque, whose vector turns by half the rotation of the end, and conservative by
    construction (the classical *axial* torque, whose vector stays fixed, is not)."""
    return -jnp.sum(torque * phi[edge])


def pair_lengths(model: SpatialModel, eps):
    """Current dual lengths (m) of the bending pairs with declared stretching: each pair's rest
    length times ``1 + eps`` of its edges (length-weighted mean of the two; a clamp pair's own
    edge), so that curvature is measured per current arclength (``docs/theory/stretching.md``)."""
    E = model.n_edges
    a, b = np.asarray(model.pair_a), np.asarray(model.pair_b)
    ea, eb = eps[np.minimum(a, E - 1)], eps[np.minimum(b, E - 1)]
    ha, hb = model.h[np.minimum(a, E - 1)], model.h[np.minimum(b, E - 1)]
    mean = jnp.where(a >= E, eb, jnp.where(b >= E, ea, (ha * ea + hb * eb) / (ha + hb)))
    return model.pair_len * (1.0 + mean)


def energy_of(model: SpatialModel, X, phi, q, eps=None):
    """Total potential energy (J) from node positions ``X`` (n_nodes, 3) m (``None`` when the
    model has no term in them), Cayley vectors ``phi`` (E, 3), frames ``q`` (E, 4) and, with
    declared stretching, axial strains ``eps`` (E,): only the declared terms are traced."""
    allq = jnp.concatenate([q, model.fixed_q])
    plen = model.pair_len if model.axial_EA is None else pair_lengths(model, eps)
    U = pair_energy(allq[ix(model.pair_a)], allq[ix(model.pair_b)], plen, model.pair_B, model.pair_C,
                    model.pair_k0)
    if model.weight is not None:
        U = U + gravity_energy(X, model.h, model.weight, ix(model.edge_lo), ix(model.edge_hi))
    if len(model.load_node):
        U = U + load_energy(X, ix(model.load_node), model.load_force)
    if len(model.torque_edge):
        U = U + torque_energy(phi, ix(model.torque_edge), model.torque)
    if model.axial_EA is not None:
        U = U + stretch_energy(model.h, model.axial_EA, eps)
    return U


def energy(model: SpatialModel, x):
    """Total potential energy (J) of the unknowns ``x``: only the declared terms are traced.
    Model first (the planar order); ``energy(x, model)`` still works (deprecated, warns once)."""
    model, x = model_first(model, x, SpatialModel, "jaxdeploy.rods.spatial.energy")
    q = frames(model, x)
    X = nodes(model, x, q) if model.needs_nodes else None
    return energy_of(model, X, unpack(model, x)[1], q, stretches(model, x))


def _node_frame(d1, d3, before, after):
    """Mean ``d1`` and tangent at nodes from the edges before/after (-1: none)."""
    b = np.asarray(before)
    a = np.asarray(after)
    def pick(d, idx):
        return jnp.where((idx >= 0)[:, None], d[np.maximum(idx, 0)], 0.0)
    return pick(d1, b) + pick(d1, a), pick(d3, b) + pick(d3, a)


def constraints(model: SpatialModel, x):
    """Constraint residuals ``c(x)`` (m for positions, dimensionless for frames). Model first
    (the planar order); ``constraints(x, model)`` still works (deprecated, warns once)."""
    model, x = model_first(model, x, SpatialModel, "jaxdeploy.rods.spatial.constraints")
    q = frames(model, x)
    return constraints_of(model, nodes(model, x, q), q)


def constraints_of(model: SpatialModel, X, q):
    """Constraint residuals from node positions ``X`` (n_nodes, 3) and frames ``q`` (E, 4), in
    the order fixed components, joint positions, scissor normals, rigid frames."""
    parts = []
    if len((model.fix_node)):
        parts.append(jnp.sum(model.fix_dir * X[ix(model.fix_node)], axis=1) - model.fix_val)
    if len((model.match_a)):
        parts.append((X[ix(model.match_a)] - X[ix(model.match_b)]).ravel())
    if len(model.share_a[0]):
        d1, _, d3 = directors(q)
        n_a, t_a = _node_frame(d1, d3, *(ix(v) for v in model.share_a))
        n_b, t_b = _node_frame(d1, d3, *(ix(v) for v in model.share_b))
        parts.append(jnp.sum(n_a * t_b, axis=1) / jnp.sqrt(jnp.sum(n_a**2, 1) * jnp.sum(t_b**2, 1)))
        parts.append(jnp.sum(n_b * t_a, axis=1) / jnp.sqrt(jnp.sum(n_b**2, 1) * jnp.sum(t_a**2, 1)))
    if len((model.rigid_a)):
        parts.append((darboux(q[ix(model.rigid_a)], q[ix(model.rigid_b)]) - model.rigid_k).ravel())
    if not parts:
        return jnp.zeros((0,), q.dtype)
    return jnp.concatenate(parts)


def edge_strain(model: SpatialModel, X):
    """Largest ``| |x_{k+1} - x_k| / h - 1 |`` over the edges of node positions ``X`` (dimensionless)."""
    return jnp.max(jnp.abs(jnp.linalg.norm(X[ix(model.edge_hi)] - X[ix(model.edge_lo)], axis=1) / model.h - 1.0))


def axial_strain(model: SpatialModel, x):
    """Largest ``| |x_{k+1} - x_k| / h - 1 |`` over the edges (dimensionless; zero to rounding)."""
    return edge_strain(model, nodes(model, x))
