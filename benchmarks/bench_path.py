"""Benchmark of the deployment path (issue 12); writes benchmarks/RESULTS_path.md and prints it.

1. Time per frame against the number of elements E: a clamped cantilever chain of E equal
   elements (rigid joints, under its weight) inflated from one supply, 12 frames, 8 segments
   per element. Cold (first path of the topology: compilation included) and warm (a second
   path with another weight: nothing recompiles) process times, solves per frame.
2. The wing (8 elements) at the CLI's settings (24 frames, 16 segments), cold and warm.

Run: ``python benchmarks/bench_path.py [--quick]`` (CPU; float64). The inflation sequence's
own cost is in ``RESULTS_deploy.md``; here it is included in the path's time.
"""

from __future__ import annotations

import argparse
import pathlib
import platform
import time
import warnings

import jax

jax.config.update("jax_enable_x64", True)
warnings.filterwarnings("ignore", message=r"H/R = .* thin-wall")

import numpy as np  # noqa: E402

from jaxdeploy.rods.path import deployment_path  # noqa: E402
from jaxdeploy.rods.planar.scene import Element, Joint, Scene, Supply, Support  # noqa: E402
from jaxdeploy.rods.scenes.three_point import DEFAULT_LAW  # noqa: E402
from jaxdeploy.rods.scenes.wing import wing_scene  # noqa: E402

OUT = pathlib.Path(__file__).with_name("RESULTS_path.md")


def chain(E, weight, length=0.6):
    h = length / E
    els = [Element(f"e{i}", h, "P", DEFAULT_LAW, start=(i * h, 0.0), weight=weight) for i in range(E)]
    joints = [Joint(f"j{i}", "rigid", [(f"e{i}", 1.0), (f"e{i + 1}", 0.0)]) for i in range(E - 1)]
    return Scene(els, [Supply("P", 0.0)], joints=joints, supports=[Support("root", "clamped", "e0", 0.0, (0.0, 0.0))])


def _timed(scene_fn, **kw):
    t0 = time.process_time()
    pr = deployment_path(scene_fn(0.002), **kw)
    cold = time.process_time() - t0
    t0 = time.process_time()
    pr2 = deployment_path(scene_fn(0.003), **kw)
    warm = time.process_time() - t0
    return cold, warm, pr, pr2


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    sizes = [1, 2, 4, 8] if args.quick else [1, 2, 4, 8, 16, 32]
    frames = 12
    lines = ["# Deployment path benchmark (`benchmarks/bench_path.py`)", "",
             f"Machine: {platform.machine()}, {jax.device_count()} x {jax.default_backend()}, jax {jax.__version__}, "
             "float64; shared and loaded (several engineers on 2 cores): process (CPU) seconds.", "",
             f"## 1. Time per frame against the number of elements (cantilever chain, {frames} frames, 8 segments)",
             "", "| E | unknowns n_y | cold total (s) | warm total (s) | warm per frame (s) | solves per frame | "
             "all converged |", "|---|---|---|---|---|---|---|"]
    warm_pf = []
    for E in sizes:
        cold, warm, pr, pr2 = _timed(lambda w: chain(E, w), frames=frames, n_segments=8, inflation_steps=1200)
        from jaxdeploy.rods.planar.discrete import assemble

        ny = assemble(chain(E, 0.002), 8).n_y
        warm_pf.append(warm / frames)
        lines.append(f"| {E} | {ny} | {cold:.2f} | {warm:.2f} | {warm / frames:.3f} | "
                     f"{pr2.info['solves'] / frames:.2f} | {pr.ok and pr2.ok} |")
        print(lines[-1], flush=True)
    if len(sizes) > 2:
        k = np.polyfit(np.log(sizes[1:]), np.log(warm_pf[1:]), 1)[0]
        lines += ["", f"Fitted exponent of the warm time per frame against E (E >= 2): {k:.2f}."]
    lines += ["", "## 2. The wing (8 elements), CLI settings (24 frames, 16 segments, 2400 volume steps)", "",
              "| run | total (s) | per frame (s) | solves | snaps | bifurcations |", "|---|---|---|---|---|---|"]
    cold, warm, pr, pr2 = _timed(lambda w: wing_scene(weight=w), frames=24, n_segments=16)
    for label, t, p in (("cold (compilation included)", cold, pr), ("warm", warm, pr2)):
        lines.append(f"| {label} | {t:.2f} | {t / 24:.3f} | {p.info['solves']} | {len(p.snaps)} | "
                     f"{len(p.bifurcations)} |")
    lines += ["", "The warm cost per frame is a few Newton solves (more where a step is refined: the nucleation "
              "snap) with the dense reduced-Hessian eigenproblem of the stability verdict at each; the cold "
              "cost is dominated by compiling the Maxwell construction, the inflation scan and the solve, "
              "once per topology (the CLI's persistent cache keeps them between runs)."]
    text = "\n".join(lines) + "\n"
    OUT.write_text(text)
    print(text)


if __name__ == "__main__":
    main()
