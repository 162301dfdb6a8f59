"""Target surfaces from the user's files: OBJ/STL triangle meshes and CSV height grids, fitted
as smooth height surfaces for the compass net (``docs/theory/gridshells.md#target-surfaces-from-files``).

* **OBJ, STL** (:func:`load_mesh`): read with ``trimesh`` (vertices merged, the winding made
  consistent by it). The mesh must be one connected, manifold piece (no edge shared by more
  than two triangles) with exactly one boundary loop (its rim: a closed mesh has no footprint
  boundary, a mesh with holes several loops), non-degenerate triangles, and be a height field:
  single valued over its footprint, i.e. every triangle's projection on the plane ``z = 0`` has
  the same orientation (a triangle whose projection flips folds the surface over itself).
* **CSV** (:func:`load_height_grid`): rows ``x,y,z`` (one header line allowed, ``#`` comments and
  blank lines skipped) sampling a rectilinear grid (the distinct x and y values); a grid node
  absent from the file lies outside the footprint. Each grid cell with its four corners present
  becomes two triangles, and the mesh goes through the same checks.

Units: ``units`` (``"m"``, ``"cm"``, ``"mm"``, ``"in"``, ``"ft"``; default ``"m"``) or ``scale``
(m per file unit, overrides ``units``), then ``offset`` (m, 3 numbers) added, as for the outline
targets (:mod:`jaxdeploy.design.targets`). ``up="y"`` reads a Y-up file (Blender's OBJ default)
as ``(x, -z, y)``.

The fitted surface (:func:`~jaxdeploy.rods.gridshell.nets.fit_height_surface`: bicubic P-spline
over the vertices) carries its fit error (``fit_rms``, ``fit_max``, m, at the vertices). Every
problem raises ``ValueError`` naming the file and the field.
"""

from __future__ import annotations

import math
import os

import numpy as np

from jaxdeploy.design.targets import number_rows
from jaxdeploy.rods.gridshell.nets import fit_height_surface

__all__ = ["SURFACE_FORMATS", "UNITS", "load_mesh", "load_height_grid", "load_surface", "mesh_surface"]

SURFACE_FORMATS = ("obj", "stl", "csv")
#: Metres per file unit.
UNITS = {"m": 1.0, "cm": 0.01, "mm": 1e-3, "in": 0.0254, "ft": 0.3048}


def _transform(V, name, units, scale, offset, up):
    if units not in UNITS:
        raise ValueError(f"{name} units must be one of {sorted(UNITS)}, got {units!r}")
    s = UNITS[units] if scale is None else scale
    if not (isinstance(s, (int, float)) and not isinstance(s, bool) and math.isfinite(s) and s > 0):
        raise ValueError(f"{name} scale must be a finite number > 0 (m per file unit), got {scale!r}")
    off = np.asarray(offset, float)
    if off.shape != (3,) or not np.all(np.isfinite(off)):
        raise ValueError(f"{name} offset must be three finite numbers [x, y, z] in m, got {np.asarray(offset).tolist()}")
    if up not in ("z", "y"):
        raise ValueError(f"{name} up must be 'z' or 'y', got {up!r}")
    V = np.asarray(V, float)
    if up == "y":
        V = np.stack([V[:, 0], -V[:, 2], V[:, 1]], axis=1)
    return s * V + off


def _boundary_loop(faces, name):
    """Vertex ids of the single boundary loop, after the manifold checks."""
    e = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    uniq, count = np.unique(e, axis=0, return_counts=True)
    if np.any(count > 2):
        k = int(np.argmax(count))
        raise ValueError(f"{name} is not manifold: edge {uniq[k].tolist()} is shared by {count[k]} triangles (at most 2)")
    bnd = uniq[count == 1]
    if len(bnd) == 0:
        raise ValueError(f"{name} is closed (no boundary edge): a target surface must be open, one sheet over its "
                         "footprint with one boundary loop (its rim)")
    nbr = {}
    for a, b in bnd:
        nbr.setdefault(int(a), []).append(int(b))
        nbr.setdefault(int(b), []).append(int(a))
    bad = [v for v, n in nbr.items() if len(n) != 2]
    if bad:
        raise ValueError(f"{name} is not manifold at boundary vertex {bad[0]} ({len(nbr[bad[0]])} boundary edges meet "
                         "there, 2 allowed)")
    start = int(bnd[0, 0])
    loop, prev, cur = [start], None, start
    while True:
        a, b = nbr[cur]
        nxt = a if a != prev else b
        if nxt == start:
            break
        loop.append(nxt)
        prev, cur = cur, nxt
    if len(loop) != len(nbr):
        raise ValueError(f"{name} has {1 + (len(nbr) > len(loop))}+ boundary loops (holes or pieces): a target surface "
                         "must be one sheet with one boundary loop")
    return np.asarray(loop)


