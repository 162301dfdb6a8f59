"""Subcommand ``reproduce``: every figure the library can make of the paper, and a validation report.

``jaxdeploy reproduce --out DIR [--quick] [--only KEY ...] [--no-progress]`` writes each figure
as PNG and SVG with its data as CSV into ``DIR``, then ``DIR/report.md`` and a self-contained
``DIR/report.html`` (validation table, virtual experiment, missing panels, environment,
timings); see :mod:`jaxdeploy.apps.reproduce`. ``--quick`` runs at reduced resolution (CI).
Prints one line per verdict count and the report's path; the exit code is 1 if any
validation row fails or a section raised, else 0.
"""

from __future__ import annotations

__all__ = ["register"]


def _run(args) -> int:
    from jaxdeploy.apps.reproduce import reproduce
    from jaxdeploy.apps.reproduce.report import counts

    rep = reproduce(args.out, quick=args.quick, only=args.only, progress=False if args.no_progress else None)
    c = counts(rep["rows"])
    errors = [e["key"] for e in rep["sections"] if e["error"]]
    missing = [f"{e['panels']}: {e['missing']}" for e in rep["sections"] if e["missing"]]
    print(f"validation: {c['pass']} pass, {c['explained']} explained, {c['fail']} fail ({len(rep['rows'])} rows); "
          f"{rep['seconds']:.1f} s")
    for m in missing:
        print(f"missing: {m}")
    if errors:
        print(f"sections that raised: {', '.join(errors)}")
    print(f"report: {rep['out']}/report.md, {rep['out']}/report.html")
    return 1 if c["fail"] or errors else 0


def register(subparsers) -> None:
    from jaxdeploy.apps.reproduce.registry import keys

    p = subparsers.add_parser("reproduce", help="regenerate the paper's figures and a validation report",
                              description=__doc__.split("\n\n")[0])
    p.add_argument("--out", default="out/paper", help="output folder (default out/paper)")
    p.add_argument("--quick", action="store_true",
                   help="reduced resolution (CI; meant to finish within 90 s on an idle 2-core machine)")
    p.add_argument("--only", nargs="+", default=None, metavar="KEY", choices=keys(),
                   help=f"run only these sections: {', '.join(keys())}")
    p.add_argument("--no-progress", action="store_true", help="no progress bar even on a terminal")
    p.set_defaults(func=_run)
