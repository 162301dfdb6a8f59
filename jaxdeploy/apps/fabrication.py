"""Fabrication files of a gridshell (``docs/theory/gridshells.md#fabrication-files``), written
atomically under one folder:

* ``cut_list.csv``: one row per element: ``id, rod, family, supply, core_length_m (L),
  shell_length_m (L_s), shell_radius_m (R_s), pressure_Pa``;
* ``rods.csv``: one row per rod: ``rod, family, offset, total_shell_length_m, joints`` (the
  joints along the rod as ``id@s`` with ``s`` in m from the rod's first end, separated by ``;``);
* ``flat_pattern.svg``: the flat pattern at 1:1 in millimetres (``width``/``height`` in mm, the
  ``viewBox`` in mm, so 1 user unit = 1 mm): every rod as a polyline, every joint as a mark with
  its id, every boundary anchor as a square, and a 100 mm scale bar to check the print;
* ``anchors.csv``: the boundary anchors: ``anchor, rod, end (0 first, 1 last), x_m, y_m, z_m``
  (on the target's rim) and ``flat_x_m, flat_y_m`` (on the pattern);
* ``deployed.obj``: the deployed centrelines as OBJ polylines, one object ``rod_<r>`` per rod (m);
* ``deployed.json``: the same nodes as JSON (schema ``gridshell.deployed``): per rod its nodes (m)
  and its joints' node indices.

Numbers are written with ``repr`` (shortest round-trip form), so a file reloads to the same
float64 values.
"""

from __future__ import annotations

import csv
import io
import os

import numpy as np

from jaxdeploy.jsonio import dump_json, with_schema, write_atomic
from jaxdeploy.rods.gridshell.cutlist import cut_list, rod_node_ranges

__all__ = ["FABRICATION_FILES", "SVG_MARGIN_MM", "SCALE_BAR_MM", "flat_pattern_svg", "write_fabrication"]

FABRICATION_FILES = ("cut_list.csv", "rods.csv", "flat_pattern.svg", "anchors.csv", "deployed.obj", "deployed.json")
#: Margin (mm) around the flat pattern in the SVG; the scale bar sits in a band of
#: ``SCALE_BAR_BAND_MM`` below it.
SVG_MARGIN_MM = 10.0
SCALE_BAR_MM = 100.0
SCALE_BAR_BAND_MM = 20.0


def _csv(rows, header):
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    for r in rows:
        w.writerow([repr(float(x)) if isinstance(x, (float, np.floating)) else x for x in r])
    return buf.getvalue()


def _rod_flat(net, line):
    b0, b1 = line.ends
    return np.concatenate([net.attach_flat[b0][None], net.flat[list(line.joints)], net.attach_flat[b1][None]])


def flat_pattern_svg(net, margin_mm: float = SVG_MARGIN_MM) -> tuple[str, dict]:
    """``(svg text, extent)``: the flat pattern at 1:1 in mm (module docstring); ``extent`` gives
    the pattern's bounding box (``x_min, y_min, width, height`` in mm, rods and anchors) and the
    document's ``width`` and ``height`` in mm: ``width = extent width + 2 margin``,
    ``height = extent height + 2 margin + SCALE_BAR_BAND_MM``."""
    pts = np.concatenate([net.flat, net.attach_flat]) * 1e3
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    W, H = (float(v) for v in hi - lo)
    margin_mm = float(margin_mm)
    width, height = W + 2 * margin_mm, H + 2 * margin_mm + SCALE_BAR_BAND_MM

    def xy(p):  # pattern (m, y up) -> document (mm, y down)
        q = np.asarray(p) * 1e3
        return q[..., 0] - lo[0] + margin_mm, hi[1] - q[..., 1] + margin_mm

    mark = max(0.6, min(2.0, 0.08 * net.step * 1e3))
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{width!r}mm" height="{height!r}mm" '
           f'viewBox="0 0 {width!r} {height!r}">',
           f"<title>gridshell flat pattern, 1:1, units mm ({net.n_rods} rods, {net.n_joints} joints, "
           f"step {net.step * 1e3:.3f} mm)</title>", '<g id="rods" fill="none" stroke="black" stroke-width="0.5">']
    for r, line in enumerate(net.rods):
        x, y = xy(_rod_flat(net, line))
        pts_s = " ".join(f"{float(a)!r},{float(b)!r}" for a, b in zip(x, y))
        out.append(f'<polyline id="rod{r}" data-family="{line.direction}" points="{pts_s}"/>')
    out.append("</g>")
    out.append(f'<g id="joints" fill="red" font-size="{1.5 * mark:.3g}" font-family="sans-serif">')
    for k in range(net.n_joints):
        x, y = xy(net.flat[k])
        x, y = float(x), float(y)
        out.append(f'<circle id="joint{k}" cx="{x!r}" cy="{y!r}" r="{mark / 2:.4g}"/>'
                   f'<text x="{x + mark:.4f}" y="{y - mark:.4f}">{k}</text>')
    out.append("</g>")
    out.append('<g id="anchors" fill="blue">')
    for b in range(len(net.attach_joint)):
        x, y = (float(c) for c in xy(net.attach_flat[b]))
        out.append(f'<rect id="anchor{b}" x="{x - mark / 2:.4f}" y="{y - mark / 2:.4f}" width="{mark:.4g}" '
                   f'height="{mark:.4g}"/>')
    out.append("</g>")
    y0 = H + 2 * margin_mm + 0.5 * SCALE_BAR_BAND_MM
    out.append(f'<g id="scale_bar"><line x1="{margin_mm!r}" y1="{y0!r}" x2="{margin_mm + SCALE_BAR_MM!r}" y2="{y0!r}" '
               f'stroke="black" stroke-width="1"/>'
               f'<line x1="{margin_mm!r}" y1="{y0 - 3!r}" x2="{margin_mm!r}" y2="{y0 + 3!r}" stroke="black" stroke-width="0.5"/>'
               f'<line x1="{margin_mm + SCALE_BAR_MM!r}" y1="{y0 - 3!r}" x2="{margin_mm + SCALE_BAR_MM!r}" y2="{y0 + 3!r}" '
               f'stroke="black" stroke-width="0.5"/>'
               f'<text x="{margin_mm + SCALE_BAR_MM + 3!r}" y="{y0 + 1.5!r}" font-size="4" font-family="sans-serif">'
               f"{SCALE_BAR_MM:.0f} mm: measure it on the print</text></g>")
    out.append("</svg>")
    return "\n".join(out) + "\n", {"x_min": float(lo[0]), "y_min": float(lo[1]), "width": float(W), "height": float(H),
                                   "document_width": float(width), "document_height": float(height)}


