"""Subcommand ``design``: the design examples, each writing a figure and a JSON report.

``jaxdeploy design wing [--out DIR] [--steps N]``: the wing network matched to its embedded
target outline from a deliberately wrong design (the README's main job); writes
``DIR/wing.png`` (target, start, result, history) and ``DIR/wing.json`` (design, scene,
history and the report, with ``rms_over_span``).
``jaxdeploy design loop``: inner-supply pressure of the two-element loop for a target inner
amplitude (``DIR/loop.png``, ``DIR/loop.json``).
``jaxdeploy design shell``: shell ratio of the four-tube network for synchronised deployment
with a margin (``DIR/shell.png``, ``DIR/shell.json``).
``jaxdeploy design sensitivity``: which wing parameters move the tip most (ranked Jacobian and
a vmap sweep; ``DIR/sensitivity.png``, ``DIR/sensitivity.json``).

The report is also printed as JSON on stdout. Default ``DIR``: ``out/design``.
"""

from __future__ import annotations

from jaxdeploy.jsonio import dump_json

_KEEP = ("example", "rms_over_span", "meets_goal", "iterations", "seconds_incl_compile", "status",
         "amplitude_over_lo", "amplitude_error_over_lo", "meets_1e-4", "reconfiguration_over_lo", "P_i_pa",
         "shell_ratio", "drop", "synchrony_margin", "meets_margin", "lengths_by_tip_motion", "elapsed_s")


def _run(args) -> int:
    from jaxdeploy.apps.examples import design as X

    if args.steps is not None and args.steps < 1:
        raise ValueError(f"--steps must be an integer >= 1, got {args.steps}")
    kw = {} if args.steps is None else {"steps": args.steps}
    progress = False if args.no_progress else None
    if args.example == "wing":
        rep, paths = X.run_wing(args.out, progress=progress, **kw)
    elif args.example == "loop":
        rep, paths = X.run_loop(args.out, progress=progress, **kw)
    elif args.example == "shell":
        rep, paths = X.run_shell(args.out, progress=progress, **kw)
    else:
        rep, paths = X.run_sensitivity(args.out)
    summary = {k: rep[k] for k in _KEEP if k in rep}
    summary["files"] = paths
    print(dump_json(summary))
    ok = rep.get("meets_goal", rep.get("meets_1e-4", rep.get("meets_margin", True)))
    return 0 if ok else 1


def register(subparsers) -> None:
    p = subparsers.add_parser("design", help="inverse design examples (wing, loop, shell, sensitivity)",
                              description=__doc__.split("\n\n")[0])
    p.add_argument("example", choices=("wing", "loop", "shell", "sensitivity"), help="which design example")
    p.add_argument("--out", default="out/design", help="output folder for the figure and JSON (default out/design)")
    p.add_argument("--steps", type=int, default=None, help="iterations at most (default: the example's)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar even on a terminal")
    p.set_defaults(func=_run)
