"""Subcommand ``tolerance``: fabrication tolerance analysis of a design spec.

``jaxdeploy tolerance SPEC.json [--samples K] [--seed S] [--out DIR] [--json]``: the spec's
``tolerances`` and ``outputs`` sections (:mod:`jaxdeploy.design.tolerance_spec`) propagated
to first order (``J Sigma J^T``, variance shares) and by a Monte Carlo of ``K`` equilibria
(:mod:`jaxdeploy.design.tolerance`). Writes ``DIR/<name>.tolerance.json`` and the figures
``DIR/<name>.tornado.png`` (variance shares), ``DIR/<name>.histograms.png`` (Monte Carlo
against the first-order normal) and ``DIR/<name>.shapes.png`` (nominal shape and sampled
shapes; a gridshell's profile). A gridshell spec (``"kind": "gridshell"``) reads the same
sections (``docs/theory/tolerance.md#gridshells``). ``--json`` prints the report: ``outputs[{name, nominal, mean, std_linear, std_mc,
stderr_mc, q05, q95, ...}]``, ``contributions{output: {tolerance: share}}``, ``samples``,
``failed`` (and ``failed_indices``), ``seconds`` (Monte Carlo wall time, compilation
included), ``samples_per_second`` and ``samples_per_second_warm`` (process 0's rate after its first
batch, which holds the compilation, times the number of processes).

Spread over processes with ``jax.distributed``: ``--processes P`` launches ``P`` local
processes joined on the loopback (127.0.0.1, a free port); ``--coordinator HOST:PORT
--process-id I --num-processes P`` joins a run started the same way on other machines
(process 0 serves at HOST:PORT and writes the outputs). Every process waits at most
``--timeout`` seconds for the others to join. The numbers do not depend on the partition.

Exit code 0 when at least two samples were usable, 1 otherwise, 2 for refused input.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time

from jaxdeploy.jsonio import dump_json, read_json, with_schema

__all__ = ["register"]

_SCHEMA = "tolerance"


def _check(args):
    if not os.path.isfile(args.spec):
        raise ValueError(f"SPEC {args.spec!r} does not exist (give a design spec .json with 'tolerances' and 'outputs')")
    if args.samples < 2:
        raise ValueError(f"--samples must be an integer >= 2, got {args.samples}")
    if args.processes < 1:
        raise ValueError(f"--processes must be an integer >= 1, got {args.processes}")
    if args.batch_size < 1:
        raise ValueError(f"--batch-size must be an integer >= 1, got {args.batch_size}")
    if args.max_steps < 1:
        raise ValueError(f"--max-steps must be an integer >= 1, got {args.max_steps}")
    if not 0 <= args.seed < 2**32:
        raise ValueError(f"--seed must be an integer in [0, 2**32), got {args.seed}")
    if args.keep_shapes < 0:
        raise ValueError(f"--keep-shapes must be an integer >= 0, got {args.keep_shapes}")
    if not args.timeout > 0:
        raise ValueError(f"--timeout must be > 0 seconds, got {args.timeout}")
    joined = [args.coordinator is not None, args.process_id is not None, args.num_processes is not None]
    if any(joined) and not all(joined):
        raise ValueError("--coordinator, --process-id and --num-processes go together (give all three to join a run)")
    if all(joined) and args.processes != 1:
        raise ValueError("--processes launches a local run; to join a run give --coordinator, --process-id and "
                         "--num-processes without it")
    if all(joined):
        from jaxdeploy.design.distributed import parse_address

        parse_address(args.coordinator)
        if args.num_processes < 1:
            raise ValueError(f"--num-processes must be an integer >= 1, got {args.num_processes}")
        if not 0 <= args.process_id < args.num_processes:
            raise ValueError(f"--process-id must be an integer in [0, {args.num_processes}), got {args.process_id}")
    n = args.num_processes if all(joined) else args.processes
    if args.samples < n:
        raise ValueError(f"--samples ({args.samples}) must be >= the number of processes ({n})")


def _values(path):
    if path is None:
        return None
    d = read_json(path, "--values")
    if isinstance(d, dict) and isinstance(d.get("parameters"), dict):
        d = d["parameters"]  # a design report
    if not isinstance(d, dict):
        raise ValueError(f"--values {path!r} must hold an object {{key: value}} or a design report with 'parameters'")
    return d


def _validate_spec(args):
    """Parse the spec and its two sections without solving (cheap; the launcher's check)."""
    from jaxdeploy.design.spec import load_spec
    from jaxdeploy.design.tolerance import check_sections

    check_sections(load_spec(args.spec), _values(args.values))


def _child_argv(args, pid, n, coordinator):
    argv = [sys.executable, "-m", "jaxdeploy.apps.cli", "tolerance", args.spec, "--samples", str(args.samples),
            "--seed", str(args.seed), "--batch-size", str(args.batch_size), "--max-steps", str(args.max_steps),
            "--keep-shapes", str(args.keep_shapes), "--timeout", repr(float(args.timeout)), "--out", args.out,
            "--coordinator", coordinator, "--process-id", str(pid), "--num-processes", str(n)]
    if args.values is not None:
        argv += ["--values", args.values]
    argv += ["--batching", args.batching]
    if args.json:
        argv.append("--json")
    if args.no_figures:
        argv.append("--no-figures")
    if args.no_progress or pid > 0:
        argv.append("--no-progress")
    return argv


def _launch(args) -> int:
    """``--processes P``: P local processes on 127.0.0.1; process 0's standard output is relayed.
    A process that fails ends the others (they would wait for it)."""
    import jaxdeploy
    from jaxdeploy.design.distributed import free_port

    _validate_spec(args)
    coordinator = f"127.0.0.1:{free_port('127.0.0.1')}"
    env = dict(os.environ)
    root = os.path.dirname(os.path.dirname(os.path.abspath(jaxdeploy.__file__)))
    env["PYTHONPATH"] = os.pathsep.join([root] + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p])
    procs = []
    for pid in range(args.processes):
        out = subprocess.PIPE if pid == 0 else subprocess.DEVNULL
        procs.append(subprocess.Popen(_child_argv(args, pid, args.processes, coordinator), stdout=out, env=env,
                                      text=True))
    try:
        while True:
            codes = [p.poll() for p in procs]
            bad = [c for c in codes if c not in (None, 0)]
            if bad or all(c is not None for c in codes):
                break
            time.sleep(0.1)
        if bad:
            for p in procs:
                if p.poll() is None:
                    p.terminate()
        for p in procs:
            try:
                p.wait(timeout=args.timeout)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        text = procs[0].stdout.read()
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
                p.wait()
    sys.stdout.write(text)
    codes = [p.returncode for p in procs]
    return next((c for c in codes if c != 0), 0) if codes[0] == 0 else codes[0]


