"""Sequential deployment of a gridshell (beyond the paper): two supplies, one per family of grid
lines, inflated on schedules (default ``u`` then ``v``, and ``v`` then ``u``) from flat to full
deployment; their end states, each with its stability verdict and energy, and how far apart they are,
as they are and after the net's ``u <-> v`` reflection (:func:`jaxdeploy.rods.gridshell.path.gridshell_path`,
``docs/theory/path.md#gridshell-from-flat``)."""

from __future__ import annotations

import numpy as np

__all__ = ["schedule_end_states", "joint_positions", "swap_reflection_distance"]

#: The ``u <-> v`` reflection of a Chebyshev net on a surface of revolution: joint ``(i, j)`` to
#: ``(j, i)``, the point ``(x, y, z)`` to ``(y, x, z)`` (``mirror_diag`` of
#: :data:`jaxdeploy.rods.gridshell.path._D4`; it maps the ``u`` grid lines onto the ``v`` ones).
_SWAP = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])


def joint_positions(shell, X) -> np.ndarray:
    """The net joints' positions (n_joints, 3) m in the frame's nodes ``X`` (n_nodes, 3)."""
    return np.asarray(X)[[a for a, _ in shell.joint_nodes]]


def swap_reflection_distance(net, A, B) -> float:
    """Largest distance (m) between the joints ``A`` (n_joints, 3) and the ``u <-> v`` reflection of
    the joints ``B``: zero where ``B`` is the mirror image of ``A`` (:data:`_SWAP`)."""
    idx = {tuple(int(v) for v in ij): k for k, ij in enumerate(np.asarray(net.index))}
    img = [idx[(int(j), int(i))] for i, j in np.asarray(net.index)]
    return float(np.max(np.linalg.norm(np.asarray(A) - np.asarray(B)[img] @ _SWAP.T, axis=1)))


def schedule_end_states(radius: float = 0.25, cells: int = 4, frames: int = 5, schedules=None, **options) -> dict:
    """``{label: {converged, stable, min_eigenvalue, energy_J, apex_height, bumps, symmetry,
    bifurcations, snaps, solves, seconds}}`` for each schedule (default ``u_then_v`` and
    ``v_then_u``, :func:`jaxdeploy.rods.gridshell.schedule.sequential`), and for the first two end
    states: ``max_node_distance`` (m, every node), ``max_joint_distance`` (m, the joints) and
    ``max_joint_distance_swapped`` (m, after the ``u <-> v`` reflection of the second:
    :func:`swap_reflection_distance`; near zero: the two are mirror images, one state up to the
    net's symmetry), ``energy_difference_J``. ``ends``: the end frames' nodes (m)."""
    from jaxdeploy.rods.gridshell.nets import chebyshev_net, hemisphere, step_for_cells
    from jaxdeploy.rods.gridshell.path import gridshell_path
    from jaxdeploy.rods.gridshell.schedule import sequential

    s = hemisphere(radius)
    net = chebyshev_net(s, step_for_cells(s, cells))
    if schedules is None:
        schedules = {"u_then_v": sequential(["u", "v"]), "v_then_u": sequential(["v", "u"])}
    out, ends, joints, energies = {}, [], [], []
    for label, sc in schedules.items():
        res = gridshell_path(net, s, frames=frames, supplies="rows", schedule=sc, **options)
        last = res["frames"][-1]
        ends.append(res["path"].nodes[-1])
        joints.append(joint_positions(res["shell"], ends[-1]))
        energies.append(last["energy_J"])
        out[label] = {k: last[k] for k in ("converged", "stable", "min_eigenvalue", "energy_J", "apex_height", "bumps",
                                           "symmetry")}
        out[label]["all_converged"] = bool(res["path"].converged.all())
        out[label]["bifurcations"] = len(res["bifurcations"])
        out[label]["snaps"] = len(res["snaps"])
        out[label]["solves"] = res["solves"]
        out[label]["seconds"] = res["seconds"]
        out[label]["released_dome_distance"] = res["final"]["max_node_distance"]
    if len(ends) >= 2:
        out["max_node_distance"] = float(np.max(np.linalg.norm(ends[0] - ends[1], axis=1)))
        out["max_joint_distance"] = float(np.max(np.linalg.norm(joints[0] - joints[1], axis=1)))
        out["max_joint_distance_swapped"] = swap_reflection_distance(net, joints[0], joints[1])
        out["energy_difference_J"] = float(energies[0] - energies[1])
    out["ends"] = [np.asarray(e).tolist() for e in ends]
    return out
