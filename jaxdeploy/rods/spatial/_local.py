"""The sparse KKT matrix of the maximal-coordinate spatial network, assembled from local derivatives.

The residual of :func:`jaxdeploy.rods.spatial._sparse.ext_residual` is the gradient of one scalar,
the scaled Lagrangian ``L(y) = U / s + mu . closure + lambda . c`` over ``y = (X, phi, mu,
lambda)`` (without a declared contact), so its Jacobian is the Hessian of ``L``, a sum over
small terms, each reading a few entries of ``y``:

- a bending/twist pair ``(B (k1^2 + k2^2) + C k3^2) / (2 l s)``: the two frames' Cayley vectors (6
  unknowns; a clamp's fixed frame reads a constant, its entries are dropped);
- a closure ``mu_e . (-h_e d3(q_e))``: ``phi_e`` and ``mu_e`` (6); its ``mu . (X_hi - X_lo)`` part,
  the fixed components ``lambda (n . X - n . p)`` and the joint positions ``lambda . (X_a - X_b)``
  are linear in each factor: constant entries (``+-1``, ``n``), written directly;
- a scissor joint's two normal constraints: the (up to four) edges at its node and its two
  multipliers (14); a rigid joint: two edges and three multipliers (9);
- gravity, point loads and end torques are linear in ``y``: no entry.

Each group's Hessians come from one ``vmap(jax.hessian(term))`` over stacked local unknowns
(gathered by NumPy index arrays computed once per topology on the host) and are summed into the
fixed pattern's value array (:func:`jaxdeploy.rods.spatial._sparse.spatial_kkt_pattern`) by one
scatter-add with precomputed positions. The traced graph is one small function per group,
whatever the number of elements. Exact (the same numbers as the coloured products to round-off;
``tests/test_spatial_local.py``). Measured (``benchmarks/PROFILE_gridshell.md``, hemisphere
gridshell): per Jacobian 8.7 ms against 15 ms for the coloured products at N = 8 (7,575
unknowns), 36 ms against 134 ms at N = 16 (29,923), but 9.2 s of compilation against 7.6 s, so
the sparse solve uses it from ``LOCAL_JACOBIAN_MIN_UNKNOWNS`` unknowns on
(:mod:`jaxdeploy.rods.spatial._solve`) or when asked.

Covered: the models whose :attr:`~jaxdeploy.rods.spatial.SpatialModel.effects` are among
:data:`LOCAL_EFFECTS` and whose extended system is the one above (:func:`supports`); any
other (a declared contact, whose complementarity rows are no gradient, or an effect this
module does not know) keeps the coloured products.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from jaxdeploy.rods.spatial import _sparse as S
from jaxdeploy.rods.spatial._frames import cayley, darboux, directors, qmul
from jaxdeploy.rods.spatial._model import SpatialModel

__all__ = ["LOCAL_EFFECTS", "supports", "kkt_values"]

#: Effects whose terms this module assembles (everything else falls back to coloured products).
LOCAL_EFFECTS = frozenset({"bending", "twist", "natural_curvature", "gravity", "point_loads", "end_torques"})

_CACHE: dict = {}


def supports(model: SpatialModel) -> bool:
    """The model's KKT matrix is assembled here: no contact, only :data:`LOCAL_EFFECTS`, and the
    extended system is ``(X, phi, mu, lambda)`` exactly."""
    n = 3 * model.n_nodes + 6 * model.n_edges + model.n_constraints
    return model.contact is None and set(model.effects) <= LOCAL_EFFECTS and S.n_ext(model) == n


# --- local terms (scalar functions of a few unknowns; p: per-term parameters) ----------------

def _frame(phi, qref):
    return qmul(cayley(phi), qref)


def _pair_term(z, p):
    qa, qb = _frame(z[0:3], p["qa"]), _frame(z[3:6], p["qb"])
    k = darboux(qa, qb) - p["len"] * p["k0"]
    return (p["B"] * (k[0] ** 2 + k[1] ** 2) + p["C"] * k[2] ** 2) / (2 * p["len"]) / p["s"]


def _closure_term(z, p):
    d3 = directors(_frame(z[0:3], p["q"]))[2]
    return -p["h"] * jnp.dot(z[3:6], d3)


def _scissor_term(z, p):
    q = _frame(z[:12].reshape(4, 3), p["q"])  # edges: before/after of A, before/after of B
    d1, _, d3 = directors(q)
    w = p["mask"][:, None]
    n_a, t_a = jnp.sum((w * d1)[:2], 0), jnp.sum((w * d3)[:2], 0)
    n_b, t_b = jnp.sum((w * d1)[2:], 0), jnp.sum((w * d3)[2:], 0)
    c1 = jnp.dot(n_a, t_b) / jnp.sqrt(jnp.sum(n_a**2) * jnp.sum(t_b**2))
    c2 = jnp.dot(n_b, t_a) / jnp.sqrt(jnp.sum(n_b**2) * jnp.sum(t_a**2))
    return z[12] * c1 + z[13] * c2


def _rigid_term(z, p):
    k = darboux(_frame(z[0:3], p["qa"]), _frame(z[3:6], p["qb"]))
    return jnp.dot(z[6:9], k)


_TERMS = {"pair": _pair_term, "closure": _closure_term, "scissor": _scissor_term, "rigid": _rigid_term}


# --- host-side layout, once per topology -------------------------------------------------------

def _layout(model: SpatialModel):
    """Local unknown indices per group (``n`` = a constant slot), their positions in the
    pattern's value array (``nnz`` = dropped) and the positions of the constant entries."""
    key = jax.tree_util.tree_structure(model)
    if key in _CACHE:
        return _CACHE[key]
    pattern = S.spatial_kkt_pattern(model)
    n, nnz = pattern.n, pattern.nnz
    Nn, E = model.n_nodes, model.n_edges
    o_phi, o_mu, o_lam = 3 * Nn, 3 * Nn + 3 * E, 3 * Nn + 6 * E
    keys = pattern.rows.astype(np.int64) * n + pattern.cols

    def where(r, c):
        """Pattern positions of entries (r, c) (``nnz`` for a constant slot or an entry outside)."""
        r, c = np.asarray(r, np.int64), np.asarray(c, np.int64)
        k = r * n + c
        i = np.minimum(np.searchsorted(keys, k), nnz - 1)
        ok = (r < n) & (c < n) & (keys[i] == k)
        return np.where(ok, i, nnz).astype(np.int32)

    def phi_of(e):  # (T,) edge ids (>= E or < 0: constant) -> (T, 3)
        e = np.asarray(e, np.int64)
        real = (e >= 0) & (e < E)
        return np.where(real[:, None], o_phi + 3 * np.where(real, e, 0)[:, None] + np.arange(3), n)

    groups = {}
    pa, pb = np.asarray(model.pair_a, np.int64), np.asarray(model.pair_b, np.int64)
    groups["pair"] = np.concatenate([phi_of(pa), phi_of(pb)], axis=1)
    e = np.arange(E)
    groups["closure"] = np.concatenate([phi_of(e), o_mu + 3 * e[:, None] + np.arange(3)], axis=1)
    n_fix, n_match = len(model.fix_node), 3 * len(model.match_a)
    n_sh = len(model.share_a[0])
    if n_sh:
        o_sh = o_lam + n_fix + n_match
        j = np.arange(n_sh)
        edges = [phi_of(v) for v in (*model.share_a, *model.share_b)]
        groups["scissor"] = np.concatenate(edges + [(o_sh + j)[:, None], (o_sh + n_sh + j)[:, None]], axis=1)
    if len(model.rigid_a):
        o_rg = o_lam + n_fix + n_match + 2 * n_sh
        j = np.arange(len(model.rigid_a))
        groups["rigid"] = np.concatenate([phi_of(model.rigid_a), phi_of(model.rigid_b),
                                          o_rg + 3 * j[:, None] + np.arange(3)], axis=1)
    scatter = {g: where(np.repeat(ix, ix.shape[1], axis=1), np.tile(ix, (1, ix.shape[1]))).ravel()
               for g, ix in groups.items()}
    # constant entries: closure X columns (+1 at hi, -1 at lo), joint positions (+1 a, -1 b)
    mu = (o_mu + 3 * e[:, None] + np.arange(3)).ravel()
    lo = (3 * np.asarray(model.edge_lo, np.int64)[:, None] + np.arange(3)).ravel()
    hi = (3 * np.asarray(model.edge_hi, np.int64)[:, None] + np.arange(3)).ravel()
    rows, cols, sign = [mu, mu], [hi, lo], [np.ones(3 * E), -np.ones(3 * E)]
    if n_match:
        lam = o_lam + n_fix + np.arange(n_match)
        a = (3 * np.asarray(model.match_a, np.int64)[:, None] + np.arange(3)).ravel()
        b = (3 * np.asarray(model.match_b, np.int64)[:, None] + np.arange(3)).ravel()
        rows += [lam, lam]
        cols += [a, b]
        sign += [np.ones(n_match), -np.ones(n_match)]
    r, c, v = np.concatenate(rows), np.concatenate(cols), np.concatenate(sign)
    const = np.zeros(nnz + 1)
    np.add.at(const, where(r, c), v)
    np.add.at(const, where(c, r), v)
    # fixed components: lambda_i n_i . X_k, values from the model's fix_dir (a leaf)
    fix_lam = o_lam + np.arange(n_fix)
    fix_x = 3 * np.asarray(model.fix_node, np.int64)[:, None] + np.arange(3)
    fix_pos = (where(np.repeat(fix_lam[:, None], 3, 1), fix_x), where(fix_x, np.repeat(fix_lam[:, None], 3, 1)))
    out = dict(groups=groups, scatter=scatter, const=const[:nnz], fix_pos=fix_pos, nnz=nnz, n=n)
    _CACHE[key] = out
    return out


