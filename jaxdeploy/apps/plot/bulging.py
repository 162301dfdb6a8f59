"""Figures of the bulging layer: the master curve (Fig. 2c analogue) and P(v) (Fig. 2b analogue)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from jaxdeploy.physics.bulging import SHELL_MODELS, bulge, contact_axial_stretch, maxwell
from jaxdeploy.apps.plot.style import new_figure, save
from jaxdeploy.physics.tube import Tube, uniform_path

__all__ = ["master_curve_figure", "pv_figure"]


def master_curve_figure(tube: Tube, path, *, n_points=1000, ratio_max=7.0):
    """Drop ``(P_m - P_p)/P_m`` against ``R_s/R`` for both shell readings, thresholds marked.

    The two thresholds are the peak hoop stretch ``l1_m`` (no drop below) and the free bulged
    hoop stretch (the shell never acts above). Returns ``(path, data)`` with the plotted arrays.
    """
    free = bulge(tube)
    ratios = jnp.linspace(1.05, ratio_max, n_points)
    fig, ax = new_figure()
    data = {"shell_ratio": np.asarray(ratios)}
    for model, style in zip(SHELL_MODELS, ("-", "--")):
        _, shells = maxwell(tube, ratios, shell_model=model)
        data[model] = np.asarray(shells.drop)
        ax.plot(ratios, shells.drop, style, lw=2, label=f"shell reading: {model}")
    ax.axvline(float(free.lambda_peak), color="0.4", ls=":", lw=1)
    ax.axvline(float(free.lambda_bulge_hoop), color="0.4", ls=":", lw=1)
    ax.axhline(float(free.drop), color="0.6", lw=0.8)
    ymax = float(free.drop) * 1.12
    ax.text(float(free.lambda_peak), ymax * 0.95, r" $\lambda_m$ (no drop below)", fontsize=8, va="top")
    ax.text(float(free.lambda_bulge_hoop), ymax * 0.5, " free bulge\n (shell idle above)", fontsize=8)
    ax.set_xlabel(r"shell ratio $R_s/R$")
    ax.set_ylabel(r"pressure drop $(P_m - P_p)/P_m$")
    ax.set_ylim(0, ymax)
    ax.set_xlim(1.0, ratio_max)
    jm = getattr(tube.material, "jm", None)
    title = "Maxwell construction, Gent core" + (f" $J_m$ = {float(jm):g}" if jm is not None else "")
    ax.set_title(title)
    ax.legend(loc="lower right")
    return save(fig, path), data


def _uniform_curve(tube, l1_max, n=600):
    path = uniform_path(tube, l1_max, n)
    return np.asarray(path["v"]), np.asarray(path["p"])


def pv_figure(tube: Tube, path, *, shell_ratio=2.46, shell_model="sliding"):
    """``P(v)`` without (left) and with (right) a shell, Maxwell lines drawn, equal areas shaded.

    ``v = l1^2 l2`` and ``p = P R / (mu H)``. With a shell, the uniform path is followed up to
    the contact volume ``v_b*``; beyond it the sliding reading rises along the contact branch
    ``v = l_s^2 l2(p)`` and the wall reading is vertical.
    """
    free = bulge(tube)
    shell = bulge(tube, shell_ratio, shell_model=shell_model)
    fig, (ax0, ax1) = new_figure(10.0, 4.2, ncols=2)
    p_top = float(free.p_peak) * 1.25

    v, p = _uniform_curve(tube, float(free.lambda_bulge_hoop) * 1.08)
    vu, vb, pp = float(free.v_unbulged), float(free.v_bulge), float(free.p_prop)
    ax0.plot(v, p, color="tab:blue", lw=2, label="uniform path")
    ax0.hlines(pp, vu, vb, color="tab:blue", ls="--", lw=1, label=f"$P_p$ = {pp:.4f}")
    sel = (v >= vu) & (v <= vb)
    ax0.fill_between(v[sel], p[sel], pp, color="tab:blue", alpha=0.2, lw=0)
    ax0.set_title("free core: equal areas (shaded)")
    ax0.set_xlim(0, vb * 1.08)

    ls = float(shell_ratio)
    v_s, p_s = _uniform_curve(tube, ls, n=400)
    if shell_model == "sliding":
        p_c = np.linspace(float(p_s[-1]), p_top, 120)
        l2_c = np.asarray(jax.vmap(lambda q: contact_axial_stretch(tube, ls, q))(jnp.asarray(p_c)))
        v_c, pc = ls**2 * l2_c, p_c
    else:
        v_c = np.array([v_s[-1], v_s[-1]])
        pc = np.array([p_s[-1], p_top])
    vv, pv = np.r_[v_s, v_c], np.r_[p_s, pc]
    vu_s, vb_s, pp_s = float(shell.v_unbulged), float(shell.v_bulge), float(shell.p_prop)
    ax1.plot(v[v <= vb_s * 2], p[v <= vb_s * 2], color="tab:blue", lw=1, alpha=0.5, label="no shell")
    ax1.plot(vv, pv, color="tab:red", lw=2, label=f"shell $R_s/R$ = {ls:.3g} ({shell_model})")
    ax1.hlines(pp_s, vu_s, vb_s, color="tab:red", ls="--", lw=1, label=f"$P_p^*$ = {pp_s:.4f}")
    sel = (vv >= vu_s) & (vv <= vb_s)
    ax1.fill_between(vv[sel], pv[sel], pp_s, color="tab:red", alpha=0.25, lw=0)
    ax1.set_xlim(0, vb_s * 1.6)
    ax1.set_title(f"core in a shell: drop {float(shell.drop):.3f} (free {float(free.drop):.3f})")
    for ax in (ax0, ax1):
        ax.axhline(float(free.p_peak), color="0.5", lw=0.6, ls=":")
        ax.set_xlabel(r"volume per reference length $v = \lambda_1^2 \lambda_2$")
        ax.set_ylabel(r"pressure $P R / (\mu H)$")
        ax.set_ylim(0, p_top)
        ax.legend(loc="lower right", fontsize=8)
    return save(fig, path)
