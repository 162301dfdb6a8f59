"""Where the first call of a network solve goes: CPU seconds (``time.process_time``) of tracing and
XLA compilation, part by part, for the N x N lattice of ``bench_rods.lattice_scene``.

Run: ``python benchmarks/profile_rods_compile.py N`` (e.g. 8, 16, 32). Parts: the KKT residual
alone, the coloured sparse Jacobian values, the whole solve as the public call compiles it
(host-packed arrays, leafless scene placeholders) and the host-side pieces of a first call
(initial guess, pattern and colouring, host packing). Used for the lattice notes in
benchmarks/RESULTS_rods.md.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

import jax  # noqa: E402

jax.config.update("jax_enable_x64", True)

import equinox as eqx  # noqa: E402

import bench_rods as BR  # noqa: E402
from jaxdeploy.rods.planar import solve as S  # noqa: E402
from jaxdeploy.rods.planar.discrete import assemble, initial_guess, with_arrays  # noqa: E402
from jaxdeploy.rods.core.sparse import linearised_products, sparse_jacobian_values  # noqa: E402


def cpu(fn):
    t = time.process_time()
    out = fn()
    return out, time.process_time() - t


def trace_compile(name, fn, *args):
    low, t_trace = cpu(lambda: jax.jit(fn).lower(*args))
    _, t_comp = cpu(low.compile)
    print(f"{name:42s} trace {t_trace:6.2f} s   XLA compile {t_comp:6.2f} s", flush=True)


def main(N):
    model, t_asm = cpu(lambda: assemble(BR.lattice_scene(N), 4))
    y0, t_guess = cpu(lambda: initial_guess(model).block_until_ready())
    packed = with_arrays(model)
    pattern, t_pat = cpu(lambda: S.kkt_pattern(packed))
    leaves, treedef = jax.tree_util.tree_flatten(model)
    arrays, t_pack = cpu(lambda: S._host_arrays(treedef, leaves))
    print(f"N = {N}: {model.n_elements} elements, {model.n_y} unknowns, {len(leaves)} array leaves; {pattern}")
    print(f"host: assemble {t_asm:.2f} s, initial guess {t_guess:.2f} s, pattern + colouring {t_pat:.2f} s, "
          f"host packing {t_pack:.3f} s")
    trace_compile("residual (scene leaves traced)", lambda m, y: S.kkt_residual(y, with_arrays(m)), model, y0)

    def jac(a, y):
        m = eqx.tree_at(lambda mm: mm.arrays, packed, a)
        op = jax.tree_util.Partial(S.kkt_residual)
        import lineax as lx

        mv, rmv = linearised_products(lx.JacobianLinearOperator(lambda z, mm: op(z, mm), y, m))
        return sparse_jacobian_values(mv, rmv, pattern, y.dtype)

    trace_compile("sparse Jacobian values (packed arrays)", jac, arrays, y0)
    opts = (None, None, 100, False, 1e-9, 1, "sparse")
    holder = jax.tree_util.tree_unflatten(treedef, [()] * len(leaves))  # as solve._dispatch builds it

    def whole(a, y):
        return S._solve_impl(eqx.tree_at(lambda mm: mm.arrays, holder, a, is_leaf=lambda x: x is None), y, *opts)

    trace_compile("whole solve (packed arrays, leafless scene)", whole, arrays, y0)
    _, t_first = cpu(lambda: S.solve(model, y0, stability=False, linear_solver="sparse").y.block_until_ready())
    print(f"public first call (S.solve, guess given): {t_first:.2f} s CPU")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 8)
