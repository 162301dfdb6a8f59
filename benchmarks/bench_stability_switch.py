"""Where the dense stability verdict stops paying: the jitted reduced-Hessian eigenproblem against
the sparse inertia + Lanczos verdict, for a spatial cantilever of growing size (the planar side's
numbers: ``benchmarks/PROFILE_rods.md``). Sets ``jaxdeploy.rods.core.equilibrium.DENSE_STABILITY_MAX``.

    PYTHONPATH=$PWD python benchmarks/bench_stability_switch.py

Quick (about a minute); best of five warm calls each, in ms.
"""

import time

import jax
import numpy as np

jax.config.update("jax_enable_x64", True)

from jaxdeploy.rods.spatial import Load3, Rod3, Support3, assemble, solve, sparse_stability3, stability3  # noqa: E402
from jaxdeploy.rods.spatial import _sparse as S  # noqa: E402  (benchmark: the maximal-coordinate state)


def best(f, *a):
    jax.block_until_ready(f(*a))
    ts = []
    for _ in range(5):
        t = time.perf_counter()
        jax.block_until_ready(f(*a))
        ts.append(time.perf_counter() - t)
    return min(ts) * 1e3


def main():
    z, x = np.array([0, 0, 1.0]), np.array([1.0, 0, 0])
    P = np.array([[0, 0, 0], [1.0, 0, 0]])
    dense = jax.jit(lambda mm, xx, ll: stability3(mm, xx, ll))
    sparse = jax.jit(lambda mm, yy: sparse_stability3(mm, yy))
    for seg in (8, 16, 32, 64):
        m = assemble([Rod3(P, np.array([1.0]), normal=z)], [Support3("clamped", 0, 0, P[0], tangent=x, normal=z)],
                     loads=[Load3(0, 1, np.array([0, 0.1, -0.2]))], n_segments=seg)
        eq = solve(m, linear_solver="sparse")
        y = S.to_extended(m, eq.x, eq.multipliers, eq.nodes)
        print(f"n_x={m.n_x:4d}  dense {best(dense, m, eq.x, eq.multipliers):8.2f} ms  "
              f"sparse {best(sparse, m, y):7.2f} ms", flush=True)


if __name__ == "__main__":
    main()
