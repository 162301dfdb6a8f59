"""Figures of the design examples: outlines (target, start, result), histories, rankings.

Every function takes plain NumPy arrays (positions in m) and returns a Matplotlib figure;
nothing here runs a solve. The CLI saves them next to the JSON reports.
"""

from __future__ import annotations

import numpy as np

__all__ = ["outline_figure", "loop_figure", "shell_figure", "sensitivity_figure", "plot_history", "history_figure", "pyplot"]


def pyplot():
    """``matplotlib.pyplot`` on the non-interactive Agg backend (imported on first use)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def plot_history(ax, history, keys=("loss",)):
    """Semilog plot of history entries against the iteration."""
    it = np.asarray(history.get("iteration", []))
    for k in keys:
        v = np.asarray([np.nan if x is None else x for x in history.get(k, [])], float)
        if v.size:
            ax.semilogy(it[: v.size], np.maximum(v, 1e-300), label=k)
    ax.set_xlabel("iteration")
    ax.legend(frameon=False, fontsize=8)
    return ax


def history_figure(history, *, title=""):
    """The loss history alone (a run without an outline objective)."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(5.0, 3.8))
    plot_history(ax, history)
    ax.set_title(title)
    return fig


def outline_figure(target, start, result, history=None, *, title="wing outline", rms_over_span=None):
    """Target (black), start (grey dashed) and result (red) outlines; the loss history beside."""
    plt = pyplot()
    ncols = 2 if history is not None else 1
    fig, axes = plt.subplots(1, ncols, figsize=(5.5 * ncols, 4.2), squeeze=False)
    ax = axes[0, 0]
    t, s, r = (np.asarray(a) for a in (target, start, result))
    ax.plot(t[:, 0], t[:, 1], "k-", lw=3, alpha=0.35, label="target")
    ax.plot(s[:, 0], s[:, 1], "--", color="0.5", lw=1.2, label="start (wrong design)")
    ax.plot(r[:, 0], r[:, 1], "r-", lw=1.2, label="result")
    ax.plot([0], [0], "ks", ms=5)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    sub = f" (RMS/span = {rms_over_span:.2e})" if rms_over_span is not None else ""
    ax.set_title(title + sub, fontsize=10)
    ax.legend(frameon=False, fontsize=8)
    if history is not None:
        plot_history(axes[0, 1], history, keys=("loss", "grad_norm"))
        axes[0, 1].set_title("history", fontsize=10)
    fig.tight_layout()
    return fig


def loop_figure(nodes_start, nodes_result, nodes_reference=None, *, title="loop reconfiguration"):
    """Loop shapes: start (grey), result (red), reference state (blue dotted); nodes (E, N+1, 2)."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(4.8, 4.2))
    for nodes, style, label in ((nodes_start, dict(color="0.6", ls="--"), "start"),
                                (nodes_reference, dict(color="tab:blue", ls=":"), "reference state"),
                                (nodes_result, dict(color="tab:red", ls="-"), "designed")):
        if nodes is None:
            continue
        nodes = np.asarray(nodes)
        for e in range(nodes.shape[0]):
            ax.plot(nodes[e, :, 0], nodes[e, :, 1], label=label if e == 0 else None, **style)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title, fontsize=10)
    ax.legend(frameon=False, fontsize=8)
    fig.tight_layout()
    return fig


def shell_figure(ratios, required, fluctuation, margin, design_ratio, *, title="shell for synchronised deployment"):
    """``P_m/P_p - 1`` against ``R_s/R`` with the fluctuation level, the margin and the design."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(5.0, 3.8))
    ax.plot(ratios, required, "k-", label=r"$P_m/P_p - 1$ (needed overshoot)")
    ax.axhline(fluctuation, color="tab:blue", ls="--", label=f"fluctuation F = {fluctuation:g}")
    ax.axhline(fluctuation - margin, color="tab:blue", ls=":", label=f"F - margin ({margin:g})")
    ax.axvline(design_ratio, color="tab:red", label=f"design R_s/R = {design_ratio:.3f}")
    ax.set_xlabel(r"$R_s / R$")
    ax.set_ylabel("overshoot (fraction of $P_p$)")
    ax.set_title(title, fontsize=10)
    ax.legend(frameon=False, fontsize=7)
    fig.tight_layout()
    return fig


def sensitivity_figure(ranking, *, title="tip sensitivity", unit="m per 100 % change"):
    """Horizontal bars of ``|S|`` from :func:`jaxdeploy.design.sensitivity.rank`, largest on top."""
    plt = pyplot()
    keys = [r[0] for r in ranking][::-1]
    mags = [r[1] for r in ranking][::-1]
    fig, ax = plt.subplots(figsize=(5.0, 0.35 * len(keys) + 1.2))
    ax.barh(keys, mags, color=["tab:red" if k.startswith("length") else "tab:blue" for k in keys])
    ax.set_xlabel(f"|d tip / d ln x| ({unit})")
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    return fig
