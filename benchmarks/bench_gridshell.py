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
    PYTHONPATH=$PWD python benchmarks/bench_gridshell.py --speed [N ...]

``--speed``: per N only the compile and step costs: first call minus warm solve (compilation,
wall and process CPU), warm solve (best of 3), Newton steps, and per Newton step the Jacobian
values (coloured products and local derivatives, jitted, best of 5) and one SciPy SuperLU
(COLAMD) factorisation of the KKT matrix at the equilibrium (best of 3, process CPU).

    PYTHONPATH=$PWD python benchmarks/bench_gridshell.py --spec [N [STEPS]] [TARGET ...]   (default 8 60, all)

``--spec``: the gridshell design spec (``design_examples/gridshell_hemisphere.json``: lengths per
element, pressures and shell ratios, surface + deploy + synchrony objectives, L-BFGS) run by
``jaxdeploy.design.spec_run.run_spec`` with N cells on the targets of ``SPEC_TARGETS``
(``hemisphere`` R = 0.25 m; ``paraboloid`` R = 0.25 m, height 0.15 m; ``ellipse``: the elliptic
dome ``design_examples/gridshell_dome.obj``, semi-axes 0.36 x 0.24 m, height 0.15 m): time per
iteration (median, compile excluded), solves per iteration (mean line-search trials, each one
warm-started solve and its adjoint), Newton steps per evaluation (mean), the warm solve of
:func:`main` on the same scene in the same process (best of 3, wall and process CPU) and the
iteration's cost in those warm solves, RMS distance of the joints and element midpoints to the
target before (the released net) and after, and the first iteration at which the RMS is at most
half the released net's; the baseline in the same run: the same problem at N = 3 with central
finite-difference gradients (``Optimizer(gradient="fd")``: 2 n extra warm solves per iteration).

