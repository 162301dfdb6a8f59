"""Runner of the hemisphere (or cap, paraboloid, or a surface file) gridshell example (paper Fig. 4): net, scene,
deployed solve and its comparison with the target, shared by ``jaxdeploy gridshell`` and the
reproduction report (``docs/theory/gridshells.md``)."""

from __future__ import annotations

import math
import time

__all__ = ["BUILT_IN_SURFACES", "is_surface_file", "target_surface", "run_gridshell"]


BUILT_IN_SURFACES = ("hemisphere", "cap", "paraboloid")


def is_surface_file(surface) -> bool:
    """``surface`` names a surface file (``.obj``, ``.stl``, ``.csv``) rather than a built-in."""
    from jaxdeploy.design.surface_targets import SURFACE_FORMATS

    return isinstance(surface, str) and surface.lower().rsplit(".", 1)[-1] in SURFACE_FORMATS and "." in surface


def target_surface(surface="hemisphere", radius=0.25, height=None, **file_options):
    """The target surface: a built-in by name (``radius``, ``height`` in m) or a surface file
    (:func:`jaxdeploy.design.surface_targets.load_surface` with ``file_options``)."""
    from jaxdeploy.rods.gridshell.nets import hemisphere, paraboloid, spherical_cap

    if is_surface_file(surface):
        from jaxdeploy.design.surface_targets import load_surface

        return load_surface(surface, **file_options)
    if surface == "hemisphere":
        if height is not None:
            raise ValueError(f"height is set by the radius for a hemisphere (give it only for 'cap' or 'paraboloid'), "
                             f"got {height!r}")
        s = hemisphere(radius)
    elif surface == "cap":
        s = spherical_cap(radius, radius if height is None else height)
    elif surface == "paraboloid":
        s = paraboloid(radius, 0.5 * radius if height is None else height)
    else:
        raise ValueError(f"surface must be one of {BUILT_IN_SURFACES} or a surface file (.obj, .stl, .csv), got "
                         f"{surface!r}")
    return s


def run_gridshell(surface="hemisphere", radius=0.25, cells=8, height=None, pressure=5e4, segments=2, stability=True,
                  weight=None, *, step=None, apex=None, generators=None, file_options=None):
    """``(net, shell, eq, summary dict)`` for the CLI's options (SI units; ``weight`` N/m or None:
    without it the deployed shape does not depend on ``pressure``, see :mod:`jaxdeploy.rods.gridshell`).
    ``surface``: a built-in name, a surface file, or a surface object; ``step`` (m) replaces
    ``cells``; ``apex``, ``generators``: the net's apex and generator directions
    (:func:`jaxdeploy.rods.gridshell.nets.target_net`)."""
    import jax

    from jaxdeploy import _validate as V
    from jaxdeploy.rods.gridshell import compare_with_target, solve_gridshell, gridshell
    from jaxdeploy.rods.gridshell.nets import AbstractSurface, FittedHeightSurface, degeneracy_report, target_net
    from jaxdeploy.rods.scenes.three_point import DEFAULT_LAW

    if isinstance(surface, AbstractSurface):
        s, name = surface, type(surface).__name__
    else:
        s, name = target_surface(surface, radius, height, **(file_options or {})), surface
    V.finite("pressure", pressure)
    V.positive("stiffness", DEFAULT_LAW(pressure))  # before the net is built (gridshell() checks it only then)
    net, s = target_net(s, step=step, cells=None if step is not None else cells, apex=apex, generators=generators)
    a = net.step
    shell = gridshell(net, s, DEFAULT_LAW, pressure=pressure, segments=segments, weight=weight)
    t0 = time.perf_counter()
    eq = jax.block_until_ready(solve_gridshell(shell, stability=stability))
    compile_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    eq = jax.block_until_ready(solve_gridshell(shell, stability=stability))
    solve_s = time.perf_counter() - t0
    cmp = compare_with_target(shell, eq, net, s)
    summary = {
        "net": {
            "surface": name, "cells": None if step is not None else cells, "step": a, "n_rods": net.n_rods, "n_joints": net.n_joints,
            "n_elements": net.n_elements, "axis_half_extent": net.axis_half_extent,
            "diagonal_half_extent": net.diagonal_half_extent,
            "min_crossing_angle_deg": math.degrees(net.min_crossing_angle),
            "max_crossing_angle_deg": math.degrees(net.max_crossing_angle),
            "degeneracy": degeneracy_report(net),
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
    if isinstance(s, FittedHeightSurface):
        summary["fit"] = {"rms": s.fit_rms, "max": s.fit_max, "sample_spacing": s.sample_spacing,
                          "apex": s.apex_point.tolist(), "generators": [list(d) for d in s.plane_generators()]}
    return net, shell, eq, summary
