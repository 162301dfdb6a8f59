"""``jaxdeploy gridshell``: Chebyshev net of a target surface, the gridshell deployed from it,
its deviation from the target; JSON and figures (paper Fig. 4 analogue)."""

from __future__ import annotations

import os

from jaxdeploy.apps.examples.gridshell import BUILT_IN_SURFACES, is_surface_file, run_gridshell, target_surface
from jaxdeploy.jsonio import dump_json, with_schema, write_atomic

__all__ = ["register"]


def _gridshell(args) -> int:
    args.cells_given = args.cells is not None
    args.cells = 8 if args.cells is None else args.cells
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
    is_file = is_surface_file(args.surface)
    if not is_file and args.surface not in BUILT_IN_SURFACES:
        raise ValueError(f"--surface must be one of {BUILT_IN_SURFACES} or a surface file (.obj, .stl, .csv), got "
                         f"{args.surface!r}")
    if not is_file:
        for opt in ("units", "scale", "knots", "smoothing"):
            if getattr(args, opt) is not None:
                raise ValueError(f"--{opt} applies to a surface file (.obj, .stl, .csv), not to {args.surface!r}")
    if args.step is not None and args.cells_given:
        raise ValueError("give --step or --cells, not both")
    if args.surface == "hemisphere" and args.height is not None:
        raise ValueError(f"--height is set by --radius for a hemisphere (give it for cap or paraboloid), "
                         f"got {args.height}")
    if args.weight is not None and not args.weight >= 0:
        raise ValueError(f"weight must be a number >= 0 (N/m), got {args.weight}")
    fopts = {k: v for k, v in (("units", args.units), ("scale", args.scale), ("knots", args.knots),
                                ("smoothing", args.smoothing)) if v is not None}
    s = target_surface(args.surface, args.radius, args.height, **fopts)
    net, shell, eq, out = run_gridshell(s, args.radius, args.cells, args.height, args.pressure, args.segments,
                                        weight=args.weight, step=args.step, apex=args.apex, generators=(
                                            None if args.generators is None else
                                            [args.generators[:2], args.generators[2:]]))
    out["net"]["surface"] = args.surface
    lengths = None
    if args.design:
        from jaxdeploy.design.gridshell import correct_lengths

        r = correct_lengths(shell, net, s, iterations=args.iterations)
        lengths = r.lengths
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
        out["files"] = list(out["figures"])
        if not args.no_fabrication:
            import jax

            from jaxdeploy.apps.fabrication import write_fabrication
            from jaxdeploy.apps.plot.viewer3d import write_viewer
            from jaxdeploy.rods.gridshell import solve_gridshell, with_lengths

            frames, labels = [eq], ["released net"]
            if lengths is not None:
                frames.append(jax.block_until_ready(solve_gridshell(with_lengths(shell, lengths))))
                labels.append("designed lengths")
            fab = write_fabrication(args.out, net, shell, frames[-1], lengths=lengths, supplies=args.supplies,
                                    pressure=args.pressure, shell_radius=args.shell_radius, shell_ratio=args.shell_ratio)
            viewer = str(write_viewer(os.path.join(args.out, "viewer.html"), s, net, shell, frames, labels,
                                      title=f"gridshell on {os.path.basename(args.surface)}"))
            out["fabrication"] = {"files": fab["files"], "svg_extent_mm": fab["svg_extent_mm"], "viewer": viewer}
            out["files"] += fab["files"] + [viewer]
        out["files"].append(os.path.join(args.out, "gridshell.json"))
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
    p.add_argument("--surface", default="hemisphere",
                   help="hemisphere, cap, paraboloid, or a surface file: an OBJ/STL mesh or a CSV x,y,z height grid "
                        "(a height field over its footprint)")
    p.add_argument("--units", default=None, help="surface file units: m (default), cm, mm, in, ft")
    p.add_argument("--scale", type=float, default=None, help="surface file: m per file unit (overrides --units)")
    p.add_argument("--knots", type=int, default=None, help="surface file: spline intervals of the fit (default 32)")
    p.add_argument("--smoothing", type=float, default=None, help="surface file: fit smoothing (default 1e-6)")
    p.add_argument("--step", type=float, default=None, help="net edge length, m (instead of --cells)")
    p.add_argument("--apex", type=float, nargs=2, default=None, metavar=("X", "Y"),
                   help="net apex (plane point, m; default: the highest point / the built-in's pole)")
    p.add_argument("--generators", type=float, nargs=4, default=None, metavar=("DX1", "DY1", "DX2", "DY2"),
                   help="the two generator directions in the plane (default: footprint principal axes)")
    p.add_argument("--supplies", default="one", choices=("one", "family"),
                   help="cut list: one supply, or one per grid-line family")
    p.add_argument("--shell-radius", type=float, default=9.1e-3, help="cut list: shell radius R_s, m (paper: 9.1 mm)")
    p.add_argument("--shell-ratio", type=float, default=1.75, help="cut list: L_s / L (paper: 17.5 cm / 10 cm)")
    p.add_argument("--no-fabrication", action="store_true",
                   help="skip the fabrication files and the 3D viewer (written to --out otherwise)")
    p.add_argument("--radius", type=float, default=0.25, help="sphere radius or base radius, m")
    p.add_argument("--height", type=float, default=None, help="cap / paraboloid height, m")
    p.add_argument("--cells", type=int, default=None, help="net steps from the apex to the boundary along a generator (8)")
    p.add_argument("--pressure", type=float, default=5e4, help="supply pressure, Pa (sets B_eq(P))")
    p.add_argument("--weight", type=float, default=None,
                   help="element weight per length, N/m (gravity; without it the shape does not depend on --pressure)")
    p.add_argument("--segments", type=int, default=2, help="edges per element (error ~ segments^-2)")
    p.add_argument("--design", action="store_true", help="correct the element lengths towards the target (Adam)")
    p.add_argument("--iterations", type=int, default=None, help="with --design: correction design iterations (default 10)")
    p.add_argument("--out", default="out/gridshell", help="folder of the figures, fabrication files and viewer.html")
    p.add_argument("--no-plot", action="store_true", help="skip the figures")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=_gridshell)
