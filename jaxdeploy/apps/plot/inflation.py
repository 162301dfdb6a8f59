"""Figures of the inflation layer: the Fig. 2d analogue (deployment of a network of tubes)."""

from __future__ import annotations

import numpy as np

from jaxdeploy.apps.plot.style import plt
from jaxdeploy.apps.plot.style import save as _save

__all__ = ["deployment_figure"]

_SHELL_COLORS = ("tab:red", "tab:orange", "tab:purple", "tab:brown")


def _style(label: str, k_shell: int):
    """Blue for bare tubes ("balloon" in the label, as in Fig. 2d), reds for core-shell runs."""
    if "balloon" in label:
        return "tab:blue", "-"
    return _SHELL_COLORS[k_shell % len(_SHELL_COLORS)], "-" if k_shell == 0 else "--"


def deployment_figure(sequences: dict, path, *, title: str | None = None, side_by_side: bool = False):
    """Fig. 2d style: supply pressure and cumulative length change against injected volume.

    ``sequences``: ``{label: Sequence}`` (recorded with lengths; the first supply is drawn).
    Top: supply pressure (kPa). Bottom: cumulative length change ``sum_i (ell_i - L_i)`` (cm,
    thick) and each tube's own change (thin), nucleations marked. Volumes in mL.
    ``side_by_side``: one column per sequence (shared axes), as the paper sets the bare and the
    core-shell network next to each other; otherwise all are overlaid in one column.
    Returns ``(path, data)`` with the plotted arrays.
    """
    n_col = len(sequences) if side_by_side else 1
    fig, axes = plt.subplots(2, n_col, figsize=(6.0 if n_col == 1 else 4.6 * n_col, 6.4), sharex=True,
                             sharey="row", squeeze=False)
    data = {}
    k_shell = 0
    for col, (label, seq) in enumerate(sequences.items()):
        if seq.lengths is None:
            raise ValueError(f"sequence {label!r} was simulated with record=False: no lengths to draw")
        ax_p, ax_l = axes[:, col if side_by_side else 0]
        color, ls = _style(label, k_shell)
        k_shell += "balloon" not in label
        v = np.asarray(seq.injected)[:, 0] * 1e6
        p = np.asarray(seq.pressure)[:, 0] * 1e-3
        lengths = np.asarray(seq.lengths)
        rest = lengths[0]
        per = (lengths - rest[None, :]) * 100.0
        total = per.sum(axis=1)
        ax_p.plot(v, p, color=color, ls=ls, lw=1.2, label=label)
        ax_l.plot(v, total, color=color, ls=ls, lw=2.2, label=f"{label}: total")
        for j in range(per.shape[1]):
            ax_l.plot(v, per[:, j], color=color, ls=ls, lw=0.7, alpha=0.55)
        vn = np.asarray(seq.nucleation_volume) * 1e6
        for x in vn[np.isfinite(vn)]:
            ax_l.axvline(x, color=color, lw=0.6, ls=":", alpha=0.8)
        data[label] = dict(volume_ml=v, pressure_kpa=p, cumulative_cm=total, per_tube_cm=per)
        if side_by_side:
            ax_p.set_title(label, fontsize=10)
    for ax_p, ax_l in axes.T:
        ax_p.legend(loc="lower right", fontsize=8)
        ax_l.set_xlabel("injected volume (mL)")
        ax_l.legend(loc="upper left", fontsize=8)
    axes[0, 0].set_ylabel("supply pressure (kPa)")
    axes[1, 0].set_ylabel("cumulative length change (cm)")
    if title:
        fig.suptitle(title, fontsize=10) if side_by_side else axes[0, 0].set_title(title, fontsize=10)
    return _save(fig, path), data
