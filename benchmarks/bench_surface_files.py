"""Gridshells on surface files: fit, net, fabrication files and viewer.

For a hemisphere (R = 0.25 m) written as an OBJ of 32 rings x 96 sectors and for the shipped
elliptic dome (``design_examples/gridshell_dome.obj``): the fit's time and error (RMS, max at the
vertices, m) against ``knots``; the net's first (compile) and warm times at N steps; the distance of
the hemisphere mesh's net to the built-in hemisphere's net; the degeneracy report; and the time and
size of the fabrication files and of ``viewer.html`` (on the net layout, no solve).

    PYTHONPATH=$PWD python benchmarks/bench_surface_files.py [N ...]     (default 4 8)

Timings are wall clock on a shared machine: noisy.
"""

from __future__ import annotations

import math
import os
import sys
import tempfile
import time

import jax

jax.config.update("jax_enable_x64", True)

import numpy as np  # noqa: E402
import trimesh  # noqa: E402

from jaxdeploy.apps.fabrication import write_fabrication  # noqa: E402
from jaxdeploy.apps.plot.viewer3d import write_viewer  # noqa: E402
from jaxdeploy.design.surface_targets import load_surface  # noqa: E402
from jaxdeploy.rods.gridshell import gridshell  # noqa: E402
from jaxdeploy.rods.gridshell.cutlist import layout_nodes  # noqa: E402
from jaxdeploy.rods.gridshell.nets import chebyshev_net, degeneracy_report, hemisphere, step_for_cells, target_net  # noqa: E402

R = 0.25
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def hemisphere_obj(path, rings=32, nphi=96):
    th = np.linspace(0, math.pi / 2, rings + 1)[1:]
    ph = np.linspace(0, 2 * math.pi, nphi, endpoint=False)
    V = [[0.0, 0.0, R]] + [[R * math.sin(t) * math.cos(p), R * math.sin(t) * math.sin(p), R * math.cos(t)]
                           for t in th for p in ph]
    F = [[0, 1 + p, 1 + (p + 1) % nphi] for p in range(nphi)]
    for k in range(rings - 1):
        o, o2 = 1 + k * nphi, 1 + (k + 1) * nphi
        F += [f for p in range(nphi) for f in ([o + p, o2 + p, o2 + (p + 1) % nphi], [o + p, o2 + (p + 1) % nphi, o + (p + 1) % nphi])]
    trimesh.Trimesh(np.asarray(V), np.asarray(F), process=False).export(path)
    return path


def _t(f):
    t = time.perf_counter()
    out = f()
    return out, time.perf_counter() - t


def main(Ns):
    tmp = tempfile.mkdtemp()
    files = {"hemisphere (OBJ)": hemisphere_obj(os.path.join(tmp, "hemisphere.obj")),
             "elliptic dome (shipped OBJ)": os.path.join(ROOT, "design_examples", "gridshell_dome.obj")}
    for name, path in files.items():
        print(f"== {name}")
        for knots in (16, 32, 48):
            s, t = _t(lambda: load_surface(path, knots=knots))
            print(f"   fit knots={knots:<3} {t:6.2f} s   RMS {s.fit_rms:.3g} m   max {s.fit_max:.3g} m")
        s = load_surface(path)
        for N in Ns:
            (net, _), first = _t(lambda: target_net(s, cells=N))
            (net, _), warm = _t(lambda: target_net(s, cells=N))
            rep = degeneracy_report(net)
            line = (f"   N={N:<3} net first {first:6.2f} s warm {warm:6.3f} s  {net.n_joints} joints  min crossing "
                    f"{rep['min_crossing_angle_deg']:.2f} deg at {rep['min_crossing_at']['index']}  min corner "
                    f"{rep['min_corner_angle_deg']:.2f} deg (floor {rep['floor_deg']:.0f})")
            if name.startswith("hemisphere"):
                h = hemisphere(R)
                ref = chebyshev_net(h, step_for_cells(h, N))
                g = {tuple(ij): k for k, ij in enumerate(ref.index.tolist())}
                d = max(float(np.linalg.norm(net.points[k] - ref.points[g[tuple(ij)]])) for k, ij in
                        enumerate(net.index.tolist()))
                line += f"  |net - built-in| max {d:.2g} m"
            print(line, flush=True)
        shell = gridshell(net, s, 0.01)
        X = layout_nodes(shell)
        out = os.path.join(tmp, name.split()[0])
        rep, t = _t(lambda: write_fabrication(out, net, shell, X))
        sizes = ", ".join(f"{os.path.basename(f)} {os.path.getsize(f) / 1e3:.1f} kB" for f in rep["files"])
        print(f"   fabrication files {t:.2f} s: {sizes}")
        v, t = _t(lambda: write_viewer(os.path.join(out, "viewer.html"), s, net, shell, [X]))
        print(f"   viewer.html {t:.2f} s, {os.path.getsize(v) / 1e6:.2f} MB", flush=True)


if __name__ == "__main__":
    main([int(a) for a in sys.argv[1:]] or [4, 8])
