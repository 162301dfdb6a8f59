"""Subcommand ``design``: run a design spec file, or one of the design examples.

``jaxdeploy design SPEC.json [--out DIR] [--json] [--steps N] [--starts K]``: the design
problem stated by the spec (:mod:`jaxdeploy.design.spec`; copy ``design_examples/wing.json``
as a template); writes ``DIR/<name>.json`` (design, scene, history, report) and
``DIR/<name>.png`` (target, start and result outlines with the loss history). ``--json``
prints one JSON object: ``parameters`` (final value of every key), ``rms_over_span`` (with
an outline objective), ``status``, ``iterations``, ``files`` and the rest of the report;
without it a one-line summary. ``--starts K``: K Latin-hypercube starts in the bounded
parameters, best kept, all reported (``starts``); ``--screen`` first evaluates every start in
one vmapped call (the sweep machinery) and skips those that cannot be solved. A spec with
``tolerances`` and ``outputs`` sections gets a first-order tolerance table at the final
design in its report (``tolerance``: each output's ``std_linear`` and its largest variance
shares; ``jaxdeploy tolerance`` adds the Monte Carlo); ``--no-tolerances`` skips it. Exit code 0 when the run converged
(``status`` ``target_loss``, ``gtol`` or ``ftol``) or used its steps, 1 when it failed. A spec of
``"kind": "gridshell"`` (``design_examples/gridshell_hemisphere.json``, ``gridshell_paraboloid.json``,
``docs/theory/gridshells.md#design-specs``) runs the same way; its report adds ``surface``
(``rms_before``, ``rms_after``, ``max_before``, ``max_after``, m) and ``DIR`` also gets the
fabrication files and ``viewer.html`` of the design.

``jaxdeploy design wing [--out DIR] [--steps N] [--checkpoint PATH.npz]``: the wing network
matched to its target outline from a deliberately wrong design; runs
``design_examples/wing.json`` through the same spec path as any spec
(:func:`jaxdeploy.design.wing.wing_job`), checkpoints included.
``jaxdeploy design loop``: inner-supply pressure of the two-element loop for a target inner
amplitude (``DIR/loop.png``, ``DIR/loop.json``).
``jaxdeploy design shell``: shell ratio of the four-tube network for synchronised deployment
with a margin (``DIR/shell.png``, ``DIR/shell.json``).
``jaxdeploy design sensitivity``: which wing parameters move the tip most (ranked Jacobian and
a vmap sweep; ``DIR/sensitivity.png``, ``DIR/sensitivity.json``).

The examples print their report as JSON on stdout. Default ``DIR``: ``out/design``.
"""

from __future__ import annotations

import os

from jaxdeploy.jsonio import dump_json, with_schema

__all__ = ["EXAMPLES", "register"]

EXAMPLES = ("wing", "loop", "shell", "sensitivity")
_KEEP = ("example", "rms_over_span", "meets_goal", "iterations", "seconds_incl_compile", "status",
         "amplitude_over_lo", "amplitude_error_over_lo", "meets_1e-4", "reconfiguration_over_lo", "P_i_pa",
         "shell_ratio", "drop", "synchrony_margin", "meets_margin", "lengths_by_tip_motion", "elapsed_s")


def _run_spec(args) -> int:
    from jaxdeploy.apps.examples import design as X

    if not os.path.exists(args.example):
        raise ValueError(f"design spec {args.example!r} does not exist (or name an example: {list(EXAMPLES)})")
    if args.starts is not None and args.starts < 1:
        raise ValueError(f"--starts must be an integer >= 1, got {args.starts}")
    progress = False if args.no_progress else None
    if args.screen and args.starts is None:
        raise ValueError("--screen applies with --starts K")
    if args.checkpoint is not None and args.starts is not None:
        raise ValueError("--checkpoint applies to a single run, not with --starts")
    if args.checkpoint_every is not None and args.checkpoint_every < 1:
        raise ValueError(f"--checkpoint-every must be an integer >= 1, got {args.checkpoint_every}")
    rep, paths = X.run_spec_file(args.example, args.out, steps=args.steps, progress=progress, starts=args.starts,
                                 seed=args.seed, screen=args.screen,
                                 checkpoint=True if args.checkpoint is None else args.checkpoint,
                                 checkpoint_every=args.checkpoint_every, tolerances=not args.no_tolerances)
    rep["files"] = paths
    if args.json:
        print(dump_json(with_schema("design.report", rep)))
    else:
        rms = rep.get("rms_over_span")
        extra = "" if rms is None else f", rms/span {rms:.3e}"
        print(f"{rep['name']}: {rep['status']} after {rep['iterations']} iterations, loss {rep['loss']:.3e}{extra}; "
              f"files {paths}")
        if "tolerance" in rep:
            print(_tolerance_lines(rep["tolerance"]))
    return 1 if rep["status"] == "failed" else 0


