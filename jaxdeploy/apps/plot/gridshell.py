"""Gridshell figures: the flat pattern with element lengths (paper Fig. 4a analogue), the
deployed gridshell over its target (Fig. 4b analogue), and the net's crossing angles."""

from __future__ import annotations

import numpy as np

__all__ = ["plot_flat_pattern", "plot_deployed", "plot_crossing_angles"]


def _save(fig, path):
    from jaxdeploy.apps.plot.style import save  # atomic, closes the figure

    return save(fig, path, bbox_inches="tight")


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_flat_pattern(net, path):
    """Flat grid (m) with every element coloured by its length ``L_s`` (mm)."""
    plt = _plt()
    from matplotlib.collections import LineCollection

    segs, lens = [], []
    for a, b in net.edges:
        segs.append([net.flat[a], net.flat[b]])
        lens.append(np.linalg.norm(net.points[a] - net.points[b]))
    for k in range(len(net.attach_joint)):
        segs.append([net.flat[net.attach_joint[k]], net.attach_flat[k]])
        lens.append(net.attach_length[k])
    fig, ax = plt.subplots(figsize=(5.5, 5))
    lc = LineCollection(segs, array=1e3 * np.asarray(lens), cmap="viridis", linewidths=2)
    ax.add_collection(lc)
    ax.plot(net.flat[:, 0], net.flat[:, 1], "k.", ms=3)
    ax.plot(net.attach_flat[:, 0], net.attach_flat[:, 1], "rs", ms=3, label="boundary attachments")
    fig.colorbar(lc, ax=ax, label="element length L_s (mm)")
    ax.set_aspect("equal")
    ax.autoscale()
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"flat pattern: {net.n_rods} rods, {net.n_joints} joints, step {1e3 * net.step:.1f} mm")
    ax.legend(loc="upper right", fontsize=7)
    return _save(fig, path)


def plot_deployed(shell, eq, net, path):
    """Deployed rods (3D) over the target's Chebyshev net."""
    plt = _plt()
    X = np.asarray(eq.nodes)
    m = shell.model
    lo, hi = np.asarray(m.edge_lo), np.asarray(m.edge_hi)
    fig = plt.figure(figsize=(6, 5))
    ax = fig.add_subplot(projection="3d")
    for a, b in net.edges:
        ax.plot(*np.stack([net.points[a], net.points[b]]).T, color="0.75", lw=0.8)
    for e in range(len(lo)):
        ax.plot(*np.stack([X[lo[e]], X[hi[e]]]).T, color="C0", lw=1.5)
    ax.scatter(*shell.attach_point.T, color="C3", s=6)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.set_box_aspect((1, 1, 0.5))
    ax.set_title("deployed gridshell (blue) over the target net (grey)")
    return _save(fig, path)


def plot_crossing_angles(net, path):
    """Crossing angle (deg) at every joint of the net, on the flat pattern."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(5.5, 5))
    sc = ax.scatter(net.flat[:, 0], net.flat[:, 1], c=np.degrees(net.crossing_angle), cmap="coolwarm", s=25)
    fig.colorbar(sc, ax=ax, label="crossing angle (deg)")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title("Chebyshev net crossing angles")
    return _save(fig, path)