def _run(args) -> int:
    _check(args)
    if args.processes > 1:
        return _launch(args)
    stream = sys.stdout
    if args.coordinator is not None:
        from jaxdeploy.design.distributed import initialize

        # the collectives' C++ layer prints to file descriptor 1: send it to standard error and
        # keep the real standard output for the report alone
        sys.stdout.flush()
        stream = os.fdopen(os.dup(1), "w")
        os.dup2(2, 1)

        initialize(args.coordinator, args.num_processes, args.process_id, timeout=args.timeout)
    import jax
    import numpy as np

    from jaxdeploy.design.distributed import distributed_monte_carlo
    from jaxdeploy.design.spec import load_spec
    from jaxdeploy.design.tolerance import build_model, first_order, summary

    spec = load_spec(args.spec)
    model = build_model(spec, values=_values(args.values), max_steps=args.max_steps, batching=args.batching)
    fo = first_order(model)
    mc = distributed_monte_carlo(model, args.samples, seed=args.seed, batch_size=args.batch_size,
                                 progress=not args.no_progress and sys.stderr.isatty(), keep_shapes=args.keep_shapes)
    rep = summary(model, fo, mc["y"], mc["ok"], seconds=mc["seconds"])
    rep = {"name": spec.name, **rep, "processes": jax.process_count(), "devices": jax.device_count(),
           "seed": args.seed, "batch_size": args.batch_size,
           "samples_per_second": args.samples / mc["seconds"] if mc["seconds"] > 0 else None,
           "samples_per_second_warm": (None if mc["warm_rate"] is None else mc["warm_rate"] * jax.process_count())}
    if jax.process_index() != 0:
        return 0 if rep["used"] >= 2 else 1
    from jaxdeploy.jsonio import write_atomic

    os.makedirs(args.out, exist_ok=True)
    base = os.path.join(args.out, spec.name)
    files = {"json": f"{base}.tolerance.json"}
    if not args.no_figures:
        import matplotlib.pyplot as plt

        from jaxdeploy.apps.plot.style import savefig_atomic
        from jaxdeploy.apps.plot.tolerance import histogram_figure, spaghetti_figure, tornado_figure

        k = mc["nodes"].shape[0]
        for tag, fig in (("tornado", tornado_figure(rep)), ("histograms", histogram_figure(rep, mc["y"], mc["ok"])),
                         ("shapes", spaghetti_figure(fo.nodes, mc["nodes"], mc["ok"][:k], title=spec.name))):
            files[tag] = str(savefig_atomic(fig, f"{base}.{tag}.png", dpi=120))
            plt.close(fig)
    rep["files"] = files
    doc = with_schema(_SCHEMA, rep)
    write_atomic(files["json"], dump_json(doc))
    if args.json:
        print(dump_json(doc), file=stream)
    else:
        top = []
        for o in rep["outputs"]:
            c = rep["contributions"][o["name"]]
            best = max(c, key=c.get) if c else None
            top.append(f"{o['name']}: std {o['std_linear']:.3g} (first order) / "
                       f"{np.nan if o['std_mc'] is None else o['std_mc']:.3g} (MC), top {best}")
        print(f"{spec.name}: {rep['samples']} samples ({rep['failed']} failed) in {rep['seconds']:.1f} s; "
              + "; ".join(top) + f"; files {files}", file=stream)
    stream.flush()
    return 0 if rep["used"] >= 2 else 1


