"""Sparse KKT Newton for spatial rod networks: maximal coordinates, stencil pattern, KLU / SuperLU.

Why new unknowns. In the reduced coordinates of :mod:`jaxdeploy.rods.spatial._model` (a start
per rod and a frame per edge, nodes reconstructed by a running sum) a node's position
depends on every frame before it on its rod, so every joint or support constraint is a dense
row over a rod prefix and the KKT matrix of a gridshell has dense blocks per rod (the dense
path's ``O(n^3)``). Here the Newton iteration runs on *maximal* coordinates instead: every
node position ``X_k`` (m) and every edge's Cayley vector ``phi_e`` are unknowns, tied by the
closure constraints

    X[hi(e)] - X[lo(e)] - h_e d3(q_e) = 0        (3 per edge, multipliers mu_e),

next to the model's own constraints ``c(X, q) = 0`` (multipliers ``lambda``), on the same
energy (:func:`jaxdeploy.rods.spatial.energy_of`). Every term is now local: the KKT matrix
has ``O(1)`` entries per row (below), and its equilibria are those of the reduced system
(the closure constraints parametrise exactly the reduced configurations; the model's
multipliers are the same numbers). Inextensibility holds to the closure residual: the
largest axial strain is reported (``edge_strain`` of the solved ``X``; ``<= 1e-8`` whenever
the solve converged, since the closure rows are part of the residual).

Scaling: the Lagrangian is divided by the stiffness scale ``s = max(B / l)`` over the bending
pairs (J), so the residual's force and moment rows are ``O(1)`` and one tolerance serves
every scene; multipliers are returned in physical units (times ``s``).

Sparsity pattern (:func:`spatial_kkt_pattern`), read off the stencil of each term, with the
unknowns ordered ``[X (3 n_nodes), phi (3 E), mu (3 E), lambda (m)]``:

- Hessian: a 3 x 3 block per edge (closure, twist/bending self terms); bending pairs couple
  ``phi_a, phi_b`` (a clamp's fixed frame couples nothing new); a scissor joint's two
  normal constraints couple the frames of the (up to four) edges at its node; a rigid
  joint the two edges it ties. Node positions enter only linearly (gravity, loads, every
  constraint), so they add no Hessian entry, except through a declared contact (below).
- Closure row ``(e, c)``: component ``c`` of ``X[lo(e)]`` and ``X[hi(e)]``, and ``phi_e``;
  fixed components: one node; joint positions: one component of two nodes; scissor rows: the four edges' frames; rigid rows: two frames.
- Declared contact (multipliers last): each candidate's row against the coordinates of the
  nodes its gap reads (3 for node-segment, 4 for segment-segment, 1 for a plane), and their
  Hessian block (the gaps are nonlinear in the nodes).

The pattern is coloured and factored by :mod:`jaxdeploy.rods.core.sparse` (``Pattern``,
``SparseKLU``: KLU inside ``jit`` for small systems, SciPy SuperLU through a callback for
large ones; its transposed solve serves the implicit adjoint), the Newton iteration is the
planar solver's :class:`jaxdeploy.rods.planar.solve.DampedNewton`, and the stability verdict comes
from the inertia of the KKT factorisation (:func:`jaxdeploy.rods.core.sparse.inertia_verdict`).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from jaxdeploy.rods.core.sparse import Pattern, make_pattern
from jaxdeploy.rods.spatial import _contact as C
from jaxdeploy.rods.spatial._frames import cayley, directors, qmul
from jaxdeploy.rods.spatial._model import SpatialModel, constraints_of, edge_lengths, energy_of, ix

__all__ = ["n_ext", "n_ext_primal", "energy_scale", "to_extended", "from_extended", "contact_multipliers", "ext_strains",
           "ext_residual", "spatial_kkt_pattern"]

_CACHE: dict = {}


def n_ext_primal(model: SpatialModel) -> int:
    """Primal unknowns of the maximal coordinates: ``3 n_nodes + 3 E`` (``+ E`` axial strains
    with declared stretching)."""
    return 3 * model.n_nodes + 3 * model.n_edges + _n_eps(model)


def _n_eps(model):
    return 0 if model.axial_EA is None else model.n_edges


def n_ext(model: SpatialModel) -> int:
    """Unknowns plus multipliers of the maximal-coordinate KKT system (contact multipliers last)."""
    return n_ext_primal(model) + 3 * model.n_edges + model.n_constraints + model.n_contacts


def energy_scale(model: SpatialModel):
    """``s = max(B / l)`` over the bending pairs (J): the unit of the scaled Lagrangian
    (gradient-stopped: the equilibrium does not depend on it)."""
    return jax.lax.stop_gradient(jnp.max(model.pair_B / model.pair_len))


def _split(model, y):
    Nn, E = model.n_nodes, model.n_edges
    o1, o2 = 3 * Nn, 3 * Nn + 3 * E
    o3 = o2 + _n_eps(model) + 3 * E
    o4 = o3 + model.n_constraints
    o2 = o2 + _n_eps(model)  # mu starts after the axial strains (ext_strains)
    return (y[:o1].reshape(Nn, 3), y[o1:o1 + 3 * E].reshape(E, 3), y[o2:o3].reshape(E, 3), y[o3:o4],
            y[o4:])


def ext_strains(model: SpatialModel, y):
    """Axial strains (E,) of a maximal-coordinate vector (None: stretching not declared)."""
    if model.axial_EA is None:
        return None
    o = 3 * model.n_nodes + 3 * model.n_edges
    return y[o:o + model.n_edges]


def closure(model: SpatialModel, X, q, eps=None):
    """``X[hi] - X[lo] - h (1 + eps) d3(q)`` (E, 3) m: zero on every reduced configuration
    (``eps`` the declared axial strains; None: inextensible)."""
    d3 = directors(q)[2]
    return X[ix(model.edge_hi)] - X[ix(model.edge_lo)] - edge_lengths(model, eps)[:, None] * d3


def ext_residual(y, model: SpatialModel):
    """KKT residual of the scaled Lagrangian ``U / s + mu . closure + lambda . c`` in the
    maximal coordinates ``y = (X, phi, mu, lambda)`` (module docstring)."""
    X, phi, mu, lam, mu_c = _split(model, y)
    eps = ext_strains(model, y)
    s = energy_scale(model)

    def lagrangian(X, phi, eps):
        q = qmul(cayley(phi), model.q_ref)
        out = (energy_of(model, X, phi, q, eps) / s + jnp.sum(mu * closure(model, X, q, eps))
               + jnp.dot(lam, constraints_of(model, X, q)))
        if model.contact is not None:
            out = out + C.contact_lagrangian(model, X, mu_c) / s
        return out

    gX, gphi, geps = jax.grad(lagrangian, argnums=(0, 1, 2))(X, phi, eps)
    q = qmul(cayley(phi), model.q_ref)
    parts = [gX.ravel(), gphi.ravel(), *([] if eps is None else [geps]), closure(model, X, q, eps).ravel(),
             constraints_of(model, X, q)]
    if model.contact is not None:
        parts.append(C.contact_fb_rows(model, X, mu_c))
    return jnp.concatenate(parts)


def to_extended(model: SpatialModel, x, lam, X, mu_c=None):
    """Maximal-coordinate vector from reduced unknowns ``x``, physical multipliers ``lam``, the
    nodes ``X`` they give and the contact multipliers ``mu_c`` (dimensionless; zero when None)
    (closure multipliers start at zero: the residual is linear in them)."""
    phi = x[3 * model.n_rods:]  # Cayley vectors, then any axial strains (the same order here)
    mu_c = jnp.zeros(model.n_contacts, x.dtype) if mu_c is None else mu_c
    return jnp.concatenate([X.ravel(), phi, jnp.zeros(3 * model.n_edges, x.dtype), lam / energy_scale(model), mu_c])


def from_extended(model: SpatialModel, y):
    """``(x, lam, X, phi)``: reduced unknowns (rod starts and Cayley vectors), physical
    multipliers, nodes (n_nodes, 3) and Cayley vectors (E, 3) of a maximal-coordinate vector
    (the contact multipliers: :func:`contact_multipliers`)."""
    X, phi, _, lam, _ = _split(model, y)
    starts = np.asarray([k for k in range(model.n_nodes) if k == 0 or model.node_rod[k] != model.node_rod[k - 1]])
    eps = ext_strains(model, y)
    x = jnp.concatenate([X[starts].ravel(), phi.ravel(), *([] if eps is None else [eps])])
    return x, lam * energy_scale(model), X, phi


def contact_multipliers(model: SpatialModel, y):
    """The contact multipliers (dimensionless, force over ``F_ref``) of a maximal-coordinate vector."""
    return _split(model, y)[4]


def spatial_kkt_pattern(model: SpatialModel) -> Pattern:
    """The :class:`~jaxdeploy.rods.core.sparse.Pattern` of :func:`ext_residual`'s Jacobian (module
    docstring; cached per topology). A superset of the structural nonzeros at every state
    (tested against the dense Jacobian on random scenes in ``tests/test_spatial_sparse.py``)."""
    key = jax.tree_util.tree_structure(model)
    if key in _CACHE:
        return _CACHE[key]
    Nn, E = model.n_nodes, model.n_edges
    ne = _n_eps(model)
    o_phi, o_eps, o_mu, o_lam = 3 * Nn, 3 * Nn + 3 * E, 3 * Nn + 3 * E + ne, 3 * Nn + 6 * E + ne
    o_c = o_lam + model.n_constraints
    n = o_c + model.n_contacts
    R, C = [], []

    def block(rows, cols):
        rows, cols = np.asarray(rows, np.int64).ravel(), np.asarray(cols, np.int64).ravel()
        R.append(np.repeat(rows, cols.size))
        C.append(np.tile(cols, rows.size))

    def sym(rows, cols):
        block(rows, cols)
        block(cols, rows)

    Xi = lambda k: 3 * np.asarray(k, np.int64)[..., None] + np.arange(3)  # noqa: E731
    Pi = lambda e: o_phi + 3 * np.asarray(e, np.int64)[..., None] + np.arange(3)  # noqa: E731

    # Hessian: a 3 x 3 block per edge; bending pairs between edges (vectorised by pair)
    e = np.arange(E)
    blk = Pi(e)  # (E, 3)
    R.append(np.repeat(blk, 3, axis=1).ravel())
    C.append(np.tile(blk, (1, 3)).ravel())
    pa, pb = np.asarray(model.pair_a, np.int64), np.asarray(model.pair_b, np.int64)
    both = (pa < E) & (pb < E)
    A, B = Pi(pa[both]), Pi(pb[both])
    for U, W in ((A, B), (B, A)):
        R.append(np.repeat(U, 3, axis=1).ravel())
        C.append(np.tile(W, (1, 3)).ravel())
    # closure rows (component c of edge e): X[lo, c], X[hi, c], phi_e
    lo, hi = np.asarray(model.edge_lo, np.int64), np.asarray(model.edge_hi, np.int64)
    mu = (o_mu + 3 * e[:, None] + np.arange(3)).ravel()  # (3E,)
    xcols = np.stack([Xi(lo), Xi(hi)], axis=-1).reshape(-1, 2)  # (3E, 2): same component
    cols = np.concatenate([xcols, np.repeat(Pi(e), 3, axis=0)], axis=1)  # (3E, 5)
    if ne:  # declared stretching: the strain's own (diagonal) Hessian entry and the closure rows
        ecol = np.repeat(o_eps + e, 3)[:, None]
        cols = np.concatenate([cols, ecol], axis=1)  # (3E, 6)
        R.append(o_eps + e)
        C.append(o_eps + e)
        ep = np.repeat(o_eps + e, 3)  # mu . closure couples eps_e with phi_e
        R.extend([ep, Pi(e).ravel()])
        C.extend([Pi(e).ravel(), ep])
        # bending on the current dual lengths couples a pair's strains and frames
        pa_, pb_ = np.asarray(model.pair_a, np.int64), np.asarray(model.pair_b, np.int64)
        for a_, b_ in zip(pa_[(pa_ < E) & (pb_ < E)], pb_[(pa_ < E) & (pb_ < E)]):
            s_ = np.concatenate([Pi(a_), Pi(b_), [o_eps + a_, o_eps + b_]])
            block(s_, s_)
    R.append(np.repeat(mu, cols.shape[1]))
    C.append(cols.ravel())
    R.append(cols.ravel())
    C.append(np.repeat(mu, cols.shape[1]))
    # model constraints, in constraints_of's order
    row = o_lam
    for k in model.fix_node:
        sym([row], Xi(k))
        row += 1
    for a, b in zip(model.match_a, model.match_b):
        for c in range(3):  # component c of X[a] - X[b]
            sym([row + c], [3 * a + c, 3 * b + c])
        row += 3
    n_sh = len(model.share_a[0])
    for j in range(n_sh):
        edges = [v[j] for v in (*model.share_a, *model.share_b) if v[j] >= 0]
        s = Pi(edges).ravel()
        block(s, s)
        sym([row + j, row + n_sh + j], s)
    row += 2 * n_sh
    for a, b in zip(model.rigid_a, model.rigid_b):
        s = np.concatenate([Pi(a), Pi(b)])
        block(s, s)
        sym(row + np.arange(3), s)
        row += 3
    assert row == o_c, (row, o_c)
    if model.contact is not None:  # a gap couples the nodes it reads (Hessian) and its row
        cs = model.contact
        lo_, hi_ = np.asarray(model.edge_lo, np.int64), np.asarray(model.edge_hi, np.int64)
        reads = ([[p, lo_[e], hi_[e]] for p, e in zip(cs.pair_node, cs.pair_edge)]
                 + [[lo_[a], hi_[a], lo_[b], hi_[b]] for a, b in zip(cs.seg_a, cs.seg_b)]
                 + [[p] for p in cs.plane_node])
        for i, nd in enumerate(reads):
            xs = Xi(np.asarray(nd)).ravel()
            block(xs, xs)
            sym([o_c + i], xs)
        row = n
    assert row == n, (row, n)
    p = make_pattern(np.concatenate(R), np.concatenate(C), n, dense_row=n)
    _CACHE[key] = p
    return p
