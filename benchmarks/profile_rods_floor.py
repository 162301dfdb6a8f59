"""Where a warm solve's microseconds go (pinned elastica, 25 and 100 segments): the public call,
the same solve inside a user's ``jax.jit``, the compiled solve alone, the Python pieces of the
public call, and the compiled work itself (XLA thunks and KLU calls per solve, from a
``jax.profiler`` trace). Used for benchmarks/PROFILE_rods.md.

Run: ``python benchmarks/profile_rods_floor.py [25 100]`` (add ``--trace`` for the XLA thunk
count; it writes a profiler trace under /tmp). ``--fixed``: the fixed per-execution cost of the
compiled solve (section 5 of PROFILE_rods.md): CPU time (``time.process_time``) of the compiled
solve alone with its full output, its output leaves, ``y`` only, a jitted scan of 1 and of 10
solves, under async and sync CPU dispatch; run it also under ``taskset -c 0`` (one core).
``--floors [ROUNDS]``: the two planar floors of issue 22 item 6 in one process, interleaved
rounds (default 5) on the same machine state: the 100-segment warm public call (and its compiled
solve alone), and the Richardson pair (n = 14, 28 in one ``jax.jit``, the fine solve from its
own rough guess and from the coarse equilibrium, ``richardson.prolong``; the single solves at
14 and 28 segments alone) against ``scipy.integrate.solve_bvp`` at tol 2e-4 (its cheapest
setting at 1e-5 of L, ``benchmarks/bench_rods.py``); fastest calls, wall and CPU.
"""

from __future__ import annotations

import collections
import glob
import gzip
import json
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import jax  # noqa: E402

jax.config.update("jax_enable_x64", True)

import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

from jaxdeploy.rods.planar import solve as S  # noqa: E402
from jaxdeploy.rods.scenes import pinned_elastica  # noqa: E402

FORCE = 11.36701704  # bench_rods.FORCE: end slope pi/3


def fastest(fn, repeats=300):
    """Fastest wall time [us] of ``fn()`` (blocked on), after one untimed call."""
    jax.block_until_ready(fn())
    best = np.inf
    for _ in range(repeats):
        t = time.perf_counter()
        jax.block_until_ready(fn())
        best = min(best, time.perf_counter() - t)
    return best * 1e6


def thunks(fn, calls=100):
    """XLA thunks and KLU (``ffi_call``) events per call of ``fn`` in a profiler trace."""
    for _ in range(10):
        jax.block_until_ready(fn())
    d = tempfile.mkdtemp()
    jax.profiler.start_trace(d, create_perfetto_trace=True)
    for _ in range(calls):
        jax.block_until_ready(fn())
    jax.profiler.stop_trace()
    ev = json.load(gzip.open(glob.glob(f"{d}/**/*.trace.json.gz", recursive=True)[0]))["traceEvents"]
    skip = ("ThunkExecutor", "PjitFunction", "CommonPjRt", "ParseArguments", "$")
    ops = [e for e in ev if e.get("ph") == "X" and not e["name"].startswith(skip)]
    kinds = collections.Counter(e["name"].split(".")[0] for e in ops)
    return len(ops) / calls, kinds["ffi_call"] / calls


def main(ns, trace):
    for n in ns:
        m, g = pinned_elastica(n, force=FORCE)
        for kind in ("dense", "sparse"):
            pub = fastest(lambda: S.solve(m, g, stability=False, linear_solver=kind).y)

            @jax.jit
            def inner(m, g):
                return S.solve(m, g, stability=False, linear_solver=kind).y

            injit = fastest(lambda: inner(m, g))
            forces = jnp.linspace(0.98, 1.02, 10)

            @jax.jit
            def ten(m, g):  # marginal cost of a solve inside a jit: 10 solves in one scan
                def body(c, s):
                    return c, S.solve(S.scale_loads(m, s), g, stability=False, linear_solver=kind).y[0]

                return jax.lax.scan(body, 0.0, forces)[1]

            marginal = fastest(lambda: ten(m, g), 100) / 10
            leaves, treedef = jax.tree_util.tree_flatten(m)
            opts = (None, None, 100, False, 1e-9, 1, kind)
            ent = S._entry(m, leaves, treedef, opts, g.dtype)
            arrays = [x for x in leaves if isinstance(x, jax.Array)]
            raw = fastest(lambda: ent.fn(arrays, g).y)
            empty = jax.jit(lambda a, y: y)
            t_empty = fastest(lambda: empty(arrays, g))
            flat = fastest(lambda: jax.tree_util.tree_flatten(m), 1000)
            guess = fastest(lambda: S._check_guess(S._guess_array(m, g), m.n_y), 1000)
            opt = fastest(lambda: S.check_options(100, None, None, 1e-9), 1000)
            line = (f"n={n} {kind:6s} public {pub:7.1f} us | user's jit {injit:7.1f} | per solve in a jitted scan "
                    f"{marginal:7.1f} | compiled solve alone {raw:7.1f} (empty jit {t_empty:5.1f}) | flatten {flat:5.1f} "
                    f"guess checks {guess:5.1f} option checks {opt:5.1f}")
            if trace:
                th, klu = thunks(lambda: ent.fn(arrays, g).y)
                line += f" | {th:.0f} thunks/solve, {klu:.0f} KLU calls"
            print(line, flush=True)


def cpu_fastest(fn, batches=30, per=10):
    """Fastest CPU time [us] (``time.process_time``, every thread of the process) per call of
    ``fn()`` (blocked on), over ``batches`` batches of ``per`` calls."""
    jax.block_until_ready(fn())
    best = np.inf
    for _ in range(batches):
        t = time.process_time()
        for _ in range(per):
            jax.block_until_ready(fn())
        best = min(best, (time.process_time() - t) / per)
    return best * 1e6


