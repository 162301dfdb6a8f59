"""The assembled Chebyshev net: joints, elements, grid lines (rods), boundary attachments,
the flat pattern, crossing angles, and the per-cell checks (Hazzidakis' formula).

Conventions: joint ``k`` has lattice index ``index[k] = (i, j)``, parameter point ``uv[k]``,
position ``points[k]`` (m) on the surface and flat position ``flat[k] = step (i, j)`` (m).
Elements join lattice neighbours inside the domain (``edges``, chord length ``step``) and,
at the ends of each grid line, a joint to its boundary attachment (``attach_*``): the point
where the grid line leaves the domain, located by bisection on the boundary level function
along the parameter segment from the last joint inside to the first node outside; its flat
position continues the grid line by the attachment element's chord length.

The crossing angle at a joint is the angle between the two grid lines' central-difference
chords, ``angle(X[i+1,j] - X[i-1,j], X[i,j+1] - X[i,j-1])`` (second-order accurate).
"""

from __future__ import annotations

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from jaxdeploy.rods.gridshell.nets._surfaces import AbstractSurface, area_element, gaussian_curvature, levels, points

__all__ = ["ChebyshevNet", "GridLine", "assemble_net", "cell_angle_defects", "cell_curvature"]

_DIRS = ((1, 0), (0, 1), (-1, 0), (0, -1))


def _angle(e1, e2):
    """Angle (rad) between vectors along the last axis, by atan2 (accurate near 0 and pi)."""
    c = np.sum(e1 * e2, axis=-1)
    s = np.linalg.norm(np.cross(e1, e2), axis=-1)
    return np.arctan2(s, c)


class GridLine(eqx.Module):
    """One grid line of the net = one rod: ``direction`` 0 (along i) or 1 (along j), the
    lattice coordinate ``offset`` of the other index, its joints in order, and the ids of
    the boundary attachments at its start and end."""

    direction: int = eqx.field(static=True)
    offset: int = eqx.field(static=True)
    joints: tuple = eqx.field(static=True)
    ends: tuple = eqx.field(static=True)


class ChebyshevNet(eqx.Module):
    """A discrete Chebyshev net (module docstring for the conventions); NumPy arrays."""

    step: float = eqx.field(static=True)
    index: np.ndarray
    uv: np.ndarray
    points: np.ndarray
    flat: np.ndarray
    crossing_angle: np.ndarray
    edges: np.ndarray
    edge_length: np.ndarray
    cells: np.ndarray
    attach_joint: np.ndarray
    attach_dir: np.ndarray
    attach_uv: np.ndarray
    attach_point: np.ndarray
    attach_flat: np.ndarray
    attach_length: np.ndarray
    rods: tuple = eqx.field(static=True)

    @property
    def n_joints(self) -> int:
        return int(self.index.shape[0])

    @property
    def n_rods(self) -> int:
        return len(self.rods)

    @property
    def n_elements(self) -> int:
        """Interior elements (joint to joint) plus boundary elements (joint to attachment)."""
        return int(self.edges.shape[0] + self.attach_joint.shape[0])

    @property
    def min_crossing_angle(self) -> float:
        return float(np.min(self.crossing_angle))

    @property
    def max_crossing_angle(self) -> float:
        return float(np.max(self.crossing_angle))

    @property
    def axis_half_extent(self) -> float:
        """Flat distance (m) from the centre to the pattern's boundary along the grid lines
        through the centre (mean over the four half-axes)."""
        vals = []
        for d in _DIRS:
            for b in range(self.attach_joint.shape[0]):
                i, j = self.index[self.attach_joint[b]]
                on_axis = (j == 0) if d[1] == 0 else (i == 0)
                if on_axis and tuple(self.attach_dir[b]) == d:
                    vals.append(float(np.linalg.norm(self.attach_flat[b])))
        return float(np.mean(vals))

    @property
    def diagonal_half_extent(self) -> float:
        """Flat distance (m) from the centre to the pattern's boundary polygon (through the
        attachments, ordered by polar angle) along the four diagonals (mean)."""
        P = self.attach_flat
        order = np.argsort(np.arctan2(P[:, 1], P[:, 0]))
        P = P[order]
        Q = np.roll(P, -1, axis=0)
        vals = []
        for dx, dy in ((1, 1), (-1, 1), (-1, -1), (1, -1)):
            d = np.array([dx, dy]) / math.sqrt(2)
            # ray t d meets segment P + s (Q - P): solve [d, P - Q] (t, s) = P
            best = None
            for p, q in zip(P, Q):
                A = np.array([[d[0], p[0] - q[0]], [d[1], p[1] - q[1]]])
                if abs(np.linalg.det(A)) < 1e-300:
                    continue
                t, s = np.linalg.solve(A, p)
                if t > 0 and -1e-12 <= s <= 1 + 1e-12:
                    best = t if best is None else min(best, t)
            vals.append(best)
        return float(np.mean(vals))


