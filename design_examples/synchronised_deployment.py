"""Paper scene (Fig. 2d): four latex tubes, R = 3.7 mm, L = 10 cm, with shells R_s = 9.1 mm,
L_s = 17.5 cm against the same tubes without shells, on one volume-controlled supply.

Three runs, injected to 1.02 times the volume at which the shelled network is fully deployed:

* core-shell with the inferred plateau fluctuations (F = 0.15 P_p, see jaxdeploy.physics.inflation.paper):
  all four tubes nucleate before the first one is full (near-simultaneous deployment);
* core-shell without fluctuations: a strict sequence, each next tube when the previous reached L_s;
* bare tubes (balloons): only one tube deploys.

Run: ``python design_examples/synchronised_deployment.py [--out out/fig2d_deployment.png]
[--seed 1] [--steps 4000]``. Prints a JSON summary and writes the figure.
"""

from __future__ import annotations

import argparse
import sys

import jax

jax.config.update("jax_enable_x64", True)

import numpy as np  # noqa: E402

from jaxdeploy.jsonio import dump_json  # noqa: E402
from jaxdeploy.physics.inflation import (  # noqa: E402
    deployment_model,
    full_deployment_volume,
    linear_injection,
    simulate,
    summary,
)
from jaxdeploy.physics.inflation.paper import FLUCTUATION, RADIUS, SHELL_RADIUS, paper_network  # noqa: E402

RATIO = SHELL_RADIUS / RADIUS


def run(seed: int = 1, steps: int = 4000, fluctuation: float = FLUCTUATION):
    """The three sequences and their summaries: ``({label: Sequence}, {label: summary})``."""
    shelled = deployment_model(paper_network(4, RATIO, fluctuation, seed))
    quiet = deployment_model(paper_network(4, RATIO, 0.0))
    free = deployment_model(paper_network(4, None, 0.0))
    inj = linear_injection(1.02 * float(full_deployment_volume(quiet)[0]), steps)
    seqs = {
        f"core-shell, F = {fluctuation:g}": simulate(shelled, inj),
        "core-shell, F = 0": simulate(quiet, inj),
        "balloon": simulate(free, inj),
    }
    drops = dict(shelled=float(quiet.drop[0]), free=float(free.drop[0]))
    return seqs, {k: summary(v) for k, v in seqs.items()}, drops


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/fig2d_deployment.png")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--steps", type=int, default=4000)
    args = ap.parse_args(argv)
    seqs, sums, drops = run(args.seed, args.steps)
    info = dict(
        shell_ratio=RATIO,
        drop=drops["shelled"],
        required_fluctuation=drops["shelled"] / (1.0 - drops["shelled"]),  # P_m / P_p - 1
        fluctuation=FLUCTUATION,
        free_drop=drops["free"],
        runs=sums,
    )
    from jaxdeploy.apps.plot.inflation import deployment_figure

    path, _ = deployment_figure(seqs, args.out, title="Fig. 2d analogue: 4 tubes R = 3.7 mm, L = 10 cm")
    info["figure"] = str(path)
    print(dump_json(info))
    ok = (
        len(sums["balloon"]["order"]) == 1
        and np.all(np.isfinite([x for x in sums["core-shell, F = 0"]["nucleation_volumes"] if x is not None]))
    )
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
