"""Tolerance benchmark: Monte Carlo samples per second of the wing, batched against a Python
loop of single solves, 1 against 2 processes, and the first-order Jacobian against one sample.

Run from the repository root:

    python benchmarks/bench_tolerance.py             # writes benchmarks/RESULTS_tolerance.md
    python benchmarks/bench_tolerance.py --quick     # 128 samples, no process comparison (also writes it)
    python benchmarks/bench_tolerance.py --gridshell # the gridshell (N = 6) part alone: its section of it

Every in-process time is warm (the compiled function is called once first); the process
comparison runs the ``jaxdeploy tolerance`` command (its ``seconds`` include each process's
first-batch compilation, so they are an upper bound of the warm rate). ``--gridshell``
(``design_examples/gridshell_hemisphere_tolerance.json``, N = 6 cells): the first-order
Jacobian and one sample, batched with ``vmap`` (the default) and with ``jax.lax.map``, against a Python loop of single solves; it replaces the gridshell section of the
results file and keeps the rest.
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import subprocess
import sys
import time

import jax

jax.config.update("jax_enable_x64", True)

import numpy as np  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from jaxdeploy.apps.cli import cache_dir  # noqa: E402
from jaxdeploy.design.spec import load_spec  # noqa: E402
from jaxdeploy.design.tolerance import nominal_jacobian, build_model, monte_carlo  # noqa: E402

import equinox as eqx  # noqa: E402


@eqx.filter_jit
def _one(model, key, i):
    return model.sample(key, i)


def _best(fn, repeat=3):
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        jax.block_until_ready(fn())
        out.append(time.perf_counter() - t0)
    return min(out)


GRID_HEADER = "## Gridshell (N = 6)"


def gridshell(args):
    """The gridshell part (module docstring): rows of the results file's gridshell section."""
    import dataclasses

    spec_path = ROOT / "design_examples" / "gridshell_hemisphere_tolerance.json"
    t0 = time.perf_counter()
    model = build_model(load_spec(spec_path))
    t_build = time.perf_counter() - t0
    n_el = len([k for k in model.keys if k.startswith("length/")])
    print(f"built ({len(model.keys)} tolerances) in {t_build:.0f} s", flush=True)
    key = jax.random.key(0)
    t0 = time.perf_counter()
    jax.block_until_ready(nominal_jacobian(model))
    c_fo = time.perf_counter() - t0
    t_fo = _best(lambda: nominal_jacobian(model), repeat=2)
    print(f"first order {t_fo:.3f} s (compile {c_fo:.0f} s)", flush=True)
    K, B = args.samples, args.batch_size
    n_loop = min(K, 16)
    idx = [np.int32(i) for i in range(max(K, n_loop))]
    t0 = time.perf_counter()
    jax.block_until_ready(_one(model, key, idx[0]))
    c_one = time.perf_counter() - t0
    t_one = _best(lambda: _one(model, key, idx[1]), repeat=2)
    print(f"one sample {t_one:.4f} s (compile {c_one:.0f} s)", flush=True)
    t0 = time.perf_counter()
    for i in range(n_loop):
        jax.block_until_ready(_one(model, key, idx[i]))
    t_loop = time.perf_counter() - t0
    print(f"loop {n_loop / t_loop:.1f} samples/s", flush=True)
    rows = [(f"first-order Jacobian ({len(model.keys)} tolerances, {n_el} of them lengths, "
             f"{len(model.output_names)} outputs)", f"{t_fo:.3f} s", f"compile {c_fo:.0f} s"),
            ("one sample (single solve, jitted)", f"{t_one * 1e3:.0f} ms", f"{1 / t_one:.3g} samples/s"),
            (f"Python loop of single solves, {n_loop} samples", f"{t_loop:.2f} s", f"{n_loop / t_loop:.3g} samples/s")]
    for how in ("map", "vmap"):
        m = dataclasses.replace(model, batching=how)
        t0 = time.perf_counter()
        first = monte_carlo(m, range(B), batch_size=B)
        c = time.perf_counter() - t0
        mc = monte_carlo(m, range(B, B + K), batch_size=B)
        print(f"{how} {K / mc.seconds:.1f} samples/s (compile+first {c:.0f} s, failed {int((~mc.ok).sum())})",
              flush=True)
        rows.append((f"batched {'lax.map' if how == 'map' else 'vmap'}, {K} samples, batch {B}", f"{mc.seconds:.2f} s",
                     f"{K / mc.seconds:.3g} samples/s (first batch with compile {c:.0f} s; "
                     f"{int((~mc.ok).sum())} of {K} failed)"))
    lines = [GRID_HEADER, "", f"`python benchmarks/bench_tolerance.py --gridshell --samples {K} --batch-size {B}` "
             f"({jax.devices()[0].platform}, {os.cpu_count()} cores, jax {jax.__version__}; "
             f"`{spec_path.relative_to(ROOT)}`, model built in {t_build:.0f} s)", "",
             "| case | time | rate |", "|---|---|---|"]
    lines += [f"| {a} | {b} | {c} |" for a, b, c in rows]
    lines += ["", f"first-order Jacobian / one sample: {t_fo / t_one:.2g}x", ""]
    return "\n".join(lines)