Timings are wall clock on a shared machine: noisy.
"""

from __future__ import annotations

import sys
import time

import jax

jax.config.update("jax_enable_x64", True)

import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

from jaxdeploy.rods.gridshell import gridshell, solve_gridshell, with_lengths  # noqa: E402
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
        eq, first = _t(lambda: solve_gridshell(sh, stability=False))
        eq, warm = _best(lambda: solve_gridshell(sh, stability=False))
        L = jnp.asarray(sh.element_lengths)
        apex = sh.joint_nodes[[k for k, ij in enumerate(net.index) if ij[0] == 0 and ij[1] == 0][0]][0]

        def apex_z(L):
            return solve_gridshell(with_lengths(sh, L), stability=False).nodes[apex, 2]

        g = jax.jit(jax.grad(apex_z))
        _t(g, L)
        _, gt = _best(g, L * 1.0)
        dense = ""
        if N <= DENSE_MAX_N:
            solve_gridshell(sh, stability=False, linear_solver="dense")
            _, dw = _best(lambda: solve_gridshell(sh, stability=False, linear_solver="dense"), k=2)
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


def _cpu(f, k):
    best = float("inf")
    for _ in range(k):
        t0 = time.process_time()
        jax.block_until_ready(f())
        best = min(best, time.process_time() - t0)
    return best


def speed(Ns):
    """Compile and per-step costs (module docstring, ``--speed``)."""
    import lineax as lx
    import scipy.sparse as sp
    import scipy.sparse.linalg as spl

    from jaxdeploy.rods.core.sparse import linearised_products, sparse_jacobian_values
    from jaxdeploy.rods.spatial import _local as LOC
    from jaxdeploy.rods.spatial import _sparse as S

    @jax.jit
    def coloured(y, m):
        op = lx.JacobianLinearOperator(lambda z, a: S.ext_residual(z, a), y, m)
        mv, rmv = linearised_products(op)
        return sparse_jacobian_values(mv, rmv, S.spatial_kkt_pattern(m), y.dtype)

    local = jax.jit(LOC.kkt_values)
    s = hemisphere(R)
    print("N  sparse_n  nnz  compile_wall_s  compile_cpu_s  warm_s  warm_cpu_s  steps  jac_coloured_ms  jac_local_ms"
          "  superlu_ms  fill")
    for N in Ns:
        net = chebyshev_net(s, step_for_cells(s, N))
        sh = gridshell(net, s, 0.01, segments=2)
        m = sh.model
        c0, w0 = time.process_time(), time.perf_counter()
        eq = jax.block_until_ready(solve_gridshell(sh, stability=False))
        first_cpu, first = time.process_time() - c0, time.perf_counter() - w0
        warm = min(_t(lambda: solve_gridshell(sh, stability=False))[1] for _ in range(3))
        warm_cpu = _cpu(lambda: solve_gridshell(sh, stability=False), 3)
        y = S.to_extended(m, eq.x, eq.multipliers, eq.nodes)  # closure multipliers 0: the same pattern
        p = S.spatial_kkt_pattern(m)
        coloured(y, m), local(y, m)
        jc = _cpu(lambda: coloured(y, m), 5)
        jl = _cpu(lambda: local(y, m), 5)
        A = sp.csc_matrix((np.asarray(coloured(y, m)), (p.rows, p.cols)), shape=(p.n, p.n))
        lu = spl.splu(A, permc_spec="COLAMD")
        fac = _cpu(lambda: spl.splu(A, permc_spec="COLAMD"), 3)
        print(f"{N:<3}{p.n:>9}{p.nnz:>8}{first - warm:>15.2f}{first_cpu - warm_cpu:>15.2f}{warm:>8.3f}{warm_cpu:>12.3f}"
              f"{int(eq.steps):>7}{1e3 * jc:>17.1f}{1e3 * jl:>14.1f}{1e3 * fac:>12.1f}{lu.L.nnz + lu.U.nnz:>10}",
              flush=True)


def _spec_doc(N, steps, target):
    import json
    import os

    here = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "design_examples")
    with open(os.path.join(here, "gridshell_hemisphere.json")) as fh:
        d = json.load(fh)
    d.pop("checkpoint")
    d.update(net={"cells": N}, target=target, optimizer={"method": "lbfgs", "steps": steps})
    return d, here


SPEC_TARGETS = {"hemisphere": {"builtin": "hemisphere", "radius": R},
                "paraboloid": {"builtin": "paraboloid", "radius": R, "height": 0.15},
                "ellipse": {"file": "gridshell_dome.obj", "units": "m"}}


def _warm_solve(shell):
    """Warm solve of ``shell`` at its net lengths as in :func:`main` (compiled, started from the
    net): best of 3, wall and process CPU seconds, and its Newton steps."""
    solve_gridshell(shell, stability=False)
    eq, wall = _best(lambda: solve_gridshell(shell, stability=False))
    cpu = _cpu(lambda: jax.block_until_ready(solve_gridshell(shell, stability=False)), 3)
    return wall, cpu, int(eq.steps)


def spec_design(N=8, steps=60, names=None):
    from jaxdeploy.design.optimize import Optimizer, optimize
    from jaxdeploy.design.spec import parse_spec
    from jaxdeploy.design.spec_run import run_spec

    targets = {k: SPEC_TARGETS[k] for k in (names or ("hemisphere", "paraboloid"))}
    print(f"{'target':<11}{'N':>3}{'params':>7}{'iters':>6}{'s/iter':>8}{'solves/it':>10}{'newton/ev':>10}"
          f"{'warm s':>8}{'warm cpu':>9}{'it/warm':>8}{'rms0 mm':>9}{'rms mm':>8}{'ratio':>7}{'half at':>8}"
          f"{'total s':>9}", flush=True)
    for name, t in targets.items():
        d, here = _spec_doc(N, steps, t)
        spec = parse_spec(d, here)
        w0 = time.perf_counter()
        res = run_spec(spec)
        wall = time.perf_counter() - w0
        rep = res.report
        s = rep["surface"]
        # RMS along the run: the surface term is mean d^2 / scale^2 at every accepted iterate
        scale = next(o.scale for o in spec.objectives if o.kind == "surface")
        acc = np.asarray(res.history["accepted"], bool)
        rms = scale * np.sqrt(np.asarray(res.history["term/surface"], float))[acc]
        half = next((k for k, r in enumerate(rms) if r <= 0.5 * s["rms_before"]), None)
        newton = np.asarray(res.history.get("solver_iterations", [np.nan]), float)[1:]
        ws, wc, _ = _warm_solve(spec.scene.shell)  # same process, right after the run
        print(f"{name:<11}{N:>3}{len(spec.space.free_keys):>7}{rep['iterations']:>6}{rep['seconds_per_iteration']:>8.3f}"
              f"{rep['solves_per_iteration']:>10.2f}{float(np.mean(newton)):>10.2f}{ws:>8.3f}{wc:>9.3f}"
              f"{rep['seconds_per_iteration'] / ws:>8.2f}{1e3 * s['rms_before']:>9.3f}{1e3 * s['rms_after']:>8.3f}"
              f"{s['rms_after'] / s['rms_before']:>7.3f}{str(half):>8}{wall:>9.1f}  {res.status}", flush=True)
    # baseline: central finite differences of the same objective (N = 3, a few iterations)
    d, here = _spec_doc(3, 3, targets["hemisphere"])
    prob = parse_spec(d, here).problem()
    for grad in ("implicit", "fd"):
        r = optimize(prob, method=Optimizer.create("lbfgs", gradient=grad), steps=3, progress=False)
        t = np.diff(np.asarray(r.history["time"], float))[1:]
        print(f"baseline N=3 {grad:>8} gradient: {float(np.median(t)):.3f} s per iteration "
              f"({len(prob.space.free_keys)} parameters)", flush=True)


if __name__ == "__main__":
    args = sys.argv[1:]
    if args and args[0] == "--spec":
        nums = [int(a) for a in args[1:] if a.isdigit()]
        spec_design(*nums[:2], names=[a for a in args[1:] if not a.isdigit()] or None)
    elif args and args[0] == "--speed":
        speed([int(a) for a in args[1:]] or [4, 8, 16])
    else:
        main([int(a) for a in args] or [2, 3, 4, 6, 8, 12, 16])
