"""Figures of a tolerance analysis (:mod:`jaxdeploy.design.tolerance`): a tornado chart of the
variance shares, histograms of the Monte Carlo outputs against the first-order normal, and
the nominal deployed shape with a spaghetti of sampled shapes.

Every function takes plain NumPy arrays (m) or the JSON report and returns a Matplotlib
figure; nothing here runs a solve.
"""

from __future__ import annotations

import math

import numpy as np

from jaxdeploy.apps.plot.style import new_figure

__all__ = ["tornado_figure", "histogram_figure", "spaghetti_figure"]


def tornado_figure(report: dict, *, top: int = 8):
    """One panel per output: the ``top`` largest variance shares (first order), largest on top."""
    import matplotlib.pyplot as plt

    names = list(report["contributions"])
    n = len(names)
    cols = min(n, 3)
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 0.35 * top * rows + 1.2), squeeze=False)
    for ax, name in zip(axes.flat, names):
        shares = sorted(report["contributions"][name].items(), key=lambda kv: -kv[1])[:top][::-1]
        ax.barh([k for k, _ in shares], [v for _, v in shares], color="tab:red")
        ax.set_xlim(0, 1)
        ax.set_title(name, fontsize=9)
        ax.tick_params(labelsize=7)
        ax.set_xlabel("share of variance (first order)", fontsize=8)
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    fig.tight_layout()
    return fig


def histogram_figure(report: dict, y, ok):
    """Histogram of each output over the usable samples with the first-order normal
    ``N(nominal, std_linear^2)`` drawn over it."""
    import matplotlib.pyplot as plt

    y, ok = np.asarray(y, float), np.asarray(ok, bool)
    outs = report["outputs"]
    n = len(outs)
    cols = min(n, 3)
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.0 * cols, 3.0 * rows), squeeze=False)
    for i, (ax, o) in enumerate(zip(axes.flat, outs)):
        v = y[ok, i]
        if v.size:
            ax.hist(v, bins=min(40, max(5, v.size // 20)), density=True, color="0.7", label="Monte Carlo")
        mu, s = o["nominal"], o["std_linear"]
        if s > 0:
            lo, hi = (min(v.min(), mu - 4 * s), max(v.max(), mu + 4 * s)) if v.size else (mu - 4 * s, mu + 4 * s)
            t = np.linspace(lo, hi, 200)
            ax.plot(t, np.exp(-0.5 * ((t - mu) / s) ** 2) / (s * math.sqrt(2 * math.pi)), "r-", label="first order")
        ax.set_title(o["name"], fontsize=9)
        ax.tick_params(labelsize=7)
        if i == 0:
            ax.legend(frameon=False, fontsize=7)
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    fig.tight_layout()
    return fig


def spaghetti_figure(nominal_nodes, sampled_nodes, ok=None, *, title="deployed shape"):
    """The nominal deployed shape (black) over sampled shapes (thin red); nodes (E, N + 1, 2)
    and (S, E, N + 1, 2) in m; ``ok`` (S,) hides failed samples. A gridshell's nodes
    (n_nodes, 3) and (S, n_nodes, 3) show as its profile: height z against the distance
    ``sqrt(x^2 + y^2)`` from the axis, one dot per node."""
    fig, ax = new_figure(6.0, 4.5)
    sampled = np.asarray(sampled_nodes, float)
    ok = np.ones(sampled.shape[0], bool) if ok is None else np.asarray(ok, bool)
    nominal = np.asarray(nominal_nodes, float)
    if nominal.ndim == 2 and nominal.shape[1] == 3:  # a gridshell: its profile, one dot per node
        def curves(nodes):
            return [(np.hypot(nodes[:, 0], nodes[:, 1]), nodes[:, 2])]

        sample, nominal_style = (".", {"ms": 1.5}), ("k.", {"ms": 3})
        labels, kind = ("distance from the axis (m)", "z (m)"), "profile, "
    else:  # a planar network: every element's centreline
        def curves(nodes):
            return [(e[:, 0], e[:, 1]) for e in nodes]

        sample, nominal_style = ("-", {"lw": 0.4}), ("k-", {"lw": 1.6})
        labels, kind = ("x (m)", "y (m)"), ""
    for s in sampled[ok]:
        for x, y in curves(s):
            ax.plot(x, y, sample[0], color="tab:red", alpha=0.35, **sample[1])
    for x, y in curves(nominal):
        ax.plot(x, y, nominal_style[0], **nominal_style[1])
    ax.set_aspect("equal")
    ax.set_xlabel(labels[0])
    ax.set_ylabel(labels[1])
    ax.set_title(f"{title}: {kind}nominal and {int(ok.sum())} samples", fontsize=10)
    fig.tight_layout()
    return fig