def _write_gridshell_section(text):
    path = ROOT / "benchmarks" / "RESULTS_tolerance.md"
    old = path.read_text() if path.exists() else ""
    head = old.split(GRID_HEADER)[0].rstrip("\n")
    path.write_text((head + "\n\n" if head else "") + text)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--gridshell", action="store_true", help="the gridshell (N = 6) part only")
    ap.add_argument("--samples", type=int, default=None, help="default 512 (wing), 32 (gridshell)")
    ap.add_argument("--batch-size", type=int, default=None, help="default 64 (wing), 8 (gridshell)")
    args = ap.parse_args()
    if cache_dir() is not None:  # the command line's persistent cache: compilations it already made are reused
        jax.config.update("jax_compilation_cache_dir", cache_dir())
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    if args.gridshell:
        args.samples = args.samples or 32
        args.batch_size = args.batch_size or 8
        text = gridshell(args)
        print(text)
        _write_gridshell_section(text)
        return
    args.samples = args.samples or 512
    args.batch_size = args.batch_size or 64
    K = 128 if args.quick else args.samples
    spec_path = ROOT / "design_examples" / "wing.json"
    model = build_model(load_spec(spec_path))
    key = jax.random.key(0)
    rows = []
    # first order: one Jacobian (warm) against one sample solve (warm)
    jax.block_until_ready(nominal_jacobian(model))
    t_fo = _best(lambda: nominal_jacobian(model))
    print(f"first order {t_fo:.4f} s", flush=True)
    idx = [np.int32(i) for i in range(max(K, 64))]  # arrays, not Python ints (those would be static: a compile each)
    jax.block_until_ready(_one(model, key, idx[0]))
    t_one = _best(lambda: _one(model, key, idx[1]))
    print(f"one sample {t_one:.5f} s", flush=True)
    # batched
    monte_carlo(model, range(args.batch_size), batch_size=args.batch_size)
    t_b = min(monte_carlo(model, range(K), batch_size=args.batch_size).seconds for _ in range(2))
    print(f"batched {K / t_b:.0f} samples/s", flush=True)
    # Python loop of single solves (fewer of them)
    n_loop = min(K, 64)
    t0 = time.perf_counter()
    for i in range(n_loop):
        jax.block_until_ready(_one(model, key, idx[i]))
    t_loop = time.perf_counter() - t0
    print("timed", flush=True)
    rows.append(("first-order Jacobian (24 tolerances, 6 outputs)", f"{t_fo * 1e3:.1f} ms", ""))
    rows.append(("one sample (single solve, jitted)", f"{t_one * 1e3:.2f} ms", f"{1 / t_one:.0f} samples/s"))
    rows.append((f"batched vmap, {K} samples, batch {args.batch_size}", f"{t_b:.3f} s", f"{K / t_b:.0f} samples/s"))
    rows.append((f"Python loop of single solves, {n_loop} samples", f"{t_loop:.3f} s",
                 f"{n_loop / t_loop:.0f} samples/s"))
    if not args.quick:
        env = dict(os.environ, PYTHONPATH=str(ROOT))
        for P in (1, 2):
            t0 = time.perf_counter()
            r = subprocess.run([sys.executable, "-m", "jaxdeploy.apps.cli", "tolerance", str(spec_path), "--samples",
                                str(K), "--batch-size", str(args.batch_size), "--processes", str(P), "--json",
                                "--no-figures", "--no-progress", "--out", "/tmp/bench_tolerance"],
                               capture_output=True, text=True, timeout=600, env=env)
            wall = time.perf_counter() - t0
            if r.returncode != 0:
                raise SystemExit(r.stderr[-2000:])
            doc = json.loads(r.stdout)
            rows.append((f"CLI, {P} process(es), {K} samples", f"{doc['seconds']:.2f} s MC ({wall:.0f} s wall)",
                         f"{K / doc['seconds']:.0f} samples/s"))
    lines = [f"# Tolerance benchmark ({jax.devices()[0].platform}, {os.cpu_count()} cores, jax {jax.__version__})", "",
             "`python benchmarks/bench_tolerance.py" + (" --quick" if args.quick else "") + "`", "",
             "| case | time | rate |", "|---|---|---|"]
    lines += [f"| {a} | {b} | {c} |" for a, b, c in rows]
    lines += ["", f"first-order Jacobian / one sample: {t_fo / t_one:.1f}x", ""]
    text = "\n".join(lines)
    print(text)
    path = ROOT / "benchmarks" / "RESULTS_tolerance.md"
    old = path.read_text() if path.exists() else ""
    grid = old[old.index(GRID_HEADER):] if GRID_HEADER in old else ""
    path.write_text(text + ("\n" + grid if grid else ""))  # the gridshell section is kept


if __name__ == "__main__":
    main()
