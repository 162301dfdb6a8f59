"""Summaries of a :class:`~jaxdeploy.physics.inflation.sequence.Sequence`: events, order, synchrony.

**Synchrony** (our definition). With ``V_end`` the final injected volume of each tube's supply
and ``u_i = V_nuc,i / V_end`` the normalised nucleation volume (``u_i = 1`` for a tube that never
nucleates), ``synchrony = 1 - (max_i u_i - min_i u_i) / (1 - min_i u_i)``: one minus the spread
of the nucleation volumes as a share of the deployment window (from the first nucleation to
the end of injection). It is 1 when every tube nucleates at once, 0 when some tube never
nucleates (only one tube deploys in a free network), and about ``1/N`` for a strict sequence
of ``N`` equal tubes (each next one nucleating when the previous is full). 0 if none nucleates.

**Synchrony margin** (differentiable, for design): a plateau fluctuating by a fraction ``F``
of ``P_p`` reaches the peak ``P_m`` when ``F >= P_m / P_p - 1 = drop / (1 - drop)``; the margin
``F - drop / (1 - drop)`` is smooth in ``R_s`` (through the Maxwell construction) and positive
when fluctuations can nucleate every tube.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from jaxdeploy.physics.bulging import bulge
from jaxdeploy.results import name as result_name
from jaxdeploy.physics.inflation.sequence import Sequence

__all__ = ["nucleation_volumes", "nucleation_order", "synchrony", "summary", "required_fluctuation",
           "synchrony_margin"]


def nucleation_volumes(seq: Sequence) -> list:
    """Per tube, the injected volume (m^3) at nucleation, ``None`` if it never nucleates."""
    v = np.asarray(seq.nucleation_volume)
    return [float(x) if np.isfinite(x) else None for x in v]


def nucleation_order(seq: Sequence) -> list:
    """Indices of the nucleated tubes by increasing nucleation volume (stable on ties)."""
    v = np.asarray(seq.nucleation_volume)
    idx = np.argsort(v, kind="stable")
    return [int(i) for i in idx if np.isfinite(v[i])]


def synchrony(seq: Sequence) -> float:
    """The synchrony measure defined in this module's docstring, in ``[0, 1]``."""
    v = np.asarray(seq.nucleation_volume)
    v_end = np.asarray(seq.injected)[-1][np.asarray(seq.supply_index)]
    if not np.any(np.isfinite(v)):
        return 0.0
    u = np.where(np.isfinite(v), v / np.where(v_end > 0, v_end, 1.0), 1.0)
    lo = float(np.min(u))
    if lo >= 1.0:
        return 1.0
    return float(np.clip(1.0 - (np.max(u) - lo) / (1.0 - lo), 0.0, 1.0))


def summary(seq: Sequence) -> dict:
    """The CLI's fields: ``nucleation_volumes``, ``order``, ``synchrony``, ``final_lengths``, ``max_volume_error``, ..."""
    caps = np.asarray(seq.cap_volume)
    return dict(
        nucleation_volumes=nucleation_volumes(seq),
        order=nucleation_order(seq),
        synchrony=synchrony(seq),
        final_lengths=[float(x) for x in np.asarray(seq.final_lengths)],
        max_volume_error=float(np.max(np.asarray(seq.volume_error))),
        cap_volumes=[float(x) if np.isfinite(x) else None for x in caps],
        max_solve_residual=float(np.max(np.asarray(seq.solve_residual))),
        final_pressure=[float(x) for x in np.asarray(seq.pressure)[-1]],
        bracket_ok=bool(np.asarray(seq.ok)),
        result=result_name(seq.result),
        effects=list(seq.effects),
    )


def required_fluctuation(tube, shell_ratio=None, **knobs):
    """``P_m / P_p - 1 = drop / (1 - drop)``: the plateau overshoot needed to nucleate (dimensionless)."""
    res = bulge(tube, shell_ratio, **knobs)
    return res.drop / (1.0 - res.drop)


def synchrony_margin(tube, shell_ratio, fluctuation, **knobs):
    """``F - drop / (1 - drop)`` (differentiable in ``shell_ratio`` and the tube's parameters)."""
    return jnp.asarray(fluctuation) - required_fluctuation(tube, shell_ratio, **knobs)
