"""Sequential deployment of a gridshell (beyond the paper): two supplies, one per family of grid
lines, inflated on two schedules (``u`` then ``v``, and ``v`` then ``u``) from flat to full
deployment; their end states, each with its stability verdict and energy, and how far apart they are
(:func:`jaxdeploy.rods.gridshell.path.gridshell_path`, ``docs/theory/path.md#gridshell-from-flat``)."""

from __future__ import annotations

import numpy as np

__all__ = ["schedule_end_states"]


def schedule_end_states(radius: float = 0.25, cells: int = 4, frames: int = 6, schedules=None, **options) -> dict:
    """``{label: {stable, energy_J, min_eigenvalue, apex_height, bumps, symmetry, converged}}`` for each
    schedule (default ``u_then_v`` and ``v_then_u``, :func:`jaxdeploy.rods.gridshell.schedule.sequential`)
    and ``max_node_distance`` (m) between the first two end states."""
    from jaxdeploy.rods.gridshell.nets import chebyshev_net, hemisphere, step_for_cells
    from jaxdeploy.rods.gridshell.path import gridshell_path
    from jaxdeploy.rods.gridshell.schedule import sequential

    s = hemisphere(radius)
    net = chebyshev_net(s, step_for_cells(s, cells))
    if schedules is None:
        schedules = {"u_then_v": sequential(["u", "v"]), "v_then_u": sequential(["v", "u"])}
    out, ends = {}, []
    for label, sc in schedules.items():
        res = gridshell_path(net, s, frames=frames, supplies="rows", schedule=sc, **options)
        last = res["frames"][-1]
        ends.append(res["path"].nodes[-1])
        out[label] = {k: last[k] for k in ("converged", "stable", "min_eigenvalue", "energy_J", "apex_height", "bumps",
                                           "symmetry")}
        out[label]["bifurcations"] = len(res["bifurcations"])
        out[label]["solves"] = res["solves"]
        out[label]["seconds"] = res["seconds"]
    if len(ends) >= 2:
        out["max_node_distance"] = float(np.max(np.linalg.norm(ends[0] - ends[1], axis=1)))
    return out
