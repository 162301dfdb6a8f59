"""Figures of the rod layer: three-point bending (Fig. 3a-b), loop reconfiguration (Fig. 3c-d),
network shapes (Fig. 1)."""

from __future__ import annotations

import numpy as np

from jaxdeploy.apps.plot.style import new_figure, save

__all__ = ["plot_three_point", "plot_loop", "plot_shapes"]


def plot_three_point(curves, fit, span, path):
    """``curves``: list of ``(pressure Pa, forces N, deflections m, converged)``; ``fit``: a
    :class:`~jaxdeploy.rods.core.stiffness.StiffnessFit`. Left: force-deflection curves (elastica,
    solid) against the small-deflection law ``F = 48 B delta / L^3`` (dashed); right: B_eq(P)."""
    fig, (ax, bx) = new_figure(10.0, 4.2, ncols=2)
    for (P, F, d, ok), B in zip(curves, fit.stiffness):
        F, d, ok = np.asarray(F), np.asarray(d), np.asarray(ok, bool)
        line, = ax.plot(1e3 * d[ok], 1e3 * F[ok], "-", label=f"P = {P / 1e3:.0f} kPa")
        dd = np.linspace(0, d[ok].max() if ok.any() else 0, 20)
        ax.plot(1e3 * dd, 1e3 * 48 * B * dd / span**3, "--", color=line.get_color(), lw=0.8)
        dev = np.abs(F - 48 * B * d / span**3) / np.maximum(F, 1e-300)
        k = np.argmax((dev > 0.01) & ok)
        if dev[k] > 0.01:
            ax.plot(1e3 * d[k], 1e3 * F[k], "o", color=line.get_color(), ms=4)
    ax.set_xlabel("midspan deflection delta (mm)")
    ax.set_ylabel("force F (mN)")
    ax.set_title("three-point bending (dashed: F = 48 B delta / L^3; dot: 1 % departure)", fontsize=8)
    ax.legend(fontsize=7)
    P = np.asarray(fit.pressures)
    bx.errorbar(P / 1e3, 1e3 * np.asarray(fit.stiffness), yerr=1e3 * np.asarray(fit.stiffness_std), fmt="o")
    PP = np.linspace(0, P.max() * 1.05, 20)
    bx.plot(PP / 1e3, 1e3 * np.asarray(fit.law(PP)), "-",
            label=f"B = {float(fit.law.offset):.2e} + {float(fit.law.slope):.2e} P")
    bx.set_xlabel("pressure P (kPa)")
    bx.set_ylabel("B_eq (mN m^2)")
    bx.legend(fontsize=7)
    return save(fig, path)


def plot_loop(results, path):
    """``results``: ``{li_over_lo: [dict(stiffness_ratio, amplitude_over_lo, converged, stable), ...]}``."""
    fig, ax = new_figure()
    for li, rows in sorted(results.items()):
        r = np.array([x["stiffness_ratio"] for x in rows])
        a = np.array([x["amplitude_over_lo"] for x in rows])
        ok = np.array([x["converged"] for x in rows], bool)
        st = np.array([x["stable"] for x in rows], bool)
        o = np.argsort(r)
        line, = ax.semilogx(r[o][ok[o]], a[o][ok[o]], "-o", ms=3, label=f"l_i/l_o = {li:g}")
        bad = ok & ~st
        if bad.any():
            ax.semilogx(r[bad], a[bad], "x", color=line.get_color())
    ax.set_xlabel("B_o / B_i")
    ax.set_ylabel("inner amplitude / l_o")
    ax.set_title("loop reconfiguration (x: unstable)", fontsize=9)
    ax.legend(fontsize=8)
    return save(fig, path)


def plot_shapes(shapes, labels, path, title=""):
    """``shapes``: list of node arrays (n_elements, n_nodes, 2) in m, drawn in mm."""
    fig, ax = new_figure(6.0, 5.0)
    cmap = __import__("matplotlib").colormaps["viridis"]
    for i, (nodes, lab) in enumerate(zip(shapes, labels)):
        c = cmap(i / max(len(shapes) - 1, 1))
        for k, el in enumerate(np.asarray(nodes)):
            ax.plot(1e3 * el[:, 0], 1e3 * el[:, 1], "-", color=c, label=lab if k == 0 else None)
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7)
    return save(fig, path)