def _bisect_boundary(surface, uv_in, uv_out, iters=64):
    """Parameter points where ``level`` changes sign on the segments ``uv_in -> uv_out``."""
    lo = np.zeros(len(uv_in))
    hi = np.ones(len(uv_in))
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        inside = np.asarray(levels(surface, jnp.asarray(uv_in + mid[:, None] * (uv_out - uv_in)))) <= 0
        lo, hi = np.where(inside, mid, lo), np.where(inside, hi, mid)
    return uv_in + (0.5 * (lo + hi))[:, None] * (uv_out - uv_in)


def assemble_net(surface: AbstractSurface, a: float, uv, solved, M: int, min_angle: float) -> ChebyshevNet:
    """Build the :class:`ChebyshevNet` from the solved lattice ``uv[(i + M, j + M)]``."""
    n = 2 * M + 1
    X = np.zeros((n, n, 3))
    flatuv = uv[solved]
    X[solved] = np.asarray(points(surface, jnp.asarray(flatuv)))
    level = np.full((n, n), np.inf)
    level[solved] = np.asarray(levels(surface, jnp.asarray(flatuv)))
    inside = solved & (level <= 0)
    ii, jj = np.nonzero(inside)
    for i, j in zip(ii, jj):
        for di, dj in _DIRS:
            a_, b_ = i + di, j + dj
            if not (0 <= a_ < n and 0 <= b_ < n and solved[a_, b_]):
                raise ValueError(
                    f"the domain extends beyond the generators' reach at node (i, j) = ({i - M}, {j - M}): the "
                    "compass method needs a domain reachable from the apex by monotone lattice paths"
                )
    ids = -np.ones((n, n), int)
    ids[ii, jj] = np.arange(len(ii))
    index = np.stack([ii - M, jj - M], axis=1)
    P = X[ii, jj]
    # corner angles between consecutive edges at every joint: degeneration check
    E = [X[ii + di, jj + dj] - P for di, dj in _DIRS]
    for k in range(4):
        ang = _angle(E[k], E[(k + 1) % 4])
        bad = (ang < min_angle) | (ang > math.pi - min_angle)
        if bad.any():
            m = int(np.argmax(bad))
            raise ValueError(
                f"Chebyshev net degenerates at node (i, j) = ({index[m, 0]}, {index[m, 1]}), position "
                f"{P[m].tolist()} m: cell angle {math.degrees(ang[m]):.3g} deg is outside "
                f"[min_angle, 180 - min_angle] with min_angle = {math.degrees(min_angle):.3g} deg"
            )
    cross = _angle(X[ii + 1, jj] - X[ii - 1, jj], X[ii, jj + 1] - X[ii, jj - 1])
    edges = []
    for di, dj in ((1, 0), (0, 1)):
        both = inside[ii, jj] & inside[np.clip(ii + di, 0, n - 1), np.clip(jj + dj, 0, n - 1)]
        edges += [(ids[i, j], ids[i + di, j + dj]) for i, j in zip(ii[both], jj[both])]
    edges = np.asarray(edges, int).reshape(-1, 2)
    edge_length = np.linalg.norm(P[edges[:, 1]] - P[edges[:, 0]], axis=1)
    # boundary attachments
    aj, adir, uin, uout = [], [], [], []
    for (i, j) in zip(ii, jj):
        for di, dj in _DIRS:
            if not inside[i + di, j + dj]:
                aj.append(ids[i, j])
                adir.append((di, dj))
                uin.append(uv[i, j])
                uout.append(uv[i + di, j + dj])
    aj, adir = np.asarray(aj, int), np.asarray(adir, int)
    auv = _bisect_boundary(surface, np.asarray(uin), np.asarray(uout))
    apt = np.asarray(points(surface, jnp.asarray(auv)))
    alen = np.linalg.norm(apt - P[aj], axis=1)
    aflat = a * index[aj] + alen[:, None] * adir
    # grid lines
    rods = []
    lookup = {(int(aj[b]), tuple(adir[b])): b for b in range(len(aj))}
    for direction in (0, 1):
        offsets = np.unique(index[:, 1 - direction])
        for off in offsets:
            members = np.nonzero(index[:, 1 - direction] == off)[0]
            members = members[np.argsort(index[members, direction])]
            coord = index[members, direction]
            if np.any(np.diff(coord) != 1):
                raise ValueError(
                    f"grid line {'ij'[1 - direction]} = {off} leaves and re-enters the domain: the domain "
                    "must be convex along the grid lines"
                )
            back = (-1, 0) if direction == 0 else (0, -1)
            fwd = (1, 0) if direction == 0 else (0, 1)
            rods.append(GridLine(direction, int(off), tuple(int(m) for m in members),
                                 (lookup[(int(members[0]), back)], lookup[(int(members[-1]), fwd)])))
    cells = []
    for i, j in zip(ii, jj):
        c = (ids[i, j], ids[i + 1, j], ids[i + 1, j + 1], ids[i, j + 1])
        if min(c) >= 0:
            cells.append(c)
    return ChebyshevNet(
        step=a, index=index, uv=uv[ii, jj], points=P, flat=a * index.astype(float), crossing_angle=cross,
        edges=edges, edge_length=edge_length, cells=np.asarray(cells, int).reshape(-1, 4), attach_joint=aj,
        attach_dir=adir, attach_uv=auv, attach_point=apt, attach_flat=aflat, attach_length=alen, rods=tuple(rods),
    )


