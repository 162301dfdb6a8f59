"""``jaxdeploy deploy-path gridshell ...``: a gridshell inflated from flat (Fig. 4b analogue).

Builds the Chebyshev net of ``--surface`` (radius ``--radius`` m, ``--cells`` cells across), lays it
flat on its footprint and inflates it along the inflation sequence
(:func:`jaxdeploy.rods.gridshell.path.gridshell_path`), ``--supplies single`` (one supply) or
``rows`` (one per family of grid lines) on ``--schedule FILE`` (a JSON schedule,
:mod:`jaxdeploy.rods.gridshell.schedule`; default: every supply alike). Writes
``DIR/gridshell_path.json``, ``DIR/gridshell_path.gif`` (and ``.mp4`` with ffmpeg),
``DIR/gridshell_path_strip.png`` and ``DIR/gridshell_path_pressure.png``.
"""

from __future__ import annotations

import os
import time

from jaxdeploy.jsonio import dump_json, schema_id, write_atomic

__all__ = ["SCHEMA", "run_gridshell_path", "gridshell_path_json"]

SCHEMA = schema_id("deploy-path-gridshell")


def gridshell_path_json(res, options) -> dict:
    """The JSON of a :func:`~jaxdeploy.rods.gridshell.path.gridshell_path` result."""
    return {"schema": SCHEMA, "units": "volume m^3, pressure Pa, lengths m, heights m, eigenvalues: see docs",
            "options": options, "supplies": list(res["supply_names"]), "radius": res["radius"],
            "frames": res["frames"], "bifurcations": res["bifurcations"], "snaps": res["snaps"],
            "final": res["final"], "solves": res["solves"], "seconds": res["seconds"]}


def run_gridshell_path(args) -> int:
    from jaxdeploy.apps.examples.gridshell import target_surface
    from jaxdeploy.rods.gridshell.nets import chebyshev_net, step_for_cells
    from jaxdeploy.rods.gridshell.path import SUPPLY_NAMES, gridshell_path
    from jaxdeploy.rods.gridshell.schedule import load_schedule

    if not (isinstance(args.frames, int) and args.frames >= 2):
        raise ValueError(f"--frames must be an integer >= 2, got {args.frames}")
    if args.supplies not in ("single", "rows"):
        raise ValueError(f"--supplies must be 'single' or 'rows', got {args.supplies!r}")
    if not args.cells >= 2:
        raise ValueError(f"--cells must be an integer >= 2, got {args.cells}")
    if not args.radius > 0:
        raise ValueError(f"--radius must be > 0 (m), got {args.radius}")
    schedule = load_schedule(args.schedule) if args.schedule else None
    if schedule is not None:
        schedule.check(SUPPLY_NAMES[args.supplies])
    t0 = time.perf_counter()
    s = target_surface(args.surface, args.radius, None)
    net = chebyshev_net(s, step_for_cells(s, args.cells))
    segs = 2 if args.n_segments is None else args.n_segments
    res = gridshell_path(net, s, frames=args.frames, supplies=args.supplies, schedule=schedule, segments=segs)
    opts = {"surface": args.surface, "radius": args.radius, "cells": args.cells, "frames": args.frames,
            "supplies": args.supplies, "schedule": None if schedule is None else schedule.to_dict(), "segments": segs}
    out = gridshell_path_json(res, opts)
    if args.out:
        from jaxdeploy.apps.plot.path3d import frame_strip, path3d_animation, pressure_fraction_figure

        os.makedirs(args.out, exist_ok=True)
        write_atomic(os.path.join(args.out, "gridshell_path.json"), dump_json(out))  # the numbers first
        files = {"strip": str(frame_strip(res, os.path.join(args.out, "gridshell_path_strip.png"))),
                 "pressure": str(pressure_fraction_figure(res, os.path.join(args.out, "gridshell_path_pressure.png"))),
                 "animation": [str(p) for p in path3d_animation(res, os.path.join(args.out, "gridshell_path.gif"))],
                 "frames": os.path.join(args.out, "gridshell_path.json")}
        out["files"] = files
        out["seconds_total"] = time.perf_counter() - t0
        write_atomic(files["frames"], dump_json(out))
    out["seconds_total"] = time.perf_counter() - t0
    if args.json:
        print(dump_json(out))
    else:
        fr = res["frames"]
        print(f"{len(fr)} frames: {sum(f['converged'] for f in fr)} converged, {sum(f['stable'] for f in fr)} stable; "
              f"{res['solves']} solves in {out['seconds_total']:.1f} s")
        for b in res["bifurcations"]:
            print(f"bifurcation at V = {b['volume'] * 1e6:.3f} mL: eigenvalue {b['eigenvalue_before']:.3g} -> "
                  f"{b['eigenvalue_after']:.3g}, mode symmetry {b['symmetry']}, branch {b['branch']}")
        print(f"bumps along the path: {[f['bumps'] for f in fr]}")
        print(f"final frame vs released dome: max node distance {res['final']['max_node_distance']:.3g} m")
    return 0 if all(f["converged"] for f in res["frames"]) else 1
