"""Runner of the hemisphere (or cap, paraboloid) gridshell example (paper Fig. 4): net, scene,
deployed solve and its comparison with the target, shared by ``jaxdeploy gridshell`` and the
reproduction report (``docs/theory/gridshells.md``)."""

from __future__ import annotations

import math
import time


def target_surface(surface="hemisphere", radius=0.25, height=None):
    """The CLI's target surface by name: ``hemisphere`` (of ``radius``), ``cap`` (default height the
    radius) or ``paraboloid`` (default height half the radius); SI units."""
    from jaxdeploy.rods.gridshell.nets import hemisphere, paraboloid, spherical_cap

    if surface == "hemisphere":
        if height is not None:
            raise ValueError(f"height is set by the radius for a hemisphere (give it only for 'cap' or 'paraboloid'), "
                             f"got {height!r}")
        return hemisphere(radius)
    if surface == "cap":
        return spherical_cap(radius, radius if height is None else height)
    if surface == "paraboloid":
        return paraboloid(radius, 0.5 * radius if height is None else height)
    raise ValueError(f"surface must be one of ('hemisphere', 'cap', 'paraboloid'), got {surface!r}")


def run_gridshell(surface="hemisphere", radius=0.25, cells=8, height=None, pressure=5e4, segments=2, stability=True,
                  weight=None):
    """``(net, shell, eq, summary dict)`` for the CLI's options (SI units; ``weight`` N/m or None:
    without it the deployed shape does not depend on ``pressure``, see :mod:`jaxdeploy.rods.gridshell`)."""
    import jax

    from jaxdeploy import _validate as V
    from jaxdeploy.rods.gridshell import compare_with_target, deploy, gridshell
    from jaxdeploy.rods.gridshell.nets import chebyshev_net, step_for_cells
    from jaxdeploy.rods.scenes.three_point import DEFAULT_LAW

    s = target_surface(surface, radius, height)
    V.finite("pressure", pressure)
    V.positive("stiffness", DEFAULT_LAW(pressure))  # before the net is built (gridshell() checks it only then)
    a = step_for_cells(s, cells)
    net = chebyshev_net(s, a)
    shell = gridshell(net, s, DEFAULT_LAW, pressure=pressure, segments=segments, weight=weight)
    t0 = time.perf_counter()
    eq = jax.block_until_ready(deploy(shell, stability=stability))
    compile_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    eq = jax.block_until_ready(deploy(shell, stability=stability))
    solve_s = time.perf_counter() - t0
    cmp = compare_with_target(shell, eq, net, s)
    summary = {
        "net": {
            "surface": surface, "cells": cells, "step": a, "n_rods": net.n_rods, "n_joints": net.n_joints,
            "n_elements": net.n_elements, "axis_half_extent": net.axis_half_extent,
            "diagonal_half_extent": net.diagonal_half_extent,
            "min_crossing_angle_deg": math.degrees(net.min_crossing_angle),
            "max_crossing_angle_deg": math.degrees(net.max_crossing_angle),
        },
        "deployed": {
            "converged": cmp["converged"], "stable": cmp["stable"], "apex_height": cmp["apex_height"],
            "rms_distance": cmp["rms_distance"], "max_distance": cmp["max_distance"],
            "max_axial_strain": cmp["max_axial_strain"],
            "max_crossing_angle_error_deg": math.degrees(cmp["max_crossing_angle_error"]),
            "max_attachment_error": cmp["max_attachment_error"], "solve_seconds": solve_s,
            "first_solve_seconds": compile_s, "unknowns": shell.model.n_x + shell.model.n_constraints,
            "segments_per_element": segments, "pressure": pressure, "weight": weight,
            "effects": list(shell.model.effects),
        },
    }
    return net, shell, eq, summary