def cell_angle_defects(net: ChebyshevNet):
    """Hazzidakis' right side per cell (rad): ``w10 + w01 - w00 - w11`` from the crossing
    angles at the cell's corners, i.e. ``2 pi`` minus the sum of the cell's interior angles
    between the grid lines (``w00, pi - w10, w11, pi - w01``).

    Hazzidakis' formula (J. N. Hazzidakis, J. reine angew. Math. 88, 68, 1880; see also
    Baek et al., PNAS 115, 75, 2018, and ``docs/theory/gridshells.md#chebyshev-nets``): on a Chebyshev net with
    crossing angle ``w(u, v)`` the angle equation ``w_uv = -K sin w`` integrates over a
    parameter rectangle to ``int K dA = w(a,0) + w(0,b) - w(0,0) - w(a,b)``. Applied to one
    cell of the discrete net it holds to the net's discretisation error (the crossing angles
    are central-difference chord angles, the cell's patch a bilinear parameter quad).
    """
    w = net.crossing_angle[net.cells]  # corners 00, 10, 11, 01
    return w[:, 1] + w[:, 3] - w[:, 0] - w[:, 2]


@eqx.filter_jit
def _k_area(surface, uv):
    return jax.vmap(lambda p: gaussian_curvature(surface, p) * area_element(surface, p))(uv)


def cell_curvature(net: ChebyshevNet, surface: AbstractSurface, order: int = 8):
    """Total Gauss curvature ``int K dA`` (dimensionless) over each cell: the surface patch
    over the bilinear parameter quadrilateral of the cell's corners, by ``order x order``
    Gauss-Legendre quadrature (exact to rounding for the smooth built-ins at order 8)."""
    x, w = np.polynomial.legendre.leggauss(order)
    s = 0.5 * (x + 1)
    w = 0.5 * w
    S, T = np.meshgrid(s, s, indexing="ij")
    W = np.outer(w, w)
    U = net.uv[net.cells]  # (nc, 4, 2)
    u00, u10, u11, u01 = U[:, 0], U[:, 1], U[:, 2], U[:, 3]

    f = lambda uv: _k_area(surface, uv)  # noqa: E731
    out = np.zeros(len(U))
    for a in range(order):
        for b in range(order):
            sa, tb = S[a, b], T[a, b]
            pt = (1 - sa) * (1 - tb) * u00 + sa * (1 - tb) * u10 + sa * tb * u11 + (1 - sa) * tb * u01
            # Jacobian of the bilinear map
            du_ds = (1 - tb) * (u10 - u00) + tb * (u11 - u01)
            du_dt = (1 - sa) * (u01 - u00) + sa * (u11 - u10)
            jac = np.abs(du_ds[:, 0] * du_dt[:, 1] - du_ds[:, 1] * du_dt[:, 0])
            out += W[a, b] * jac * np.asarray(f(jnp.asarray(pt)))
    return out
