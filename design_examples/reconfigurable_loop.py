"""Reconfiguration of a two-element loop by pressure (Fig. 3c-d analogue).

Outer element l_o (ends pinned together at A), inner element l_i from A to the outer
midpoint, each on its own supply; sweep B_o/B_i over four decades for l_i/l_o in
{0.45, 0.5, 0.55, 0.6} following the buckled branch, plot the inner amplitude / l_o and the
shapes. Run: ``python design_examples/reconfigurable_loop.py --out out``.
"""

import argparse
import os

import jax

jax.config.update("jax_enable_x64", True)

import numpy as np  # noqa: E402

from jaxdeploy.apps.plot.rods import plot_loop, plot_shapes  # noqa: E402
from jaxdeploy.rods.scenes.loop import loop_sweep  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", default="out", help="figure folder (default ./out/)")
    ap.add_argument("--n-segments", type=int, default=32)
    args = ap.parse_args(argv)
    ratios = np.logspace(-2, 2, 17)
    results = {li: loop_sweep(li, ratios, n_segments=args.n_segments) for li in (0.45, 0.5, 0.55, 0.6)}
    path = plot_loop(results, os.path.join(args.out, "loop_reconfiguration.png"))
    for li, rows in results.items():
        print(f"l_i/l_o = {li}: a/l_o from {rows[0]['amplitude_over_lo']:.4f} (B_o/B_i = {ratios[0]:g}) "
              f"to {rows[-1]['amplitude_over_lo']:.4f} (B_o/B_i = {ratios[-1]:g}); "
              f"all converged: {all(r['converged'] for r in rows)}")
    shown = [100.0, 1.0, 0.01]
    _, nodes = loop_sweep(0.55, ratios, n_segments=args.n_segments, return_nodes=True)
    pick = [int(np.argmin(abs(np.log(ratios / r)))) for r in shown]
    path2 = plot_shapes([nodes[i] for i in pick], [f"B_o/B_i = {r:g}" for r in shown],
                        os.path.join(args.out, "loop_shapes.png"), "loop, l_i/l_o = 0.55")
    print(f"figures: {path}, {path2}")
    return path, path2


if __name__ == "__main__":
    main()
