"""Bulging benchmark: the 1,000-point master curve, jaxdeploy (warm) against plain SciPy.

Run from the repository root:

    python benchmarks/bench_bulging.py            # full run, writes benchmarks/RESULTS_bulging.md
    python benchmarks/bench_bulging.py --quick    # 200 points, fewer knob settings

Both implementations solve the same construction (Gent latex core, Jm = 97.2, closed ends,
sliding shell reading) for the same shell ratios; SciPy with ``brentq`` and ``quad`` per point
(equal areas, seed Eq. 1), jaxdeploy with one jitted, vmapped call (equal grand potentials).
Errors are measured against a converged reference (jaxdeploy at rtol = atol = 1e-15 and SciPy
at its tightest settings, which agree to the digits printed).
"""

from __future__ import annotations

import argparse
import pathlib
import statistics
import sys
import time

import jax

jax.config.update("jax_enable_x64", True)

import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from scipy_reference import GentClosedTube  # noqa: E402

from jaxdeploy.physics.bulging import maxwell  # noqa: E402
from jaxdeploy.physics.materials import Gent  # noqa: E402
from jaxdeploy.physics.tube import Tube  # noqa: E402

JM = 97.2


def timed(fn, repeats=5):
    """(first-call seconds, median warm seconds, result)."""
    t0 = time.perf_counter()
    out = jax.block_until_ready(fn())
    first = time.perf_counter() - t0
    warm = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = jax.block_until_ready(fn())
        warm.append(time.perf_counter() - t0)
    return first, statistics.median(warm), out


def jax_curve(ratios, **knobs):
    tube = Tube(material=Gent(1.0, JM))
    return lambda: maxwell(tube, ratios, **knobs)[1].p_prop


def scipy_curve(ratios, xtol=1e-14, quad_eps=1e-13):
    ref = GentClosedTube(JM, xtol=xtol, quad_eps=quad_eps)
    free = ref.maxwell_free()
    return np.array([ref.maxwell_shell(float(x), "sliding", free)["p_prop"] for x in ratios])


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--points", type=int, default=None)
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "RESULTS_bulging.md"))
    args = parser.parse_args(argv)
    n = args.points or (200 if args.quick else 1000)
    ratios = jnp.linspace(1.05, 7.0, n)
    lines = [f"# Bulging benchmark ({n}-point master curve, Gent Jm = {JM}, sliding shell)", ""]
    lines += [f"machine: {jax.devices()[0].device_kind}, jax {jax.__version__}", ""]

    # Converged reference.
    _, _, reference = timed(jax_curve(ratios, rtol=1e-15, atol=1e-15), repeats=1)
    reference = np.asarray(reference)

    # jaxdeploy at its defaults.
    first, warm, p_jax = timed(jax_curve(ratios))
    err_jax = float(np.max(np.abs(np.asarray(p_jax) - reference) / np.abs(reference)))

    # SciPy baseline at equal accuracy.
    t0 = time.perf_counter()
    p_scipy = scipy_curve(np.asarray(ratios))
    t_scipy = time.perf_counter() - t0
    err_scipy = float(np.max(np.abs(p_scipy - reference) / np.abs(reference)))

    lines += [
        "## Master curve: jaxdeploy against SciPy (brentq + quad per point)",
        "",
        "| implementation | first call (s) | warm (s) | max rel. error of P_p |",
        "|---|---|---|---|",
        f"| jaxdeploy (one jitted vmapped call) | {first:.2f} (compile incl.) | {warm:.4f} | {err_jax:.1e} |",
        f"| SciPy brentq + quad, per point | - | {t_scipy:.3f} | {err_scipy:.1e} |",
        "",
        f"**speed-up (SciPy / jaxdeploy warm): {t_scipy / warm:.0f}x** (target >= 100x; "
        f"error target < 1e-8: {'met' if err_jax < 1e-8 else 'NOT met'})",
        "",
    ]

    # Accuracy against time for the knobs.
    lines += [
        "## Accuracy against time (jaxdeploy knobs)",
        "",
        "| rtol = atol | n_grid | compile + first (s) | warm (s) | max rel. error of P_p |",
        "|---|---|---|---|---|",
    ]
    tols = [1e-4, 1e-8, 1e-13] if args.quick else [1e-3, 1e-5, 1e-8, 1e-10, 1e-13]
    grids = [256] if args.quick else [64, 256, 1024]
    for n_grid in grids:
        for tol in tols:
            f, w, p = timed(jax_curve(ratios, rtol=tol, atol=tol, n_grid=n_grid), repeats=3)
            e = float(np.max(np.abs(np.asarray(p) - reference) / np.abs(reference)))
            lines.append(f"| {tol:g} | {n_grid} | {f:.2f} | {w:.4f} | {e:.1e} |")
    lines += ["", "SciPy accuracy knob (brentq xtol, quad eps):", "", "| xtol = eps | time (s) | max rel. error |", "|---|---|---|"]
    m = max(n // 10, 20)
    sub = np.asarray(ratios)[:: max(n // m, 1)]
    sub_ref = reference[:: max(n // m, 1)]
    for tol in ([1e-6, 1e-13] if args.quick else [1e-4, 1e-6, 1e-9, 1e-13]):
        t0 = time.perf_counter()
        p = scipy_curve(sub, xtol=tol, quad_eps=tol)
        dt = (time.perf_counter() - t0) * n / len(sub)
        e = float(np.max(np.abs(p - sub_ref) / np.abs(sub_ref)))
        lines.append(f"| {tol:g} | {dt:.3f} (scaled to {n} points) | {e:.1e} |")
    text = "\n".join(lines) + "\n"
    print(text)
    pathlib.Path(args.out).write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
