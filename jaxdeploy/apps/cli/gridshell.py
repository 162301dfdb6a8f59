"""``jaxdeploy gridshell``: Chebyshev net of a target surface, the gridshell deployed from it,
its deviation from the target; JSON and figures (paper Fig. 4 analogue)."""

from __future__ import annotations

import os

from jaxdeploy.apps.examples.gridshell import run_gridshell
from jaxdeploy.jsonio import dump_json, with_schema, write_atomic

__all__ = ["register"]


def _gridshell(args) -> int:
    if args.cells < 2:
        raise ValueError(f"cells must be an integer >= 2, got {args.cells}")
    if args.iterations is not None and not args.design:
        raise ValueError("--iterations needs --design (the correction design's iterations)")
    args.iterations = 10 if args.iterations is None else args.iterations
    if args.iterations < 1:
        raise ValueError(f"iterations must be an integer >= 1, got {args.iterations}")
    if args.segments < 1:  # before the net is built (run_gridshell would refuse it only then)
        raise ValueError(f"segments must be an integer >= 1, got {args.segments}")
    if not args.no_plot and os.path.exists(args.out) and not os.path.isdir(args.out):
        raise ValueError(f"--out {args.out!r} is a file; it must be a folder (the figures and gridshell.json go there)")
    if args.surface == "hemisphere" and args.height is not None:
        raise ValueError(f"--height is set by --radius for a hemisphere (give it for cap or paraboloid), "
                         f"got {args.height}")
    if args.weight is not None and not args.weight >= 0:
        raise ValueError(f"weight must be a number >= 0 (N/m), got {args.weight}")
    net, shell, eq, out = run_gridshell(args.surface, args.radius, args.cells, args.height, args.pressure,
                                        args.segments, weight=args.weight)
    if args.design:
        from jaxdeploy.design.gridshell import correct_lengths
        from jaxdeploy.rods.gridshell.nets import hemisphere, paraboloid, spherical_cap

        s = {"hemisphere": lambda: hemisphere(args.radius),
             "cap": lambda: spherical_cap(args.radius, args.radius if args.height is None else args.height),
             "paraboloid": lambda: paraboloid(args.radius, 0.5 * args.radius if args.height is None else args.height),
             }[args.surface]()
        r = correct_lengths(shell, net, s, iterations=args.iterations)
        out["design"] = {"rms_distance_before": r.rms_distance_before, "rms_distance_after": r.rms_distance_after,
                         "iterations": r.iterations, "converged": r.converged, "status": r.status,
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
        out["files"] = out["figures"] + [os.path.join(args.out, "gridshell.json")]
        write_atomic(out["files"][-1], dump_json(with_schema("gridshell", out)))
    if args.json:
        print(dump_json(with_schema("gridshell", out)))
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
    p.add_argument("--weight", type=float, default=None,
                   help="element weight per length, N/m (gravity; without it the shape does not depend on --pressure)")
    p.add_argument("--segments", type=int, default=2, help="edges per element (error ~ segments^-2)")
    p.add_argument("--design", action="store_true", help="correct the element lengths towards the target (Adam)")
    p.add_argument("--iterations", type=int, default=None, help="with --design: correction design iterations (default 10)")
    p.add_argument("--out", default="out/gridshell", help="figure folder")
    p.add_argument("--no-plot", action="store_true", help="skip the figures")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=_gridshell)
