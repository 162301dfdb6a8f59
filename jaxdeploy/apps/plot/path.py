"""Figures of the deployment path (Fig. 1b analogue): the frames, and an animation of them.

:func:`path_figure`: left, the network's shape at a few frames (colour from start to end of
the injection, dashed where a frame is unstable or unconverged); right, the supply pressure
and the stiff share of each element against injected volume, with the located
bifurcations (diamonds) and snaps (crosses). :func:`path_animation`: one image per frame,
written as a GIF through Pillow (always) and as MP4 when ``ffmpeg`` is on the ``PATH``.
"""

from __future__ import annotations

import pathlib

import numpy as np

from jaxdeploy.apps.plot.style import plt
from jaxdeploy.apps.plot.style import save as _save
from jaxdeploy.apps.plot.style import save_animation

__all__ = ["path_figure", "path_animation"]


def _bounds(nodes):
    xy = 1e3 * nodes.reshape(-1, 2)
    lo, hi = xy.min(axis=0), xy.max(axis=0)
    pad = 0.06 * max(float(np.max(hi - lo)), 1.0)
    return lo - pad, hi + pad


def _draw(ax, nodes, color, ls="-", lw=1.4, label=None):
    for k, el in enumerate(np.asarray(nodes)):
        ax.plot(1e3 * el[:, 0], 1e3 * el[:, 1], ls, color=color, lw=lw, label=label if k == 0 else None)


def path_figure(path_result, path, *, n_shown: int = 6, title: str = "deployment path"):
    """Write the frames figure of a :class:`~jaxdeploy.rods.path.DeploymentPath` to ``path``."""
    pr = path_result
    F = len(pr.volume)
    shown = sorted(set(np.linspace(0, F - 1, min(n_shown, F)).round().astype(int).tolist()))
    cmap = __import__("matplotlib").colormaps["viridis"]
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11.0, 4.6), gridspec_kw={"width_ratios": [1.3, 1.0]})
    for i in shown:
        ok = bool(pr.converged[i]) and bool(pr.stable[i])
        _draw(ax, pr.nodes[i], cmap(i / max(F - 1, 1)), "-" if ok else "--",
              label=f"V = {pr.volume[i] * 1e6:.1f} mL, P = {pr.pressure[i, 0] / 1e3:.0f} kPa")
    lo, hi = _bounds(pr.nodes[shown])
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_title(f"{title} (dashed: unstable or unconverged)", fontsize=9)
    ax.legend(fontsize=6, loc="best")
    v = 1e6 * pr.states.volume
    bx.plot(v, 1e-3 * pr.states.supply_pressure[:, 0], "k-", lw=1.2, label="pressure (kPa)")
    bx.set_xlabel("injected volume (mL)")
    bx.set_ylabel("supply pressure (kPa)")
    cx = bx.twinx()
    for k, name in enumerate(pr.element_names):
        cx.plot(v, pr.states.stiff_share[:, k], "-", lw=0.8, alpha=0.8)
    cx.set_ylabel("stiff share of each element (s / s_cap)")
    cx.set_ylim(-0.02, 1.05)
    for k, b in enumerate(pr.bifurcations):
        bx.plot(1e6 * b["volume"], 1e-3 * b["pressure"], "D", color="tab:red", ms=6,
                label="bifurcation" if k == 0 else None)
    for k, s in enumerate(pr.snaps):
        # at the nucleation that caused it when there is one, else at the end of its interval
        vs = min(s["nucleation_volumes"].values()) if s.get("nucleation_volumes") else s["volume_interval"][1]
        ps = np.interp(vs, pr.states.volume, pr.states.supply_pressure[:, 0])
        bx.plot(1e6 * vs, 1e-3 * ps, "x", color="tab:orange", ms=8, mew=2, label="snap" if k == 0 else None)
    bx.plot(1e6 * pr.volume, 1e-3 * pr.pressure[:, 0], "o", color="0.4", ms=2.5, label="frames")
    bx.legend(fontsize=6, loc="lower right")
    bx.set_title("inflation sequence along the path", fontsize=9)
    return _save(fig, path)


def path_animation(path_result, path, *, fps: int = 6, title: str = "deployment path"):
    """Write ``path`` (``.gif``) and, when ``ffmpeg`` exists, the same frames as ``.mp4``.

    Returns the list of files written."""
    from matplotlib import animation

    pr = path_result
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    lo, hi = _bounds(pr.nodes)
    fig, ax = plt.subplots(figsize=(5.6, 4.4))
    _draw(ax, pr.nodes[0], "0.8", "-", 0.8)
    lines = [ax.plot([], [], "-", color="tab:blue", lw=1.4)[0] for _ in pr.element_names]
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    head = ax.set_title("", fontsize=8)

    def draw(i):  # update the artists in place (no redraw of the axes)
        ok = bool(pr.converged[i]) and bool(pr.stable[i])
        for line, el in zip(lines, pr.nodes[i]):
            line.set_data(1e3 * el[:, 0], 1e3 * el[:, 1])
            line.set_color("tab:blue" if ok else "tab:red")
            line.set_linestyle("-" if ok else "--")
        head.set_text(f"{title}: V = {pr.volume[i] * 1e6:.2f} mL, P = {pr.pressure[i, 0] / 1e3:.1f} kPa"
                      + ("" if ok else " (unstable)"))
        return lines + [head]

    anim = animation.FuncAnimation(fig, draw, frames=len(pr.volume), blit=False)
    written = save_animation(anim, path, fps=fps, dpi_gif=90, dpi_mp4=110)
    plt.close(fig)
    return written
