"""Subcommand ``deploy-path``: the rod network's shape along its inflation sequence (Fig. 1b frames).

``jaxdeploy deploy-path SCENE [--frames N] [--out DIR] [--json] ...``: ``SCENE`` is ``wing`` (the
wing network of ``jaxdeploy wing``, under its weight) or a scene JSON file
(:meth:`jaxdeploy.rods.planar.scene.Scene.save`). Each element is inflated as the paper's core in a
shell as long as the element, all on one supply (:func:`jaxdeploy.rods.path.network_for_scene`).
Writes ``DIR/path_frames.json`` (schema :data:`jaxdeploy.rods.path.SCHEMA`),
``DIR/path_frames.png`` (the frames figure) and ``DIR/path.gif`` (``DIR/path.mp4`` too when
ffmpeg is installed). Exit 0 when every frame converged, 1 otherwise, 2 on invalid input.
"""

from __future__ import annotations

import os

from jaxdeploy.jsonio import dump_json, write_atomic

__all__ = ["register"]


def _scene(name, weight):
    from jaxdeploy.rods.planar.scene import Scene

    if name == "wing":
        from jaxdeploy.rods.scenes.wing import wing_scene

        return wing_scene(weight=weight if weight > 0 else None)
    if not os.path.exists(name):  # a folder or an unreadable file: Scene.load says which
        raise ValueError(f"SCENE must be 'wing' or a scene JSON file, got {name!r} (no such file)")
    return Scene.load(name)


def _run(args) -> int:
    import time

    if args.scene == "gridshell":  # a gridshell inflated from flat (3D path)
        from jaxdeploy.apps.cli._path_gridshell import run_gridshell_path

        return run_gridshell_path(args)

    from jaxdeploy.rods.path import deployment_path, network_for_scene

    if not (isinstance(args.frames, int) and args.frames >= 2):
        raise ValueError(f"--frames must be an integer >= 2, got {args.frames}")
    if args.weight < 0:
        raise ValueError(f"--weight must be >= 0 (N/m; 0: no weight), got {args.weight}")
    if not 0 <= args.fluctuation <= 10:
        raise ValueError(f"--fluctuation must be in [0, 10] (fraction of P_p), got {args.fluctuation}")
    t0 = time.perf_counter()
    scene = _scene(args.scene, args.weight)
    network = network_for_scene(scene, fluctuation=args.fluctuation, seed=args.seed)
    pr = deployment_path(scene, network, frames=args.frames, n_segments=16 if args.n_segments is None else args.n_segments,
                         nucleation=args.nucleation, inflation_steps=args.inflation_steps)
    out = pr.to_dict()
    out.update(scene=args.scene, fluctuation=args.fluctuation, seed=args.seed)
    files = {}
    if args.out:
        from jaxdeploy.apps.plot.path import path_animation, path_figure

        os.makedirs(args.out, exist_ok=True)
        label = "wing" if args.scene == "wing" else os.path.basename(args.scene)
        files["figure"] = str(path_figure(pr, os.path.join(args.out, "path_frames.png"), title=label))
        anim = path_animation(pr, os.path.join(args.out, "path.gif"), title=label)
        files["animation"] = [str(p) for p in anim]
        files["frames"] = os.path.join(args.out, "path_frames.json")
        out["files"] = files
        out["seconds_total"] = time.perf_counter() - t0
        write_atomic(files["frames"], dump_json(out))
    out["seconds_total"] = time.perf_counter() - t0
    if args.json:
        if not args.nodes:
            for fr in out["frames"]:
                fr.pop("nodes_m", None)
        print(dump_json(out))
    else:
        n_ok = int(pr.converged.sum())
        print(f"{len(pr.volume)} frames to V = {pr.volume[-1] * 1e6:.3f} mL: {n_ok} converged, "
              f"{int(pr.stable.sum())} stable; {pr.info['solves']} solves in {out['seconds_total']:.1f} s")
        for b in pr.bifurcations:
            print(f"bifurcation at V = {b['volume'] * 1e6:.4f} mL (P = {b['pressure'] / 1e3:.2f} kPa), mode in "
                  f"{b['mode']['dominant_element']}, branch taken {b['branch']}")
        for s in pr.snaps:
            print(f"snap in V = [{s['volume_interval'][0] * 1e6:.4f}, {s['volume_interval'][1] * 1e6:.4f}] mL: "
                  f"jump {s['jump_m'] * 1e3:.1f} mm ({s['cause']})")
        for k, v in files.items():
            print(f"{k}: {v}")
    return 0 if pr.ok else 1


def register(subparsers) -> None:
    p = subparsers.add_parser("deploy-path", help="the rod network's shape along its inflation sequence (Fig. 1b)")
    p.add_argument("scene", help="'wing', 'gridshell' (inflated from flat, 3D) or a scene JSON file")
    p.add_argument("--frames", type=int, default=24, help="frames from 0 to full deployment (default 24)")
    p.add_argument("--out", default=None, help="folder for path_frames.json, path_frames.png and path.gif")
    p.add_argument("--json", action="store_true", help="print the frames JSON (without nodes unless --nodes)")
    p.add_argument("--nodes", action="store_true", help="with --json: include the node positions")
    p.add_argument("--n-segments", type=int, default=None, help="segments per element (default 16; gridshell 2)")
    p.add_argument("--surface", default="hemisphere", choices=("hemisphere", "cap", "paraboloid"),
                   help="gridshell only: target surface (default hemisphere)")
    p.add_argument("--radius", type=float, default=0.25, help="gridshell only: footprint radius, m (default 0.25)")
    p.add_argument("--cells", type=int, default=8, help="gridshell only: net cells across (default 8)")
    p.add_argument("--supplies", default="single", help="gridshell only: 'single' or 'rows' (one per grid family)")
    p.add_argument("--schedule", default=None, help="gridshell only: JSON injection schedule of the supplies")
    p.add_argument("--nucleation", default="start", choices=("start", "end", "centre"),
                   help="where each bulge nucleates along its element (default start)")
    p.add_argument("--fluctuation", type=float, default=0.15,
                   help="plateau fluctuation F, fraction of P_p (default the paper's 0.15; 0: none)")
    p.add_argument("--seed", type=int, default=0, help="seed of the fluctuations (default 0)")
    p.add_argument("--weight", type=float, default=0.002, help="wing only: weight per length, N/m (default 0.002)")
    p.add_argument("--inflation-steps", type=int, default=2400, help="volume steps of the inflation sequence")
    p.set_defaults(func=_run)
