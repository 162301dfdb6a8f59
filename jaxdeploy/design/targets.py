"""Target outlines from the user's files: CSV point lists and SVG drawings, as (K, 2) arrays in m.

* **CSV** (:func:`load_csv`): one ``x,y`` pair per line in m, one header line allowed (a first
  line that does not parse as two numbers); blank lines and ``#`` comments are skipped.
* **SVG** (:func:`load_svg`): one ``path``, ``polyline``, ``polygon`` or ``line`` element (chosen
  by ``id`` when the drawing has several), parsed with ``svgelements`` (a maintained,
  dependency-free SVG library: transforms, units, ``viewBox`` and every path command are
  resolved by it, no hand-written path parser). ``svgelements`` resolves coordinates to CSS
  pixels (1 px = 1/96 in = 0.0254/96 m), so a drawing that declares its size in physical
  units (``width="100mm"``) has its true size by default; ``scale`` (m per px) overrides it,
  e.g. for a drawing traced in arbitrary units. (svgelements 1.9 counts 1 mm as 3.7795296 px,
  5e-7 short of 96/25.4; :data:`PX_IN_M` follows its mm, so millimetre drawings come out
  exact and inch ones 5e-7 relative large.) SVG's y axis points down: ``flip_y`` (default
  True) turns it up. Straight segments give their end points exactly; curved segments
  (Beziers, arcs) are sampled at ``curve_samples`` points each.

Then ``x_m = scale * x + offset`` (CSV default ``scale = 1``). ``closed = True`` (or an SVG
``polygon`` / a path ending in ``Z``) repeats the first point at the end, so the polyline is
the closed outline. Because the outline objective is an arc-length integral
(:func:`jaxdeploy.design.objectives.arclength_distance`), how densely a file samples its curve
does not change the objective beyond quadrature accuracy.

Every problem raises ``ValueError`` naming the file and the field.
"""

from __future__ import annotations

import math
import os

import numpy as np

from jaxdeploy.design.objectives import check_target

__all__ = ["load_csv", "load_svg", "load_target", "place_target", "number_rows", "PX_IN_M", "TARGET_FORMATS"]

#: One svgelements pixel in m: 1e-3 m over svgelements' own px per mm (3.7795296, module docstring).
PX_IN_M = 1e-3 / 3.7795296
TARGET_FORMATS = ("csv", "svg")


def place_target(pts, name, scale, offset, closed):
    """``scale * pts + offset`` (m) as a checked (M, 2) target, closed (first point repeated at
    the end) when ``closed``; ``name`` labels the errors."""
    arr = np.asarray(pts, float).reshape(-1, 2)
    off = np.asarray(offset, float)
    if off.shape != (2,) or not np.all(np.isfinite(off)):
        raise ValueError(f"{name} offset must be a finite pair [x, y] in m, got {np.asarray(offset).tolist()}")
    if not (isinstance(scale, (int, float)) and math.isfinite(scale) and scale > 0):
        raise ValueError(f"{name} scale must be a finite number > 0, got {scale!r}")
    arr = scale * arr + off
    if closed and arr.shape[0] >= 2 and not np.allclose(arr[0], arr[-1], rtol=0.0, atol=0.0):
        arr = np.concatenate([arr, arr[:1]], axis=0)
    return check_target(arr, name)


def number_rows(path, columns: int, name: str, expected: str) -> list:
    """Rows of ``columns`` finite numbers from a CSV file: one header line allowed (a first line
    that does not parse as numbers), blank lines and ``#`` comments skipped, ``;`` read as ``,``.
    A bad line raises ``ValueError`` naming ``name``, the line and ``expected``."""
    rows = []
    header_seen = False
    with open(path) as fh:
        for n, line in enumerate(fh, start=1):
            text = line.split("#", 1)[0].strip()
            if not text:
                continue
            cells = [c.strip() for c in text.replace(";", ",").split(",")]
            try:
                vals = [float(c) for c in cells]
            except ValueError:
                vals = None
            if vals is None or len(cells) != columns:
                if not rows and not header_seen and vals is None:
                    header_seen = True  # one header line allowed
                    continue
                raise ValueError(f"{name} line {n}: expected {expected}, got {text!r}")
            if not all(math.isfinite(v) for v in vals):
                raise ValueError(f"{name} line {n}: coordinates must be finite, got {text!r}")
            rows.append(vals)
    return rows


