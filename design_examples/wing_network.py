"""A winglike vein network (Fig. 1 analogue) deployed at increasing pressure.

Eight elements from a clamped root, rigid joints along the spar, pinned joints on the
trailing edge, two closed loops, self-weight; optional membrane ties. Lengths and pressures
are arguments of :func:`jaxdeploy.rods.scenes.wing.wing_scene`.
Run: ``python design_examples/wing_network.py --out out``.
"""

import argparse
import os

import jax

jax.config.update("jax_enable_x64", True)

from jaxdeploy.apps.plot.rods import plot_shapes  # noqa: E402
from jaxdeploy.rods.scenes.wing import wing_shapes  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", default="out", help="figure folder (default ./out/)")
    ap.add_argument("--pressure", type=float, nargs="+", default=[1e4, 2e4, 5e4, 1e5, 2e5])
    ap.add_argument("--membrane", action="store_true")
    args = ap.parse_args(argv)
    nodes, ok, stable = wing_shapes(args.pressure, membrane=args.membrane)
    for P, n, c, s in zip(args.pressure, nodes, ok, stable):
        print(f"P = {P:8.0f} Pa  spar tip = ({n[2, -1, 0]:.4f}, {n[2, -1, 1]:.4f}) m  converged={c}  stable={s}")
    path = plot_shapes(list(nodes), [f"P = {P / 1e3:g} kPa" for P in args.pressure],
                       os.path.join(args.out, "wing_network.png"), "wing network deployed at increasing pressure")
    print(f"figure: {path}")
    return path


if __name__ == "__main__":
    main()