def _tolerance_lines(table) -> str:
    """The report's tolerance table as text, one line per output."""
    if "error" in table:
        return f"tolerance table: not computed: {table['error']}"
    lines = ["tolerance table (first order): output, nominal, std, largest shares"]
    for o in table["outputs"]:
        top = ", ".join(f"{c['tolerance']} {100 * c['share']:.0f}%" for c in o["largest"]) or "-"
        lines.append(f"  {o['name']}: {o['nominal']:.6g} +- {o['std_linear']:.3g} ({top})")
    return "\n".join(lines)


def _run(args) -> int:
    from jaxdeploy.apps.examples import design as X

    if args.steps is not None and args.steps < 1:
        raise ValueError(f"--steps must be an integer >= 1, got {args.steps}")
    if args.example not in EXAMPLES:
        return _run_spec(args)
    if args.starts is not None:
        raise ValueError(f"--starts applies to spec files, not to the example {args.example!r}")
    if args.checkpoint_every is not None and args.checkpoint_every < 1:
        raise ValueError(f"--checkpoint-every must be an integer >= 1, got {args.checkpoint_every}")
    if (args.checkpoint is not None or args.checkpoint_every is not None) and args.example != "wing":
        raise ValueError(f"--checkpoint applies to spec files and to the example 'wing' (a spec run), not to the "
                         f"example {args.example!r}")
    kw = {} if args.steps is None else {"steps": args.steps}
    progress = False if args.no_progress else None
    if args.example == "wing":
        rep, paths = X.run_wing(args.out, progress=progress, checkpoint=True if args.checkpoint is None else
                                args.checkpoint, checkpoint_every=args.checkpoint_every, **kw)
    elif args.example == "loop":
        rep, paths = X.run_loop(args.out, progress=progress, **kw)
    elif args.example == "shell":
        rep, paths = X.run_shell(args.out, progress=progress, **kw)
    else:
        rep, paths = X.run_sensitivity(args.out)
    summary = {k: rep[k] for k in _KEEP if k in rep}
    if "parameters" in rep:
        summary["parameters"] = rep["parameters"]
    summary["files"] = paths
    print(dump_json(with_schema("design.example", summary)))
    ok = rep.get("meets_goal", rep.get("meets_1e-4", rep.get("meets_margin", True)))
    return 0 if ok else 1


def register(subparsers) -> None:
    p = subparsers.add_parser("design", help="inverse design from a spec file, or the examples (wing, loop, shell, "
                                             "sensitivity)", description=__doc__.split("\n\n")[0])
    p.add_argument("example", metavar="SPEC_OR_EXAMPLE",
                   help=f"a design spec (.json), or an example: {', '.join(EXAMPLES)}")
    p.add_argument("--out", default="out/design", help="output folder for the figure and JSON (default out/design)")
    p.add_argument("--steps", type=int, default=None, help="iterations at most (default: the spec's or example's)")
    p.add_argument("--json", action="store_true", help="print the report as one JSON object (spec files)")
    p.add_argument("--starts", type=int, default=None, help="K Latin-hypercube starts, best kept (spec files)")
    p.add_argument("--seed", type=int, default=0, help="seed of the starts (default 0)")
    p.add_argument("--screen", action="store_true",
                   help="with --starts: evaluate all starts in one vmapped call first, skip unsolvable ones")
    p.add_argument("--checkpoint", default=None, metavar="PATH.npz",
                   help="checkpoint file (spec files and 'wing'): written atomically, resumed when it exists; a truncated or "
                        "foreign file is refused, never overwritten")
    p.add_argument("--checkpoint-every", type=int, default=None, metavar="N",
                   help="iterations between checkpoints (default: the spec's, else 10)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar even on a terminal")
    p.add_argument("--no-tolerances", action="store_true",
                   help="spec files: no first-order tolerance table in the report (default: one when the spec has "
                        "a 'tolerances' section)")
    p.set_defaults(func=_run)
