"""Gridshell benchmark: hemisphere (R = 0.25 m) Chebyshev-net gridshells, N net steps from the
apex to the equator, 2 edges per element; the default (sparse, maximal-coordinate) KKT Newton
of jaxdeploy.rods.spatial, and the dense (reduced-coordinate, LU) path where it is affordable.

Prints, per N: unknowns (reduced + multipliers) and the sparse system's size, first-call
(compile + solve) and warm solve times (best of 3), Newton steps, the gradient of the apex
height with respect to all element lengths (implicit adjoint) in units of warm solves, the
dense path's warm solve for N <= DENSE_MAX_N, and for small N the baseline a researcher would
write: the same discrete energy and constraints minimised by
``scipy.optimize.minimize(method="SLSQP")`` with jitted energy/constraint values and gradients,
started from the same net.

    PYTHONPATH=$PWD python benchmarks/bench_gridshell.py [N ...]     (default 2 3 4 6 8 12 16)

Timings are wall clock on a shared machine: noisy.
"""

from __future__ import annotations

import sys
import time

import jax

jax.config.update("jax_enable_x64", True)

import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

from jaxdeploy.rods.gridshell import deploy, gridshell, with_lengths  # noqa: E402
from jaxdeploy.rods.gridshell.nets import chebyshev_net, hemisphere, step_for_cells  # noqa: E402
from jaxdeploy.rods.spatial import constraints, energy, initial_guess  # noqa: E402

R = 0.25
SCIPY_MAX_N = 3  # SLSQP's dense QP on ~10^3 variables runs for many minutes beyond this
DENSE_MAX_N = 4  # the dense path: 0.9 s at N = 4, 11 s at N = 8
DESIGN_MAX_N = 8  # the correction design's time per iteration is measured up to this N
DESIGN_ITERATIONS = 5


def _t(f, *a):
    t0 = time.perf_counter()
    out = jax.block_until_ready(f(*a))
    return out, time.perf_counter() - t0


def _best(f, *a, k=3):
    out, t = _t(f, *a)
    for _ in range(k - 1):
        t = min(t, _t(f, *a)[1])
    return out, t


def scipy_baseline(shell):
    from scipy.optimize import minimize

    m = shell.model
    E = jax.jit(lambda x: energy(x, m))
    gE = jax.jit(jax.grad(lambda x: energy(x, m)))
    c = jax.jit(lambda x: constraints(x, m))
    jc = jax.jit(jax.jacfwd(lambda x: constraints(x, m)))
    x0 = np.asarray(initial_guess(m))
    E(x0), gE(x0), c(x0), jc(x0)  # compile outside the timing
    t0 = time.perf_counter()
    res = minimize(lambda x: float(E(x)), x0, jac=lambda x: np.asarray(gE(x)), method="SLSQP",
                   constraints=[{"type": "eq", "fun": lambda x: np.asarray(c(x)), "jac": lambda x: np.asarray(jc(x))}],
                   options={"maxiter": 300, "ftol": 1e-14})
    return time.perf_counter() - t0, res.success, float(E(res.x))


def main(Ns):
    from jaxdeploy.rods.spatial._sparse import n_ext

    s = hemisphere(R)
    print("N  unknowns  sparse_n  first_s  warm_s  steps  grad_s  grad/solve  converged  dense_warm_s  dense/sparse")
    for N in Ns:
        net = chebyshev_net(s, step_for_cells(s, N))
        sh = gridshell(net, s, 0.01, segments=2)
        n = sh.model.n_x + sh.model.n_constraints
        eq, first = _t(lambda: deploy(sh, stability=False))
        eq, warm = _best(lambda: deploy(sh, stability=False))
        L = jnp.asarray(sh.element_lengths)
        apex = sh.joint_nodes[[k for k, ij in enumerate(net.index) if ij[0] == 0 and ij[1] == 0][0]][0]

        def apex_z(L):
            return deploy(with_lengths(sh, L), stability=False).nodes[apex, 2]

        g = jax.jit(jax.grad(apex_z))
        _t(g, L)
        _, gt = _best(g, L * 1.0)
        dense = ""
        if N <= DENSE_MAX_N:
            deploy(sh, stability=False, linear_solver="dense")
            _, dw = _best(lambda: deploy(sh, stability=False, linear_solver="dense"), k=2)
            dense = f"{dw:>14.3f}{dw / warm:>14.1f}"
        print(f"{N:<3}{n:>9}{n_ext(sh.model):>10}{first:>9.2f}{warm:>8.3f}{int(eq.steps):>7}{gt:>8.3f}{gt / warm:>12.2f}"
              f"{bool(eq.converged)!s:>11}{dense}", flush=True)
        if N <= DESIGN_MAX_N:  # the correction design (jaxdeploy.design.gridshell): one value and gradient per iteration
            from jaxdeploy.design.gridshell import correct_lengths

            cr = correct_lengths(sh, net, s, iterations=DESIGN_ITERATIONS)
            print(f"   correction design: {cr.seconds_per_iteration:.3f} s per iteration "
                  f"({cr.seconds_per_iteration / warm:.2f} warm solves), RMS {cr.rms_distance_before * 1e3:.3f} -> "
                  f"{cr.rms_distance_after * 1e3:.3f} mm in {cr.iterations} iterations, converged={cr.converged}",
                  flush=True)
        if N <= SCIPY_MAX_N:
            st, ok, e = scipy_baseline(sh)
            print(f"   scipy SLSQP: {st:.2f} s = {st / warm:.1f} x the warm Newton solve (success={ok}, "
                  f"energy {e:.6g} vs {float(eq.energy):.6g} J)", flush=True)


if __name__ == "__main__":
    main([int(a) for a in sys.argv[1:]] or [2, 3, 4, 6, 8, 12, 16])
