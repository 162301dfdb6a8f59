"""``jaxdeploy gridshell``: Chebyshev net of a target surface, the gridshell deployed from it,
its deviation from the target; JSON and figures (paper Fig. 4 analogue)."""

from __future__ import annotations

import math
import os
import time

from jaxdeploy.jsonio import dump_json


def run_gridshell(surface="hemisphere", radius=0.25, cells=8, height=None, pressure=5e4, segments=2, stability=True):
    """``(net, shell, eq, summary dict)`` for the CLI's options (SI units)."""
    import jax

    from jaxdeploy.rods.gridshell import compare_with_target, deploy, gridshell
    from jaxdeploy.rods.nets import chebyshev_net, hemisphere, paraboloid, spherical_cap, step_for_cells
    from jaxdeploy.rods.scenes.three_point import DEFAULT_LAW

    if surface == "hemisphere":
        s = hemisphere(radius)
    elif surface == "cap":
        s = spherical_cap(radius, radius if height is None else height)
    elif surface == "paraboloid":
        s = paraboloid(radius, 0.5 * radius if height is None else height)
    else:
        raise ValueError(f"surface must be one of ('hemisphere', 'cap', 'paraboloid'), got {surface!r}")
    a = step_for_cells(s, cells)
    net = chebyshev_net(s, a)
    shell = gridshell(net, s, DEFAULT_LAW, pressure=pressure, segments=segments)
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
            "segments_per_element": segments, "pressure": pressure,
        },
    }
    return net, shell, eq, summary


def _gridshell(args) -> int:
    if args.cells < 2:
        raise ValueError(f"cells must be an integer >= 2, got {args.cells}")
    if args.iterations < 1:
        raise ValueError(f"iterations must be an integer >= 1, got {args.iterations}")
    net, shell, eq, out = run_gridshell(args.surface, args.radius, args.cells, args.height, args.pressure,
                                        args.segments)
    if args.design:
        from jaxdeploy.design.gridshell import correct_lengths
        from jaxdeploy.rods.nets import hemisphere, paraboloid, spherical_cap

        s = {"hemisphere": lambda: hemisphere(args.radius),
             "cap": lambda: spherical_cap(args.radius, args.radius if args.height is None else args.height),
             "paraboloid": lambda: paraboloid(args.radius, 0.5 * args.radius if args.height is None else args.height),
             }[args.surface]()
        r = correct_lengths(shell, net, s, iterations=args.iterations)
        out["design"] = {"rms_distance_before": r.rms_distance_before, "rms_distance_after": r.rms_distance_after,
                         "iterations": r.iterations, "converged": r.converged,
                         "seconds_per_iteration": r.seconds_per_iteration,
                         "max_length_change": float(abs(r.lengths / shell.element_lengths - 1).max())}
    if not args.no_plot:
        from jaxdeploy.apps.plot.gridshell import plot_crossing_angles, plot_deployed, plot_flat_pattern

        os.makedirs(args.out, exist_ok=True)
        out["figures"] = [
            str(plot_flat_pattern(net, os.path.join(args.out, "gridshell_flat_pattern.png"))),
            str(plot_deployed(shell, eq, net, os.path.join(args.out, "gridshell_deployed.png"))),
            str(plot_crossing_angles(net, os.path.join(args.out, "gridshell_crossing_angles.png"))),
        ]
        with open(os.path.join(args.out, "gridshell.json"), "w") as fh:
            fh.write(dump_json(out))
    if args.json:
        print(dump_json(out))
    else:
        n, d = out["net"], out["deployed"]
        print(f"net: {n['n_rods']} rods, {n['n_joints']} joints, {n['n_elements']} elements, step {n['step']:.4g} m, "
              f"crossing angles {n['min_crossing_angle_deg']:.1f}..{n['max_crossing_angle_deg']:.1f} deg")
        print(f"deployed: converged={d['converged']} stable={d['stable']} apex {d['apex_height']:.4g} m, "
              f"RMS distance {d['rms_distance']:.3g} m, max {d['max_distance']:.3g} m, solve {d['solve_seconds']:.2f} s")
        if "design" in out:
            g = out["design"]
            print(f"design: RMS distance {g['rms_distance_before']:.3g} -> {g['rms_distance_after']:.3g} m "
                  f"in {g['iterations']} iterations")
    return 0 if out["deployed"]["converged"] else 1


def register(subparsers) -> None:
    p = subparsers.add_parser("gridshell", help="Chebyshev-net gridshell deployed onto a target surface (Fig. 4)")
    p.add_argument("--surface", default="hemisphere", choices=("hemisphere", "cap", "paraboloid"))
    p.add_argument("--radius", type=float, default=0.25, help="sphere radius or base radius, m")
    p.add_argument("--height", type=float, default=None, help="cap / paraboloid height, m")
    p.add_argument("--cells", type=int, default=8, help="net steps from the apex to the boundary along a generator")
    p.add_argument("--pressure", type=float, default=5e4, help="supply pressure, Pa (sets B_eq(P))")
    p.add_argument("--segments", type=int, default=2, help="edges per element (error ~ segments^-2)")
    p.add_argument("--design", action="store_true", help="correct the element lengths towards the target (Adam)")
    p.add_argument("--iterations", type=int, default=10, help="correction design iterations")
    p.add_argument("--out", default="out/gridshell", help="figure folder")
    p.add_argument("--no-plot", action="store_true", help="skip the figures")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=_gridshell)
