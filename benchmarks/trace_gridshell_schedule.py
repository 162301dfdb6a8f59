"""Trace of a gridshell path on a schedule (diagnostic, not a benchmark target): every Newton solve
(its path parameter ``t``, wall time, convergence, energy J, largest and mean node height m) and
every stability verdict (smallest eigenvalue, the critical mode's in-plane and out-of-plane node
norms) written, flushed, to ``LOG`` as the path goes, so a path that does not finish still says
where it stopped (``docs/theory/path.md#gridshell-from-flat``, sequential deployment).

    PYTHONPATH=$PWD python benchmarks/trace_gridshell_schedule.py u_then_v 5 LOG [CELLS [MAX_REFINE]]

(``u_then_v``, ``v_then_u`` or a JSON schedule file; frames; the log's path; cells, default 4;
the path's step halvings ``max_refine``, default 3 as in ``gridshell_path``.)
It wraps ``solve``/``critical_mode`` of :mod:`jaxdeploy.rods.spatial.path` and the path model's
``__call__`` for the log only; the path itself is :func:`jaxdeploy.rods.gridshell.path.gridshell_path`'s.
"""

import sys
import time

import jax
import numpy as np

jax.config.update("jax_enable_x64", True)

import jaxdeploy.rods.gridshell.path as GP  # noqa: E402
import jaxdeploy.rods.spatial.path as SP  # noqa: E402
from jaxdeploy.rods.gridshell.nets import chebyshev_net, hemisphere, step_for_cells  # noqa: E402
from jaxdeploy.rods.gridshell.schedule import load_schedule, sequential  # noqa: E402


def main(label, frames, logpath, cells=4, max_refine=3):
    sc = {"u_then_v": sequential(["u", "v"]), "v_then_u": sequential(["v", "u"])}.get(label) or load_schedule(label)
    T0 = time.time()
    log = open(logpath, "w")
    ts = {}
    _solve, _cm, _call = SP.solve, SP.critical_mode, GP.GridshellPathModel.__call__

    def solve(m, g, **kw):
        t = time.time()
        e = _solve(m, g, **kw)
        X = np.asarray(e.nodes)
        print(f"solve t={ts.get(id(m), float('nan')):.5f} {time.time() - T0:7.1f}s dt={time.time() - t:5.2f} "
              f"conv={bool(e.converged)} E={float(e.energy):.6g} zmax={X[:, 2].max():.4f} zmean={X[:, 2].mean():.4f}",
              file=log, flush=True)
        return e

    def critical_mode(m, e, tol=1e-9):
        r = _cm(m, e, tol)
        dX = r[3]
        print(f"  stab t={ts.get(id(m), float('nan')):.5f} stable={r[0]} lo={r[1]:.4g} "
              f"mode_inplane={float(np.linalg.norm(dX[:, :2])):.3g} mode_out={float(np.linalg.norm(dX[:, 2])):.3g}",
              file=log, flush=True)
        return r

    def call(self, v, lift=None):
        m = _call(self, v, lift)
        ts[id(m)] = float(v)
        return m

    SP.solve, SP.critical_mode, GP.GridshellPathModel.__call__ = solve, critical_mode, call
    s = hemisphere(0.25)
    net = chebyshev_net(s, step_for_cells(s, cells))
    res = GP.gridshell_path(net, s, frames=frames, supplies="rows", schedule=sc, max_refine=max_refine,
                            progress=lambda k: print("frame", k, round(time.time() - T0, 1), file=log, flush=True))
    for f in res["frames"]:
        print({k: f[k] for k in ("index", "parameter", "converged", "stable", "min_eigenvalue", "energy_J",
                                 "apex_height", "bumps", "symmetry", "result")}, file=log, flush=True)
    print("bifurcations", [{k: b[k] for k in ("parameter", "eigenvalue_before", "eigenvalue_after", "symmetry",
                                              "branch")} for b in res["bifurcations"]], file=log)
    print("final", res["final"], "solves", res["solves"], "seconds", res["seconds"], file=log, flush=True)


if __name__ == "__main__":
    a = sys.argv[1:]
    main(a[0], int(a[1]), a[2], *(int(x) for x in a[3:5]))
