"""Three-point bending of one deployed element at several pressures (Fig. 3a-b analogue).

Force-deflection curves of the discrete elastica (beam sliding over two frictionless
supports), the small-deflection law F = 48 B delta / L^3, the fitted B_eq(P), and where the
elastica softens (1 % below the law). Run: ``python design_examples/three_point_bending.py --out out``.
"""

import argparse
import os

import jax

jax.config.update("jax_enable_x64", True)

from jaxdeploy.apps.examples.beams import run_three_point  # noqa: E402
from jaxdeploy.apps.plot.rods import plot_three_point  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", default="out", help="figure folder (default ./out/)")
    ap.add_argument("--pressure", type=float, nargs="+", default=[2e4, 5e4, 1e5, 1.5e5])
    ap.add_argument("--span", type=float, default=0.14)
    args = ap.parse_args(argv)
    curves, fit = run_three_point(args.pressure, args.span)
    path = plot_three_point(curves, fit, args.span, os.path.join(args.out, "three_point_bending.png"))
    print(f"B_eq(P) = {float(fit.law.offset):.4g} + {float(fit.law.slope):.4g} P  (N m^2, Pa)")
    for (P, F, d, ok), B in zip(curves, fit.stiffness):
        dev = abs(F - 48 * B * d / args.span**3) / (F + 1e-300)
        soft = d[(dev > 0.01) & ok]
        where = f"{soft[0] / args.span:.3f}" if soft.size else "beyond the curve"
        print(f"P = {P:8.0f} Pa  B = {B:.4g} N m^2  softens by 1 % at delta/span = {where}")
    print(f"figure: {path}")
    return path


if __name__ == "__main__":
    main()