def load_csv(path, *, scale: float = 1.0, offset=(0.0, 0.0), closed: bool = False) -> np.ndarray:
    """Points (K, 2) in m from a CSV file of ``x,y`` rows (module docstring)."""
    if not os.path.exists(path):
        raise ValueError(f"target file {str(path)!r} does not exist")
    rows = number_rows(path, 2, f"target file {str(path)!r}", "'x,y' (two numbers in m)")
    if len(rows) < 2:
        raise ValueError(f"target file {str(path)!r} must hold at least 2 points, got {len(rows)}")
    return place_target(rows, f"target file {str(path)!r}", float(scale), offset, closed)


def _shape_points(shape, curve_samples):
    """Vertices (K, 2) in px and whether the shape is closed; one subpath only."""
    import svgelements as S

    path = S.Path(shape)
    pts, closed, moves = [], False, 0
    for seg in path.segments():
        if isinstance(seg, S.Move):
            moves += 1
            if moves > 1:
                raise ValueError("has several subpaths (more than one 'M'); split them into separate elements")
            pts.append((seg.end.x, seg.end.y))
        elif isinstance(seg, S.Close):
            closed = True
        elif isinstance(seg, S.Line):
            pts.append((seg.end.x, seg.end.y))
        else:  # curves: sample the parameter (the objective is insensitive to the density)
            for t in np.linspace(0.0, 1.0, curve_samples + 1)[1:]:
                p = seg.point(float(t))
                pts.append((p.x, p.y))
    if isinstance(shape, S.Polygon):
        closed = True
    return np.asarray(pts, float), closed


def load_svg(path, *, element_id: str | None = None, scale: float | None = None, offset=(0.0, 0.0),
             flip_y: bool = True, closed: bool | None = None, curve_samples: int = 32) -> np.ndarray:
    """Points (K, 2) in m from one shape of an SVG drawing (module docstring).

    ``element_id``: the ``id`` of the shape (required when there are several); ``scale``: m per
    CSS px (default :data:`PX_IN_M`, the drawing's declared physical size); ``closed``:
    default from the shape (polygon, ``Z``)."""
    import svgelements as S

    name = f"target file {str(path)!r}"
    if not os.path.exists(path):
        raise ValueError(f"{name} does not exist")
    if not (isinstance(curve_samples, int) and curve_samples >= 1):
        raise ValueError(f"{name} curve_samples must be an integer >= 1, got {curve_samples!r}")
    try:
        doc = S.SVG.parse(str(path))
    except Exception as err:  # svgelements raises several types for malformed XML
        raise ValueError(f"{name} is not a readable SVG: {err}") from err
    kinds = (S.Path, S.Polyline, S.Polygon, S.SimpleLine)
    shapes = [e for e in doc.elements() if isinstance(e, kinds)]
    ids = [getattr(e, "id", None) for e in shapes]
    if element_id is not None:
        chosen = [e for e, i in zip(shapes, ids) if i == element_id]
        if not chosen:
            raise ValueError(f"{name} id must name a path/polyline/polygon/line, got {element_id!r}; "
                             f"ids are {[i for i in ids if i]}")
        shape = chosen[0]
    else:
        if len(shapes) != 1:
            raise ValueError(f"{name} id must be given when the drawing has {len(shapes)} path/polyline/polygon/line "
                             f"elements (exactly one needed); ids are {[i for i in ids if i]}")
        shape = shapes[0]
    try:
        pts, shape_closed = _shape_points(shape, curve_samples)
    except ValueError as err:
        raise ValueError(f"{name} element {getattr(shape, 'id', None)!r} {err}") from None
    if pts.shape[0] < 2:
        raise ValueError(f"{name} element {getattr(shape, 'id', None)!r} must have at least 2 points, got {pts.shape[0]}")
    if flip_y:
        pts = pts * np.array([1.0, -1.0])
    s = PX_IN_M if scale is None else scale
    return place_target(pts, name, s, offset, shape_closed if closed is None else bool(closed))


def load_target(path, **options) -> np.ndarray:
    """:func:`load_csv` or :func:`load_svg` by the file's extension."""
    ext = os.path.splitext(str(path))[1].lower().lstrip(".")
    if ext not in TARGET_FORMATS:
        raise ValueError(f"target file {str(path)!r} must end in one of {['.' + f for f in TARGET_FORMATS]}, got {ext!r}")
    return load_csv(path, **options) if ext == "csv" else load_svg(path, **options)