def write_fabrication(out, net, shell, deployed, *, lengths=None, supplies="one", pressure=0.0, shell_radius=9.1e-3,
                      shell_ratio=1.75) -> dict:
    """Write the fabrication files of ``shell`` (built on ``net``) deployed as ``deployed`` (its
    :class:`~jaxdeploy.rods.spatial.Equilibrium`, or the model's node positions (n, 3), m) under
    the folder ``out`` (module docstring). ``lengths``: designed element lengths (m; default
    the shell's); the other options go to :func:`jaxdeploy.rods.gridshell.cutlist.cut_list`.
    Returns ``{"files": [paths], "svg_extent_mm": ..., "n_elements": ..., "n_rods": ...}``."""
    if os.path.exists(out) and not os.path.isdir(out):
        raise ValueError(f"out {str(out)!r} is a file; it must be a folder (the fabrication files go there)")
    L = np.asarray(shell.element_lengths if lengths is None else lengths, float)
    cl = cut_list(net, L, supplies=supplies, pressure=pressure, shell_radius=shell_radius, shell_ratio=shell_ratio)
    os.makedirs(out, exist_ok=True)
    files = []

    def put(name, text):
        files.append(str(write_atomic(os.path.join(out, name), text)))

    put("cut_list.csv", _csv([[e["id"], e["rod"], e["family"], e["supply"], e["core_length"], e["shell_length"],
                               e["shell_radius"], e["pressure"]] for e in cl.elements],
                             ["id", "rod", "family", "supply", "core_length_m", "shell_length_m", "shell_radius_m",
                              "pressure_Pa"]))
    put("rods.csv", _csv([[r["rod"], r["family"], r["offset"], r["total_shell_length"],
                           ";".join(f"{j}@{s!r}" for j, s in r["joints"])] for r in cl.rods],
                         ["rod", "family", "offset", "total_shell_length_m", "joints"]))
    svg, extent = flat_pattern_svg(net)
    put("flat_pattern.svg", svg)
    rows = []
    for r in cl.rods:
        for end, b in enumerate(r["anchors"]):
            rows.append([b, r["rod"], end, *net.attach_point[b].tolist(), *net.attach_flat[b].tolist()])
    rows.sort(key=lambda row: row[0])
    put("anchors.csv", _csv(rows, ["anchor", "rod", "end", "x_m", "y_m", "z_m", "flat_x_m", "flat_y_m"]))
    X = np.asarray(getattr(deployed, "nodes", deployed), float)
    if X.shape != (shell.model.n_nodes, 3) or not np.all(np.isfinite(X)):
        raise ValueError(f"deployed must be the shell's equilibrium or its {shell.model.n_nodes} node positions (n, 3), "
                         f"got shape {X.shape}")
    converged = bool(getattr(deployed, "converged", True))
    lines, v0 = ["# jaxdeploy gridshell deployed centrelines, m; one object per rod"], 1
    rods_json = []
    for r, (a, b) in enumerate(rod_node_ranges(shell)):
        lines.append(f"o rod_{r}")
        lines += [f"v {p[0]!r} {p[1]!r} {p[2]!r}" for p in X[a:b + 1].tolist()]
        lines.append("l " + " ".join(str(v0 + k) for k in range(b - a + 1)))
        v0 += b - a + 1
        joints = [int(jn - a) for j in cl.rods[r]["joints"] for jn in shell.joint_nodes[j[0]] if a <= jn <= b]
        rods_json.append({"rod": r, "nodes": X[a:b + 1].tolist(), "joint_nodes": joints,
                          "joints": [j for j, _ in cl.rods[r]["joints"]]})
    put("deployed.obj", "\n".join(lines) + "\n")
    put("deployed.json", dump_json(with_schema("gridshell.deployed", {
        "units": "m", "converged": converged, "rods": rods_json})))
    return {"files": files, "svg_extent_mm": extent, "n_elements": len(cl.elements), "n_rods": len(cl.rods)}