def fixed(ns):
    """The compiled solve's fixed cost per execution against its marginal cost in a scan."""
    for n in ns:
        m, g = pinned_elastica(n, force=FORCE)
        leaves, treedef = jax.tree_util.tree_flatten(m)
        ent = S._entry(m, leaves, treedef, (None, None, 100, False, 1e-9, 1, "sparse"), g.dtype)
        arrays = [x for x in leaves if isinstance(x, jax.Array)]
        as_leaves = jax.jit(lambda a, y: jax.tree_util.tree_leaves(ent.fn(a, y)))
        y_only = jax.jit(lambda a, y: ent.fn(a, y).y)
        empty = jax.jit(lambda a, y: y)

        def scan(k):
            f = jnp.linspace(0.98, 1.02, k)

            @jax.jit
            def run(m, g, f):  # the loads are scanned over (an argument: nothing constant-folds)
                def body(c, s):
                    return c, S.solve(S.scale_loads(m, s), g, stability=False, linear_solver="sparse").y[0]

                return jax.lax.scan(body, 0.0, f)[1]

            return lambda: run(m, g, f)

        cases = {"compiled solve, full Equilibrium": lambda: ent.fn(arrays, g),
                 "compiled solve, its output leaves": lambda: as_leaves(arrays, g),
                 "compiled solve, y only": lambda: y_only(arrays, g),
                 "scan of 1 solve": scan(1), "scan of 10 solves": scan(10), "empty jit": lambda: empty(arrays, g)}
        best = {}
        for _ in range(3):  # interleaved: a load change hits every case alike
            for mode in (True, False):
                jax.config.update("jax_cpu_enable_async_dispatch", mode)
                for k, fn in cases.items():
                    key = (k, "async" if mode else "sync")
                    best[key] = min(best.get(key, np.inf), cpu_fastest(fn))
        jax.config.update("jax_cpu_enable_async_dispatch", True)
        for mode in ("async", "sync"):
            marginal = (best[("scan of 10 solves", mode)] - best[("scan of 1 solve", mode)]) / 9
            print(f"n={n} {mode} dispatch, CPU us: " + " | ".join(f"{k} {best[(k, mode)]:.0f}" for k in cases)
                  + f" | marginal solve in the scan {marginal:.0f}", flush=True)


def floors(rounds):
    """Issue 22 item 6: the public call at 100 segments and the Richardson pair against solve_bvp."""
    sys.path.insert(0, str(ROOT / "benchmarks"))
    import bench_rods as BR
    from jaxdeploy.rods.core.richardson import richardson_pair
    from jaxdeploy.rods.scenes.elastica import chord_amplitude

    amp = lambda m, eq: chord_amplitude(eq.nodes[0])  # noqa: E731
    m100, g100 = pinned_elastica(100, force=FORCE)
    leaves, treedef = jax.tree_util.tree_flatten(m100)
    ent = S._entry(m100, leaves, treedef, (None, None, 100, False, 1e-9, 1, "auto"), g100.dtype)
    arrays = [x for x in leaves if isinstance(x, jax.Array)]
    mc, gc = pinned_elastica(14, force=FORCE)
    mf, gf = pinned_elastica(28, force=FORCE)
    cold = jax.jit(lambda mc, mf, gc, gf: richardson_pair(amp, mc, mf, gc, gf, stability=False).value)
    warm = jax.jit(lambda mc, mf, gc: richardson_pair(amp, mc, mf, gc, stability=False).value)
    one = jax.jit(lambda m, g: amp(m, S.solve(m, g, stability=False)))
    for name, a in (("cold", cold(mc, mf, gc, gf)), ("warm", warm(mc, mf, gc))):
        print(f"pair {name}: amplitude error {float(a) - BR.AMP:+.3e} m", flush=True)
    bvp = BR.solve_bvp_elastica(2e-4)
    print(f"solve_bvp tol 2e-4: {len(bvp.x)} nodes, amplitude error {float(bvp.sol(BR.L / 2)[3]) - BR.AMP:+.3e} m")
    cases = {"public 100": lambda: S.solve(m100, g100, stability=False).y,
             "compiled solve 100": lambda: ent.fn(arrays, g100).y,
             "pair cold": lambda: cold(mc, mf, gc, gf), "pair warm": lambda: warm(mc, mf, gc),
             "solve 14": lambda: one(mc, gc), "solve 28": lambda: one(mf, gf),
             "solve_bvp": lambda: BR.solve_bvp_elastica(2e-4)}
    reps = {"solve_bvp": 60}
    best_wall, best_cpu = {}, {}
    for r in range(rounds):
        row = {}
        for k, fn in cases.items():
            row[k] = fastest(fn, reps.get(k, 300))
            best_wall[k] = min(best_wall.get(k, np.inf), row[k])
            best_cpu[k] = min(best_cpu.get(k, np.inf), cpu_fastest(fn, 10 if k == "solve_bvp" else 30))
        print(f"round {r}: " + " | ".join(f"{k} {v:.0f}" for k, v in row.items()) + _ratios(row), flush=True)
    for tag, b in (("wall", best_wall), ("CPU", best_cpu)):
        print(f"fastest of {rounds} rounds, {tag} us: " + " | ".join(f"{k} {v:.0f}" for k, v in b.items()) + _ratios(b))


def _ratios(t):
    return f" | ratio bvp/cold {t['solve_bvp'] / t['pair cold']:.2f} bvp/warm {t['solve_bvp'] / t['pair warm']:.2f}"


if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    if "--floors" in sys.argv:
        floors(int(args[0]) if args else 5)
    elif "--fixed" in sys.argv:
        fixed([int(a) for a in args] or [25, 100])
    else:
        main([int(a) for a in args] or [25, 100], "--trace" in sys.argv)