def register(subparsers) -> None:
    p = subparsers.add_parser("tolerance", help="fabrication tolerance analysis of a design spec (first order and "
                                                "Monte Carlo, over processes)", description=__doc__.split("\n\n")[0])
    p.add_argument("spec", metavar="SPEC.json", help="a design spec with 'tolerances' and 'outputs' sections")
    p.add_argument("--samples", type=int, default=1000, help="Monte Carlo samples K >= 2 (default 1000)")
    p.add_argument("--seed", type=int, default=0, help="seed: sample i draws from fold_in(key(seed), i) (default 0)")
    p.add_argument("--batch-size", type=int, default=64,
                   help="samples per compiled call and device (default 64; results do not depend on it)")
    p.add_argument("--max-steps", type=int, default=60, help="Newton steps per equilibrium at most (default 60)")
    p.add_argument("--batching", choices=("vmap", "map"), default="vmap",
                   help="a batch as one vmapped equilibrium (default) or a lax.map of single ones (the statistics "
                        "agree to rounding)")
    p.add_argument("--values", default=None, metavar="FILE.json",
                   help="nominal design: {key: value} or a design report's 'parameters' (default: the spec's initial)")
    p.add_argument("--out", default="out/tolerance", help="output folder (default out/tolerance)")
    p.add_argument("--json", action="store_true", help="print the report as one JSON object")
    p.add_argument("--no-figures", action="store_true", help="write the JSON only")
    p.add_argument("--keep-shapes", type=int, default=40, help="sampled shapes drawn in the spaghetti (default 40)")
    p.add_argument("--processes", type=int, default=1, help="local processes on 127.0.0.1 (default 1)")
    p.add_argument("--coordinator", default=None, metavar="HOST:PORT", help="join a run: its process 0's address")
    p.add_argument("--process-id", type=int, default=None, metavar="I", help="this process's id in the run")
    p.add_argument("--num-processes", type=int, default=None, metavar="P", help="processes in the run")
    p.add_argument("--timeout", type=float, default=60.0,
                   help="seconds to wait for the coordinator and the other processes (default 60)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_run)