def mesh_surface(vertices, faces, name="mesh", *, knots=32, smoothing=1e-6, apex=None, generators=None):
    """Check a triangle mesh (vertices in m) as a height field and fit its surface (module
    docstring). Returns the :class:`~jaxdeploy.rods.gridshell.nets.FittedHeightSurface`."""
    V = np.asarray(vertices, float)
    F = np.asarray(faces, int)
    if V.ndim != 2 or V.shape[1] != 3 or len(V) == 0 or F.ndim != 2 or F.shape[1] != 3 or len(F) == 0:
        raise ValueError(f"{name} is empty: it must hold a triangle mesh (got {len(V)} vertices, {len(F)} triangles)")
    if not np.all(np.isfinite(V)):
        raise ValueError(f"{name} vertices must be finite")
    ext = float(np.max(V.max(axis=0) - V.min(axis=0)))
    T = V[F]
    area3 = 0.5 * np.linalg.norm(np.cross(T[:, 1] - T[:, 0], T[:, 2] - T[:, 0]), axis=1)
    if ext == 0 or np.any(area3 <= 1e-14 * ext * ext):
        k = int(np.argmin(area3))
        raise ValueError(f"{name} is degenerate: triangle {k} has zero area ({area3[k]:.3g} m^2)")
    loop = _boundary_loop(F, name)
    signed = 0.5 * ((T[:, 1, 0] - T[:, 0, 0]) * (T[:, 2, 1] - T[:, 0, 1])
                    - (T[:, 2, 0] - T[:, 0, 0]) * (T[:, 1, 1] - T[:, 0, 1]))
    total = float(signed.sum())
    if abs(total) <= 1e-9 * ext * ext:
        raise ValueError(f"{name} is degenerate: its footprint on the plane z = 0 has zero area (a vertical or "
                         "edge-on sheet is no height field)")
    if total < 0:
        signed, F = -signed, F[:, ::-1]
    folded = signed < -1e-9 * abs(total)
    if folded.any():
        k = int(np.argmax(folded))
        c = T[k].mean(axis=0)
        raise ValueError(f"{name} folds over itself (not a height field z(x, y)): {int(folded.sum())} triangle(s), "
                         f"e.g. {k} at {np.round(c, 6).tolist()} m, face downwards over the footprint")
    poly = V[loop, :2]
    a = 0.5 * float(np.sum(poly[:, 0] * np.roll(poly[:, 1], -1) - np.roll(poly[:, 0], -1) * poly[:, 1]))
    if a < 0:
        loop = loop[::-1]
    if not math.isclose(abs(a), total, rel_tol=1e-6):
        raise ValueError(f"{name} folds over itself or overlaps: its rim encloses {abs(a):.6g} m^2 but its triangles "
                         f"cover {total:.6g} m^2 of the footprint")
    e = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    spacing = float(np.median(np.linalg.norm(V[e[:, 0], :2] - V[e[:, 1], :2], axis=1)))
    used = np.unique(F)
    if len(used) != len(V):  # keep only the vertices of triangles, renumbered
        new = -np.ones(len(V), int)
        new[used] = np.arange(len(used))
        V, F, loop = V[used], new[F], new[loop]
    return fit_height_surface(V, V[loop], knots=knots, smoothing=smoothing, apex=apex, generators=generators,
                              sample_spacing=spacing, faces=F)


def load_mesh(path, *, units="m", scale=None, offset=(0.0, 0.0, 0.0), up="z", **fit):
    """The fitted surface of an OBJ or STL mesh (module docstring); ``fit``: ``knots``,
    ``smoothing``, ``apex``, ``generators`` of :func:`mesh_surface`."""
    import trimesh

    name = f"surface file {str(path)!r}"
    if not os.path.exists(path):
        raise ValueError(f"{name} does not exist")
    if os.path.getsize(path) == 0:
        raise ValueError(f"{name} is empty: it must hold a triangle mesh")
    try:
        mesh = trimesh.load(str(path), force="mesh", process=True)
    except Exception as err:  # trimesh raises several types for unreadable files
        raise ValueError(f"{name} is not a readable triangle mesh: {err}") from err
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise ValueError(f"{name} is empty: it must hold a triangle mesh (no triangles read)")
    if mesh.body_count != 1:
        raise ValueError(f"{name} has {mesh.body_count} separate pieces: a target surface must be one sheet")
    V = _transform(mesh.vertices, name, units, scale, offset, up)
    return mesh_surface(V, np.asarray(mesh.faces), name, **fit)


def load_height_grid(path, *, units="m", scale=None, offset=(0.0, 0.0, 0.0), **fit):
    """The fitted surface of a CSV height grid of ``x,y,z`` rows (module docstring)."""
    name = f"surface file {str(path)!r}"
    if not os.path.exists(path):
        raise ValueError(f"{name} does not exist")
    rows = number_rows(path, 3, name, "'x,y,z' (three numbers)")
    if not rows:
        raise ValueError(f"{name} is empty: it must hold x,y,z rows of a height grid")
    P = _transform(np.asarray(rows), name, units, scale, offset, "z")
    xs, ix = np.unique(P[:, 0], return_inverse=True)
    ys, iy = np.unique(P[:, 1], return_inverse=True)
    if len(xs) < 2 or len(ys) < 2:
        raise ValueError(f"{name} is degenerate: the grid needs at least 2 distinct x and y values, got {len(xs)} and "
                         f"{len(ys)}")
    node = -np.ones((len(xs), len(ys)), int)
    flat = ix * len(ys) + iy
    if len(np.unique(flat)) != len(flat):
        raise ValueError(f"{name} is not a height field: a grid point (x, y) appears twice")
    node[ix, iy] = np.arange(len(P))
    a, b, c, d = node[:-1, :-1], node[1:, :-1], node[1:, 1:], node[:-1, 1:]
    full = (a >= 0) & (b >= 0) & (c >= 0) & (d >= 0)
    F = np.concatenate([np.stack([a[full], b[full], c[full]], 1), np.stack([a[full], c[full], d[full]], 1)])
    if len(F) == 0:
        raise ValueError(f"{name} is degenerate: no grid cell has its four corners")
    return mesh_surface(P, F, name, **fit)


def load_surface(path, **options):
    """:func:`load_mesh` or :func:`load_height_grid` by the file's extension."""
    ext = os.path.splitext(str(path))[1].lower().lstrip(".")
    if ext not in SURFACE_FORMATS:
        raise ValueError(f"surface file {str(path)!r} must end in one of {['.' + f for f in SURFACE_FORMATS]}, "
                         f"got {ext!r}")
    return load_height_grid(path, **options) if ext == "csv" else load_mesh(path, **options)
