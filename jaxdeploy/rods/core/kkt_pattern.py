"""Sparsity pattern of the KKT Jacobian of a planar rod :class:`~jaxdeploy.rods.planar.discrete.Model`.

Read off the stencil of every term in :mod:`jaxdeploy.rods.planar.discrete` (reduced coordinates:
angles ``theta[e, k]``, element origins, joint angles ``phi``, slider fractions ``sigma``;
then multipliers ``lam`` and tie multipliers ``mu``). With ``K = [[H, A^T, G^T], [A, 0, 0],
[D_g G, 0, D_mu]]``:

- ``H`` (Hessian of the Lagrangian): bending couples neighbouring angles of one element
  (tridiagonal); gravity, point loads and ``lam . x(point)`` are diagonal in the angles (a
  node is a sum of ``h (cos theta_k, sin theta_k)``, each term a function of one angle);
  angle springs couple an end angle and its joint angle; a slider couples its fraction with
  the angles of its element; a tie ``|x_a - x_b|^2`` couples every unknown of both points
  (a dense block: ties are few).
- ``A``: a point constraint at fraction ``f`` of element ``e`` depends on the angles
  ``k < f N`` of ``e`` and its origin (a dense row when ``f = 1``); an angle constraint on
  the two interpolated angles and its joint angle.

The pattern is a superset of the structural nonzeros at every state (tested against the
dense Jacobian on random scenes in ``tests/test_solve_sparse.py``).
"""

from __future__ import annotations

import numpy as np

from jaxdeploy.rods.planar.discrete import Model
from jaxdeploy.rods.core.sparse import Pattern, make_pattern

__all__ = ["kkt_pattern"]

_CACHE: dict = {}


def _point_support(model: Model, e: int, f: float):
    n, E = model.n, model.n_elements
    k = np.nonzero(np.clip(f * n - np.arange(n), 0.0, 1.0) > 0)[0]
    return np.concatenate([e * n + k, [E * n + 2 * e, E * n + 2 * e + 1]]).astype(np.int64)


def _element_support(model: Model, e: int):
    n, E = model.n, model.n_elements
    return np.concatenate([e * n + np.arange(n), [E * n + 2 * e, E * n + 2 * e + 1]]).astype(np.int64)


def _angle_support(model: Model, e: int, f: float):
    n = model.n
    u = np.clip(f * n - 0.5, 0.0, n - 1)
    k = np.nonzero(np.maximum(0.0, 1.0 - np.abs(u - np.arange(n))) > 0)[0]
    return (e * n + k).astype(np.int64)


def kkt_pattern(model: Model) -> Pattern:
    """The :class:`~jaxdeploy.rods.core.sparse.Pattern` of ``model``'s KKT Jacobian (cached per topology)."""
    import jax

    key = jax.tree_util.tree_structure(model)
    if key in _CACHE:
        return _CACHE[key]
    E, n = model.n_elements, model.n
    nq, ne = model.n_q, model.n_eq
    phi0 = E * n + 2 * E
    sig0 = phi0 + model.n_phi
    R, C = [], []

    def block(rows, cols):
        rows, cols = np.asarray(rows, np.int64), np.asarray(cols, np.int64)
        R.append(np.repeat(rows, cols.size))
        C.append(np.tile(cols, rows.size))

    def sym(rows, cols):
        block(rows, cols)
        block(cols, rows)

    # H: bending (tridiagonal per element); diagonal terms come with the pattern's diagonal
    th = np.arange(E * n).reshape(E, n)
    R.append(th[:, :-1].reshape(-1))
    C.append(th[:, 1:].reshape(-1))
    R.append(th[:, 1:].reshape(-1))
    C.append(th[:, :-1].reshape(-1))
    # angle springs: end angle with its joint angle
    for e, seg, _sign, target, _ref in model.springs:
        if target.kind == "joint":
            sym([e * n + seg], [phi0 + target.index])
    # constraint rows (same order as discrete._constraints)
    row = nq
    for ea, fa, eb, fb in model.pos_pairs:
        s = np.union1d(_point_support(model, ea, fa), _point_support(model, eb, fb))
        for _ in range(2):
            sym([row], s)
            row += 1
    for kind, e, f, _si in model.sup_rows:
        s = _point_support(model, e, f)
        for _ in range(1 if kind == "roller" else 2):
            sym([row], s)
            row += 1
    for e, f, target, _ref in model.hard:
        s = _angle_support(model, e, f)
        if target.kind == "joint":
            s = np.concatenate([s, [phi0 + target.index]])
        sym([row], s)
        row += 1
    for i, (e, _f0, _si) in enumerate(model.sliders):
        s = np.concatenate([_element_support(model, e), [sig0 + i]])
        sym([sig0 + i], s)  # H: the fraction with its element's angles
        for _ in range(2):
            sym([row], s)
            row += 1
    assert row == nq + ne, (row, nq, ne)
    # ties: dense block in H over both points' unknowns, and the FB rows
    for t, (ea, fa, eb, fb) in enumerate(model.ties):
        s = np.union1d(_point_support(model, ea, fa), _point_support(model, eb, fb))
        block(s, s)
        sym([nq + ne + t], s)
    # contact candidates (after the ties, same order as discrete._contact_gaps)
    row = nq + ne + len(model.ties)
    for ea, node, eb, seg, _c in model.contact_pairs:
        s = np.union1d(_point_support(model, ea, node / n), _point_support(model, eb, (seg + 1) / n))
        block(s, s)
        sym([row], s)
        row += 1
    for e, node, _c in model.contact_planes:
        s = _point_support(model, e, node / n)
        block(s, s)
        sym([row], s)
        row += 1
    rows = np.concatenate(R) if R else np.zeros((0,), np.int64)
    cols = np.concatenate(C) if C else np.zeros((0,), np.int64)
    p = make_pattern(rows, cols, model.n_y)
    _CACHE[key] = p
    return p
