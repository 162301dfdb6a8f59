"""Figures of a gridshell inflated from flat (Fig. 4b analogue).

:func:`frame_strip`: a strip of top views at a few frames, the rods coloured by height (one colour
scale for the strip); :func:`pressure_fraction_figure`: each supply's pressure and deployed fraction
against injected volume, bifurcations marked; :func:`path3d_animation`: a 3D view of every frame,
written as GIF through Pillow (always) and MP4 when ``ffmpeg`` is on the ``PATH``.
"""

from __future__ import annotations

import pathlib

import numpy as np

from jaxdeploy.apps.plot.style import plt
from jaxdeploy.apps.plot.style import save as _save
from jaxdeploy.apps.plot.style import save_animation

__all__ = ["frame_strip", "pressure_fraction_figure", "path3d_animation"]


def _rods(res, X):
    """Node arrays per rod of the node positions ``X`` (n_nodes, 3)."""
    rod = np.asarray(res["shell"].model.node_rod)
    return [X[rod == r] for r in range(int(rod.max()) + 1)]


def frame_strip(res, path, *, n_shown: int = 6):
    """Top views of ``n_shown`` frames of ``res`` (:func:`jaxdeploy.rods.gridshell.path.gridshell_path`),
    coloured by height (mm)."""
    from matplotlib.collections import LineCollection

    p = res["path"]
    F = len(p.t)
    idx = np.unique(np.linspace(0, F - 1, min(n_shown, F)).round().astype(int))
    zmax = max(float(np.max(p.nodes[:, :, 2])), 1e-12) * 1e3
    fig, axes = plt.subplots(1, len(idx), figsize=(2.3 * len(idx), 2.7), squeeze=False)
    norm = plt.Normalize(0.0, zmax)
    for ax, i in zip(axes[0], idx):
        for r in _rods(res, 1e3 * p.nodes[i]):
            seg = np.stack([r[:-1, :2], r[1:, :2]], axis=1)
            lc = LineCollection(seg, cmap="viridis", norm=norm, lw=1.6)
            lc.set_array(0.5 * (r[:-1, 2] + r[1:, 2]))
            ax.add_collection(lc)
        ax.autoscale()
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
        fr = res["frames"][i]
        ax.set_title(f"V = {fr['volume'] * 1e6:.1f} mL\n{fr['bumps']} bump(s)" + ("" if fr["stable"] else ", unstable"),
                     fontsize=7)
    sm = plt.cm.ScalarMappable(norm=norm, cmap="viridis")
    fig.subplots_adjust(right=0.9)
    fig.colorbar(sm, cax=fig.add_axes([0.92, 0.18, 0.012, 0.62]), label="height (mm)")
    return _save(fig, path)


def pressure_fraction_figure(res, path):
    """Pressure (kPa) and deployed fraction of each supply against the injected volume (mL)."""
    fr = res["frames"]
    V = np.array([f["volume"] for f in fr]) * 1e6
    fig, (a, b) = plt.subplots(1, 2, figsize=(8.0, 3.2))
    for n in res["supply_names"]:
        a.plot(V, [f["pressures"][n] / 1e3 for f in fr], "-o", ms=2.5, label=f"supply {n}")
        b.plot(V, [f["deployed_fraction"][n] for f in fr], "-o", ms=2.5, label=f"supply {n}")
    for bf in res["bifurcations"]:
        for ax in (a, b):
            ax.axvline(bf["volume"] * 1e6, color="tab:red", lw=0.8, ls=":")
    a.set_xlabel("injected volume (mL)")
    a.set_ylabel("pressure (kPa)")
    b.set_xlabel("injected volume (mL)")
    b.set_ylabel("deployed (stiff) share of the elements")
    a.legend(fontsize=7)
    b.legend(fontsize=7)
    fig.tight_layout()
    return _save(fig, path)


def path3d_animation(res, path, *, fps: int = 6):
    """Write ``path`` (``.gif``) and, when ``ffmpeg`` exists, ``.mp4``; returns the files written."""
    from matplotlib import animation

    p = res["path"]
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    X = 1e3 * p.nodes
    fig = plt.figure(figsize=(5.0, 4.2))
    ax = fig.add_subplot(projection="3d")
    lines = [ax.plot([], [], [], "-", color="tab:blue", lw=1.2)[0] for _ in _rods(res, X[0])]
    lo, hi = X.reshape(-1, 3).min(0), X.reshape(-1, 3).max(0)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(min(lo[2], 0.0), max(hi[2], 1e-3))
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_zlabel("z (mm)")
    head = ax.set_title("", fontsize=8)

    def draw(i):
        ok = bool(p.converged[i]) and bool(p.stable[i])
        for line, r in zip(lines, _rods(res, X[i])):
            line.set_data(r[:, 0], r[:, 1])
            line.set_3d_properties(r[:, 2])
            line.set_color("tab:blue" if ok else "tab:red")
        f = res["frames"][i]
        head.set_text(f"V = {f['volume'] * 1e6:.1f} mL, apex {f['apex_height'] * 1e3:.1f} mm" + ("" if ok else " (unstable)"))
        return lines + [head]

    anim = animation.FuncAnimation(fig, draw, frames=len(p.t), blit=False)
    written = save_animation(anim, path, fps=fps, dpi_gif=80, dpi_mp4=100)
    plt.close(fig)
    return written
