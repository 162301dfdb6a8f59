"""Benchmark of the design layer on the wing outline match (writes benchmarks/RESULTS_design.md).

Measures, in one run on this machine:

1. the wing match from the wrong start (L-BFGS, implicit gradients): iterations, wall time
   including compilation, time per iteration after compilation, final RMS / span;
2. the gradient-to-solve cost ratio: one warm-started ``J, dJ/du`` (solve + implicit
   adjoint) over one warm-started ``J`` alone (solve), both compiled, median of repeats;
   (implicit gradients by the design layer's custom VJP; see ``jaxdeploy.design.scene_eval``);
3. the same optimisation with central finite-difference gradients (``gradient="fd"``:
   ``2 n = 32`` extra warm-started solves per evaluation) as the baseline; the ratio of the
   two runs' times (after compilation) is printed;
4. the spec path (``design_examples/wing.json`` through :mod:`jaxdeploy.design.spec`) against
   the Python API (:func:`jaxdeploy.apps.examples.wing.wing_problem`): time to read, validate
   and build the problem (median of repeats), and the compiled run of each;
5. ``--starts K`` scaling: :func:`jaxdeploy.design.starts.multistart` on the wing spec for
   K = 1, 2, 4, 8 (after compilation; each start capped at ``--start-steps`` iterations), and
   the vmapped screen of K = 8 and 32 starts (:func:`jaxdeploy.design.starts.screen_starts`).

Usage: ``python benchmarks/bench_design.py [--repeats N] [--start-steps N]``. The machine may be
shared: timings are noisy (repeat before comparing).
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time

import jax

jax.config.update("jax_enable_x64", True)

import equinox as eqx  # noqa: E402

from jaxdeploy.design import Optimizer, optimize  # noqa: E402
import importlib  # noqa: E402

O = importlib.import_module("jaxdeploy.design.optimize")  # the module (the package re-exports the function)
from jaxdeploy.apps.examples.wing import wing_problem  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))


@eqx.filter_jit
def _loss_only(problem, u, carry):
    return problem.loss(u, carry)[0]


def _median_time(fn, repeats):
    ts = []
    for _ in range(repeats):
        t = time.perf_counter()
        jax.block_until_ready(fn())
        ts.append(time.perf_counter() - t)
    return statistics.median(ts)


def _run(problem, opt, steps=200):
    """First run: wall time including every compilation; second (identical, all compiled):
    time per iteration."""
    kw = dict(method=opt, steps=steps, target_loss=(0.25 * 0.01) ** 2, progress=False, keep_outputs=True)
    t0 = time.perf_counter()
    res = optimize(problem, **kw)
    wall = time.perf_counter() - t0
    t1 = time.perf_counter()
    again = optimize(problem, **kw)
    per_it = (time.perf_counter() - t1) / max(again.iterations, 1)
    assert again.values == res.values
    rms = float(problem.objective.terms[0].rms(res.outputs["outline"]))
    return res, wall, per_it, rms


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=20)
    ap.add_argument("--start-steps", type=int, default=60)
    args = ap.parse_args(argv)

    problem = wing_problem()
    implicit = Optimizer.create("lbfgs")
    res, wall, per_it, rms = _run(problem, implicit)

    # gradient-to-solve ratio at the result, warm-started from its equilibrium
    u = problem.space.unconstrain(res.values)
    carry = O._value_and_grad(problem, u, problem.init_carry(), None)[2]
    jax.block_until_ready(_loss_only(problem, u, carry))
    t_solve = _median_time(lambda: _loss_only(problem, u, carry), args.repeats)
    t_grad = _median_time(lambda: O._value_and_grad(problem, u, carry, None)[:2], args.repeats)
    ratio = t_grad / t_solve

    fd = Optimizer.create("lbfgs", gradient="fd")
    res_fd, wall_fd, per_it_fd, rms_fd = _run(problem, fd)

    n = len(problem.space.free_keys)
    rows = [
        ("wing match, implicit gradients", res.iterations, wall, per_it, rms, res.status),
        (f"wing match, central FD gradients (2n = {2 * n} extra solves/eval)", res_fd.iterations, wall_fd, per_it_fd,
         rms_fd, res_fd.status),
    ]
    lines = [
        "# Design benchmark (`python benchmarks/bench_design.py`)",
        "",
        f"Machine: {platform.machine()}, {os.cpu_count()} CPU cores, jax {jax.__version__}, "
        f"backend {jax.default_backend()}, float64. Wing: {n} parameters, "
        f"{problem.evaluator.model.n} segments per element, L-BFGS (weak-Wolfe line search).",
        "",
        "| run | iterations | wall s (incl. compile) | s / iteration (after compile) | RMS / span | status |",
        "| --- | ---: | ---: | ---: | ---: | --- |",
    ]
    for name, it, w, p, r, st in rows:
        lines.append(f"| {name} | {it} | {w:.1f} | {p * 1e3:.1f} ms | {r:.2e} | {st} |")
    lines += [
        "",
        f"Gradient-to-solve cost ratio (warm-started, median of {args.repeats}): "
        f"J + dJ/du {t_grad * 1e3:.2f} ms / J alone {t_solve * 1e3:.2f} ms = **{ratio:.2f}** (target <= 3).",
        "",
        f"Finite-difference baseline / implicit, time per iteration: **{per_it_fd / per_it:.1f}x**; "
        f"whole run incl. compile: {wall_fd / wall:.2f}x.",
        "",
        "Requirement: RMS / span < 1e-2 within 200 iterations and 120 s including compilation: "
        f"{'met' if rms < 1e-2 and res.iterations <= 200 and wall <= 120 else 'NOT met'} "
        f"({res.iterations} iterations, {wall:.1f} s, RMS/span {rms:.2e}).",
        "",
    ]
    lines += _spec_and_starts(args, per_it)
    text = "\n".join(lines)
    with open(os.path.join(HERE, "RESULTS_design.md"), "w") as fh:
        fh.write(text)
    print(text)
    print(f"gradient/solve ratio: {ratio:.2f}; FD/implicit time per iteration: {per_it_fd / per_it:.1f}")
    return 0


def _spec_and_starts(args, per_it_api):
    from jaxdeploy.apps.examples.design import WING_SPEC
    from jaxdeploy.design.spec import load_spec
    from jaxdeploy.design.spec_run import run_spec
    from jaxdeploy.design.starts import multistart

    t_build_spec = _median_time(lambda: load_spec(WING_SPEC).problem(), max(3, args.repeats // 4))
    t_build_api = _median_time(lambda: wing_problem(), max(3, args.repeats // 4))
    spec = load_spec(WING_SPEC)
    t0 = time.perf_counter()
    first = run_spec(spec, progress=False)
    wall_first = time.perf_counter() - t0
    # compiled runs, interleaved, median of 3: the spec's run (run_spec: build + optimise + report)
    # against optimize() on the Python API's problem, same optimiser settings
    api = wing_problem()
    kw = dict(method="lbfgs", steps=200, target_loss=(0.25 * 0.01) ** 2, progress=False)
    optimize(api, **kw)
    t_spec, t_api, it_spec, it_api = [], [], 0, 0
    for _ in range(3):
        t0 = time.perf_counter()
        r = run_spec(spec, progress=False)
        t_spec.append(time.perf_counter() - t0)
        it_spec = r.iterations
        t0 = time.perf_counter()
        r = optimize(api, **kw)
        t_api.append(time.perf_counter() - t0)
        it_api = r.iterations
    ts, ta = statistics.median(t_spec), statistics.median(t_api)
    lines = [
        "## Spec path against the Python API",
        "",
        "(This machine's 2 cores may be shared with other work: timings are noisy; rerun before comparing.)",
        "",
        f"Read + validate + build the wing problem: spec `design_examples/wing.json` {t_build_spec * 1e3:.1f} ms, "
        f"Python `wing_problem()` {t_build_api * 1e3:.1f} ms (median).",
        "",
        f"First spec run (incl. compile): {first.iterations} iterations, {wall_first:.1f} s, status {first.status}, "
        f"RMS/span {first.report['rms_over_span']:.2e}. Compiled runs (median of 3, interleaved): spec "
        f"(`run_spec`: build + optimise + report) {ts:.2f} s for {it_spec} iterations "
        f"({ts / max(it_spec, 1) * 1e3:.1f} ms / iteration); Python API (`optimize(wing_problem())`) {ta:.2f} s for "
        f"{it_api} iterations ({ta / max(it_api, 1) * 1e3:.1f} ms / iteration; its evaluator also computes four "
        "named points). Per-iteration time after compilation of the earlier table: "
        f"{per_it_api * 1e3:.1f} ms.",
        "",
        f"## Starts (Latin hypercube, each start at most {args.start_steps} iterations, compiled)",
        "",
        "| K | wall s | s / start | best loss | converged starts | failed starts |",
        "| ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for k in (1, 2, 4, 8):
        t0 = time.perf_counter()
        best, runs, _ = multistart(lambda sp: run_spec(spec, steps=args.start_steps, progress=False, space=sp,
                                                       checkpoint=False), spec.space, k, seed=0, progress=False)
        w = time.perf_counter() - t0
        conv = sum(r["status"] in ("target_loss", "gtol", "ftol") for r in runs)
        fail = sum(r["status"] == "failed" for r in runs)
        lines.append(f"| {k} | {w:.1f} | {w / k:.2f} | {best.final['loss']:.2e} | {conv} | {fail} |")
    from jaxdeploy.design.starts import latin_hypercube, screen_starts

    prob = spec.problem()
    for k in (8, 32):
        starts = latin_hypercube(spec.space, k, seed=0)
        t0 = time.perf_counter()
        scr = screen_starts(prob, starts)
        first_call = time.perf_counter() - t0
        t0 = time.perf_counter()
        screen_starts(prob, starts)
        again = time.perf_counter() - t0
        lines.append(f"\nScreen of K = {k} starts (`--screen`: one vmapped cold-start evaluation through "
                     f"`jaxdeploy.design.sweeps.sweep`): {first_call:.1f} s incl. compile, {again * 1e3:.0f} ms compiled; "
                     f"{int(scr['ok'].sum())} of {k} solvable.")
    lines += ["", "Starts run one after the other with one compiled step (the L-BFGS line search is a Python "
              "loop, which does not vmap): the wall time is the sum of the starts' runs (random starts take "
              "more iterations than the template's start; a start whose first solve fails is reported and "
              "skipped).", ""]
    return lines


if __name__ == "__main__":
    raise SystemExit(main())