def _params(model: SpatialModel):
    """Per-term parameters (leaves of the model: traced, so new lengths or stiffnesses reuse
    the compiled code)."""
    E = model.n_edges
    allq = jnp.concatenate([model.q_ref, model.fixed_q])
    pa, pb = np.asarray(model.pair_a), np.asarray(model.pair_b)
    k0 = jnp.zeros((len(pa), 3), model.h.dtype) if model.pair_k0 is None else model.pair_k0
    s = S.energy_scale(model)
    P = {"pair": dict(qa=allq[pa], qb=allq[pb], len=model.pair_len, B=model.pair_B, C=model.pair_C, k0=k0,
                      s=jnp.broadcast_to(s, model.pair_len.shape)),
         "closure": dict(q=model.q_ref, h=model.h)}
    if len(model.share_a[0]):
        e = np.stack([np.asarray(v) for v in (*model.share_a, *model.share_b)], axis=1)  # (J, 4)
        P["scissor"] = dict(q=model.q_ref[np.clip(e, 0, E - 1)], mask=jnp.asarray((e >= 0).astype(float)))
    if len(model.rigid_a):
        P["rigid"] = dict(qa=model.q_ref[np.asarray(model.rigid_a)], qb=model.q_ref[np.asarray(model.rigid_b)])
    return P


def kkt_values(y, model: SpatialModel):
    """Values (nnz,) of the KKT Jacobian of ``ext_residual`` at ``y`` in the order of
    :func:`~jaxdeploy.rods.spatial._sparse.spatial_kkt_pattern` (module docstring; only for
    models with :func:`supports`)."""
    lay = _layout(model)
    P = _params(model)
    ypad = jnp.concatenate([y, jnp.zeros((1,), y.dtype)])
    vals = jnp.zeros((lay["nnz"] + 1,), y.dtype)
    for g, ix in lay["groups"].items():
        Hs = jax.vmap(jax.hessian(_TERMS[g]))(ypad[ix], P[g])
        vals = vals.at[lay["scatter"][g]].add(Hs.reshape(-1))
    d = model.fix_dir.astype(y.dtype)
    vals = vals.at[lay["fix_pos"][0].ravel()].add(d.ravel()).at[lay["fix_pos"][1].ravel()].add(d.ravel())
    return vals[: lay["nnz"]] + jnp.asarray(lay["const"], y.dtype)
