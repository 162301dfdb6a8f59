"""Benchmark of the deployment sequence (issue 4); writes benchmarks/RESULTS_deploy.md and prints it.

1. The paper's four shelled tubes (R_s = 9.1 mm), 10^4 volume steps: warm wall time (target <= 1 s).
2. Cost against the number of tubes N (4 ... 1,000; thickness scatter 2 %, one supply): linear?
3. Accuracy against time over the volume step (quiet shelled network), against 10^5 steps.
4. Accuracy against cost over the rising-branch table size ``n_table``.

Run: ``python benchmarks/bench_deploy.py [--quick]`` (CPU; float64).
"""

from __future__ import annotations

import argparse
import pathlib
import platform
import time

import jax

jax.config.update("jax_enable_x64", True)

import numpy as np  # noqa: E402

from jaxdeploy.physics.inflation import (  # noqa: E402
    Imperfections,
    deployment_model,
    full_deployment_volume,
    linear_injection,
    simulate,
)
from jaxdeploy.physics.inflation.paper import FLUCTUATION, RADIUS, SHELL_RADIUS, paper_network  # noqa: E402

RATIO = SHELL_RADIUS / RADIUS
OUT = pathlib.Path(__file__).with_name("RESULTS_deploy.md")


def _timed(model, inj, repeats=5, **kw):
    seq = simulate(model, inj, **kw)  # compile
    jax.block_until_ready(seq.pressure)
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        seq = simulate(model, inj, **kw)
        jax.block_until_ready(seq.pressure)
        best = min(best, time.perf_counter() - t0)
    return best, seq


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="fewer sizes and repeats")
    args = ap.parse_args(argv)
    lines = ["# Deployment sequence benchmark (`benchmarks/bench_deploy.py`)", ""]
    lines.append(f"Machine: {platform.processor() or platform.machine()}, {jax.device_count()} x {jax.devices()[0].platform}, "
                 f"jax {jax.__version__}, float64. Times: best of 5 warm calls (compilation excluded).")
    lines.append("")

    quiet = deployment_model(paper_network(4, RATIO, 0.0))
    noisy = deployment_model(paper_network(4, RATIO, FLUCTUATION, 1))
    v_end = 1.02 * float(full_deployment_volume(quiet)[0])
    inj = linear_injection(v_end, 10_000)
    lines += ["## 1. Four tubes, 10^4 volume steps (target <= 1 s warm)", "",
              "| network | record | warm time (s) | max volume error | max solve residual |", "|---|---|---|---|---|"]
    for name, m in (("shelled, F = 0", quiet), (f"shelled, F = {FLUCTUATION}", noisy)):
        for record in (True, False):
            t, seq = _timed(m, inj, record=record)
            lines.append(f"| {name} | {record} | {t:.3f} | {float(np.max(seq.volume_error)):.1e} | "
                         f"{float(np.max(seq.solve_residual)):.1e} |")
    lines.append("")

    sizes = [4, 16, 64, 256, 1000] if not args.quick else [4, 64, 1000]
    steps_n = 2000
    lines += [f"## 2. Cost against N ({steps_n} steps, 2 % thickness scatter, record=False)", "",
              "| N | warm time (s) | time / (N x steps) (us) | max volume error |", "|---|---|---|---|"]
    times = []
    for n in sizes:
        m = deployment_model(paper_network(n, RATIO, 0.0, imperfections=Imperfections(0.02, "thickness", seed=0)))
        inj_n = linear_injection(1.02 * float(full_deployment_volume(m)[0]), steps_n)
        t, seq = _timed(m, inj_n, repeats=3, record=False)
        times.append(t)
        lines.append(f"| {n} | {t:.3f} | {1e6 * t / (n * steps_n):.3f} | {float(np.max(seq.volume_error)):.1e} |")
    slope = np.polyfit(np.log(sizes[1:]), np.log(times[1:]), 1)[0]
    lines += ["", f"Fitted exponent of time against N (N >= {sizes[1]}): {slope:.2f} (1 = linear).", ""]

    ref_steps = 100_000
    ref = simulate(quiet, linear_injection(v_end, ref_steps), record=False)
    ref_nuc, ref_cap = np.asarray(ref.nucleation_volume), np.asarray(ref.cap_volume)
    v_ref = np.asarray(ref.injected)[:, 0]
    p_ref = np.asarray(ref.pressure)[:, 0]
    lines += [f"## 3. Accuracy against time over the volume step (shelled, F = 0; reference {ref_steps} steps)", "",
              "| steps | dV (mL) | warm time (s) | max rel. error nucleation volumes | max rel. error cap volumes | "
              "mean abs. pressure error (kPa) |", "|---|---|---|---|---|---|"]
    for n in (250, 500, 1000, 2000, 4000, 10_000, 30_000):
        t, seq = _timed(quiet, linear_injection(v_end, n), repeats=3, record=False)
        e_nuc = np.max(np.abs(np.asarray(seq.nucleation_volume) - ref_nuc) / ref_nuc)
        e_cap = np.max(np.abs(np.asarray(seq.cap_volume) - ref_cap) / ref_cap)
        v = np.asarray(seq.injected)[:, 0]
        dp = np.abs(np.asarray(seq.pressure)[:, 0] - np.interp(v, v_ref, p_ref))
        lines.append(f"| {n} | {v_end / n * 1e6:.4f} | {t:.4f} | {e_nuc:.1e} | {e_cap:.1e} | {np.mean(dp) * 1e-3:.2e} |")
    lines += ["", "Event volumes (nucleation, capping) are located inside the step, so their error is set by the",
              "rising-branch table (n_table) and by two events sharing a step, not by the step itself;",
              "the state changes take effect at the end of the step, and the pressure between events is exact to the Newton tolerance, so the mean pressure error",
              "comes from the steps next to events (where it is up to one pressure drop, P_m - P_p ~ 11 kPa) and",
              "falls with the step like the share of such steps.", ""]
    # 4. The rising-branch table: two shelled tubes with H = 0.9 and 1.0 mm (the thin one nucleates
    # while the thick one sits on its rising branch, read from the table).
    from jaxdeploy.physics.inflation import Inflatable, Network
    from jaxdeploy.physics.inflation.paper import SHELL_LENGTH, paper_tube

    net = Network(tuple(Inflatable(paper_tube(thickness=h), SHELL_RADIUS, SHELL_LENGTH) for h in (0.9e-3, 1.0e-3)))
    big = deployment_model(net, n_table=2049)
    inj2 = linear_injection(1.02 * float(full_deployment_volume(big)[0]), 10_000)
    ref2 = simulate(big, inj2, record=False)
    lines += ["## 4. Accuracy against cost over the rising-branch table (2 tubes, H = 0.9 / 1.0 mm, 10^4 steps; "
              "reference n_table = 2049)", "",
              "| n_table | warm time (s) | max rel. error nucleation volumes | max abs. pressure error (kPa), rising branch |",
              "|---|---|---|---|"]
    p2 = np.asarray(ref2.pressure)[:, 0]
    rising = np.asarray(ref2.injected)[:, 0] < 0.95 * float(ref2.nucleation_volume[0])
    for n_table in (17, 33, 65, 129, 257):
        t, seq = _timed(deployment_model(net, n_table=n_table), inj2, repeats=3, record=False)
        e = np.max(np.abs(np.asarray(seq.nucleation_volume) - np.asarray(ref2.nucleation_volume))
                   / np.asarray(ref2.nucleation_volume))
        dp = np.max(np.abs(np.asarray(seq.pressure)[:, 0] - p2)[rising]) * 1e-3
        lines.append(f"| {n_table} | {t:.3f} | {e:.1e} | {dp:.2e} |")
    lines += ["", "The default n_table = 129. The CPU is shared with other jobs: timings vary by up to 2x run to run.", ""]
    text = "\n".join(lines)
    OUT.write_text(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
