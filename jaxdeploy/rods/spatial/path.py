r"""The quasi-static path of a spatial rod network whose parameters move (``docs/theory/path.md#spatial-path``).

A path is a family of :class:`~jaxdeploy.rods.spatial.SpatialModel`\ s of one topology,
``model_at(t)`` for a path parameter ``t`` (for an inflated network: the injected volume, with
the lengths, stiffnesses and axial stiffnesses of :mod:`jaxdeploy.rods.gridshell.path`). Along it:

* **Frames** warm-started from the last accepted state (:func:`jaxdeploy.rods.spatial.solve`);
  a step that does not converge, or whose nodes move by more than ``snap_tol`` length scales,
  is halved (up to ``max_refine`` times); a step that still jumps at the finest level is a
  **snap** (a fold of the path), reported with its cause, never hidden.
* **Stability with the critical mode** at every frame (:func:`critical_mode`): the smallest
  eigenvalue of the Hessian of the Lagrangian on the tangent space of the constraints and its
  eigenvector, densely (reduced coordinates, ``Z^T H Z`` with ``Z`` from a complete QR) up to
  :data:`jaxdeploy.rods.spatial._solve.DENSE_STABILITY_MAX` reduced unknowns, above by
  shift-invert Lanczos on one sparse factorisation of the maximal-coordinate KKT matrix
  (:func:`jaxdeploy.rods.core.sparse.inertia_min_eig`; its closure multipliers recovered by
  least squares from the stationarity rows). Verdict: ``min_eigenvalue > -tol max|eigenvalue|``
  on the dense path (exact symmetries such as a pinned rod's spin give zero eigenvalues).
* **Bifurcations**: where a stable frame is followed by an unstable one, ``t`` is bisected to
  ``bisect_tol``; the record holds the bracket, both eigenvalues (sign change) and the critical
  mode (node displacements). The path then follows the branch reached from the unstable state
  perturbed along the mode, with the sign chosen by the **branch selector** ``selector(nodes)``
  (the perturbed guess with the larger value is tried first; the gridshell's: mean height, dome
  up), amplitudes growing from ``branch_amplitude`` length scales.
"""

from __future__ import annotations

import dataclasses
import time

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from jaxdeploy import _validate as V
from jaxdeploy.results import name as result_name
from jaxdeploy.rods.core.sparse import inertia_min_eig, sparse_jacobian_values
from jaxdeploy.rods.spatial import SpatialModel, constraints, initial_guess, nodes, solve
from jaxdeploy.rods.spatial import _sparse as S  # the extended (maximal-coordinate) system of this package
from jaxdeploy.rods.spatial import DENSE_STABILITY_MAX, lagrangian
from jaxdeploy.rods.spatial._solve import reduced_min_eig  # this package's dense reduced eigen-solve

__all__ = ["critical_mode", "SpatialPath", "spatial_path"]


@eqx.filter_jit
def _dense_mode(model, x, lam):
    H = jax.hessian(lagrangian, argnums=1)(model, x, lam)
    J = jax.jacfwd(constraints, argnums=1)(model, x)
    lo, dx, scale = reduced_min_eig(H, J)
    dX = jax.jvp(lambda z: nodes(model, z), (x,), (dx,))[1]
    return lo, scale, dx, dX


def _closure_multipliers(model, y):
    """``y`` with the closure multipliers that satisfy the node-position stationarity rows in the
    least-squares sense. Those rows are linear in them through the edge incidence (``+mu_e`` at an
    edge's end node, ``-mu_e`` at its start), so one small least-squares solve per component gives them
    (consistent at an equilibrium)."""
    npr = S.n_ext_primal(model)
    E, Nn = model.n_edges, model.n_nodes
    o = npr
    gX = S.ext_residual(y.at[o:o + 3 * E].set(0.0), model)[: 3 * Nn].reshape(Nn, 3)
    A = np.zeros((Nn, E))
    A[np.asarray(model.edge_hi), np.arange(E)] += 1.0
    A[np.asarray(model.edge_lo), np.arange(E)] -= 1.0
    mu = jnp.linalg.lstsq(jnp.asarray(A, y.dtype), -gX)[0]  # (E, 3)
    return y.at[o:o + 3 * E].set(mu.ravel())


@eqx.filter_jit
def _sparse_mode(model, x, lam, tol):
    X = nodes(model, x)
    y = _closure_multipliers(model, S.to_extended(model, x, lam, X))
    import lineax as lx

    pattern = S.spatial_kkt_pattern(model)
    op = lx.linearise(lx.JacobianLinearOperator(lambda z, a: S.ext_residual(z, a), y, model))
    vals = sparse_jacobian_values(op.mv, op.transpose().mv, pattern, y.dtype)
    npr = S.n_ext_primal(model)
    verdict, lo, mode = inertia_min_eig(pattern, vals, npr, jnp.arange(pattern.n) >= npr, tol)
    Nn = model.n_nodes
    dX = mode[: 3 * Nn].reshape(Nn, 3)
    starts = np.asarray([k for k in range(Nn) if k == 0 or model.node_rod[k] != model.node_rod[k - 1]])
    dx = jnp.concatenate([dX[starts].ravel(), mode[3 * Nn:]])
    return verdict == 1, lo, dx, dX


def critical_mode(model: SpatialModel, eq, tol: float = 1e-9):
    """``(stable, min_eigenvalue, dx, dX)`` at the equilibrium ``eq`` (an ``Equilibrium``): the
    verdict, the smallest eigenvalue of the constrained Hessian and its eigenvector as reduced
    unknowns ``dx`` (n_x,) and node displacements ``dX`` (n_nodes, 3) (module docstring; dense
    below ``DENSE_STABILITY_MAX`` reduced unknowns: J per unit of the reduced unknowns; sparse
    above: scaled maximal coordinates). No gradient flows."""
    x, lam = jax.lax.stop_gradient(eq.x), jax.lax.stop_gradient(eq.multipliers)
    if model.n_x <= DENSE_STABILITY_MAX:
        lo, scale, dx, dX = _dense_mode(model, x, lam)
        stable = bool(lo > -tol * scale)
    else:
        stable, lo, dx, dX = _sparse_mode(model, x, lam, tol)
        stable = bool(stable)
    return stable and bool(eq.converged), float(lo), np.asarray(dx), np.asarray(dX)


@dataclasses.dataclass
class SpatialPath:
    """Frames of a spatial path (SI; frame axis first): ``t`` (F,) path parameter; ``nodes``
    (F, n_nodes, 3) m; ``energy`` (F,) J; ``converged``, ``stable`` (F,); ``min_eigenvalue`` (F,)
    (:func:`critical_mode`'s units); ``result`` names; ``modes`` (F, n_nodes, 3) the critical
    mode's node displacements (unit norm over the mode vector); ``equilibria``: the frames'
    ``Equilibrium``; ``bifurcations``: dicts with ``t``, ``t_bracket``, ``eigenvalue_before``,
    ``eigenvalue_after``, ``frames``, ``mode`` (node displacements, list), ``branch`` (``"+"``/``"-"``
    relative to the selector, or None); ``snaps``: dicts with ``t_interval``, ``jump_m``, ``cause``;
    ``solves``: Newton solves in all."""

    t: np.ndarray
    nodes: np.ndarray
    energy: np.ndarray
    converged: np.ndarray
    stable: np.ndarray
    min_eigenvalue: np.ndarray
    result: list
    modes: np.ndarray
    equilibria: list
    bifurcations: list
    snaps: list
    solves: int
    seconds: float


def spatial_path(model_at, ts, *, length_scale: float, guess=None, snap_tol: float = 0.25, max_refine: int = 5,
                 bisect_tol: float = 1e-6, branch_amplitude: float = 0.02, selector=None,
                 stability_tol: float = 1e-9, linear_solver: str = "auto", max_steps: int = 100,
                 progress=None, inner=None) -> SpatialPath:
    """The path of ``model_at(t)`` (a function of the path parameter returning a
    :class:`SpatialModel` of one topology) over the increasing frame parameters ``ts`` (module
    docstring). ``length_scale`` (m) measures jumps (``snap_tol``) and branch amplitudes;
    ``bisect_tol``: bifurcations located to this width in ``t``; ``guess``: the first frame's
    start (default the layout); ``selector(nodes) -> float``: the branch selector (default
    none: ``+`` then ``-``); ``progress``: a callable told each finished frame index; ``inner``:
    further path parameters between the frames that the path visits (accepted states, stability
    and bifurcations as for frames) but does not record as frames: a continuation device for a
    path whose parameters move fast somewhere (an element's nucleation jump, spread over inner
    steps by the caller)."""
    t0 = time.perf_counter()
    ts = np.asarray(ts, float)
    if ts.ndim != 1 or ts.size < 2 or not np.all(np.diff(ts) > 0):
        raise ValueError(f"ts must hold at least two increasing path parameters, got {ts.tolist()}")
    V.positive("length_scale", length_scale)
    V.positive("snap_tol", snap_tol)
    V.positive("bisect_tol", bisect_tol)
    V.positive("branch_amplitude", branch_amplitude)
    counters = {"solves": 0}
    kw = dict(linear_solver=linear_solver, max_steps=max_steps)

    def run(m, g):
        counters["solves"] += 1
        return solve(m, g, **kw)

    def verdict(m, e):
        st, lo, dx, dX = critical_mode(m, e, stability_tol)
        return {"eq": e, "model": m, "stable": st, "lo": lo, "dx": dx, "dX": dX}

    def disp(a, b):
        return float(np.max(np.linalg.norm(np.asarray(a.nodes) - np.asarray(b.nodes), axis=-1)))

    bifurcations, snaps = [], []
    L = float(length_scale)

    def locate(ta, fa, tb, fb, frame):
        """Bisect ``[ta, tb]`` (stable at ``ta``, unstable at ``tb``); then follow the branch: the
        unstable state at the bracket's end perturbed along its critical mode (selector's sign
        first, growing amplitudes), solved there, and the stable state reached followed on to ``tb``."""
        t_end, a, b = tb, fa, fb
        while tb - ta > bisect_tol:
            tm = 0.5 * (ta + tb)
            mm = model_at(tm)
            em = run(mm, a["eq"])
            if not bool(em.converged):
                em = run(mm, b["eq"])
            if not bool(em.converged):
                break  # next to the bifurcation the Newton matrix is near-singular: the bracket so far
            fm = verdict(mm, em)
            if fm["stable"]:
                ta, a = tm, fm
            else:
                tb, b = tm, fm
        rec = {"t": 0.5 * (ta + tb), "t_bracket": [ta, tb], "frames": [frame - 1, frame],
               "eigenvalue_before": a["lo"], "eigenvalue_after": b["lo"], "mode": b["dX"].tolist(), "branch": None,
               "nodes": np.asarray(b["eq"].nodes).tolist()}
        dx = b["dx"] / max(float(np.max(np.abs(b["dX"]))), 1e-300)
        signs = [1.0, -1.0]
        if selector is not None:
            Xb = np.asarray(b["eq"].nodes)
            dX = b["dX"] / max(float(np.max(np.abs(b["dX"]))), 1e-300)
            if selector(Xb - L * dX) > selector(Xb + L * dX):
                signs = [-1.0, 1.0]
        best = None
        for amp in (branch_amplitude, 4 * branch_amplitude, 16 * branch_amplitude, 64 * branch_amplitude):
            for sign in signs:
                g = (jnp.asarray(np.asarray(b["eq"].x) + sign * amp * L * dx), b["eq"].multipliers)
                e2 = run(b["model"], g)
                if bool(e2.converged):
                    f2 = verdict(b["model"], e2)
                    if f2["stable"]:
                        best = (f2, "+" if sign > 0 else "-", amp)
                        break
            if best is not None:
                break
        bifurcations.append(rec)
        if best is None:
            return fb
        rec["branch"], rec["branch_amplitude"] = best[1], best[2]
        fb2 = best[0]
        fb2["prev"] = (tb, b["eq"])  # same t: no secant from the other branch
        if tb < t_end:
            fb2 = advance(tb, fb2, t_end, 0, frame)
        return fb2

    def predict(ta, fa, tb):
        """Secant predictor from the last two accepted states of one branch (else ``fa``)."""
        prev = fa.get("prev")
        if prev is None:
            return fa["eq"]
        tp, ep = prev
        if not ta > tp:
            return fa["eq"]
        w = (tb - ta) / (ta - tp)
        ea = fa["eq"]
        return (ea.x + w * (ea.x - ep.x), ea.multipliers + w * (ea.multipliers - ep.multipliers))

    def advance(ta, fa, tb, depth, frame):
        mb = model_at(tb)
        eb = run(mb, predict(ta, fa, tb))
        if not bool(eb.converged) and fa.get("prev") is not None:
            eb = run(mb, fa["eq"])
        ok = bool(eb.converged)
        jump = disp(fa["eq"], eb) if ok else np.inf
        if (not ok or jump > snap_tol * L) and depth < max_refine:
            tm = 0.5 * (ta + tb)
            fm = advance(ta, fa, tm, depth + 1, frame)
            if not bool(fm["eq"].converged):
                return fm
            return advance(tm, fm, tb, depth + 1, frame)
        fb = verdict(mb, eb)
        fb["prev"] = (ta, fa["eq"])
        if ok and fa["stable"] and not fb["stable"] and depth < max_refine:
            # a loss of stability is confirmed on halved steps first: a step may have left a
            # stable branch for an unstable one (a post-buckled state's basin is small near the
            # bifurcation), which the halved, better-predicted steps do not
            tm = 0.5 * (ta + tb)
            fm = advance(ta, fa, tm, depth + 1, frame)
            if not bool(fm["eq"].converged):
                return fm
            return advance(tm, fm, tb, depth + 1, frame)
        if ok and jump > snap_tol * L:
            snaps.append({"t_interval": [ta, tb], "jump_m": jump, "frames": [frame - 1, frame],
                          "cause": "fold of the rod network (the step still jumps after every halving)",
                          "eigenvalue_before": fa["lo"]})
        elif ok and fa["stable"] and not fb["stable"]:
            fb = locate(ta, fa, tb, fb, frame)
        return fb

    m0 = model_at(ts[0])
    e0 = run(m0, initial_guess(m0) if guess is None else guess)
    f = verdict(m0, e0)
    out = [f]
    good = (ts[0], f)
    if progress is not None:
        progress(0)
    extra = np.sort(np.asarray([] if inner is None else inner, float).ravel())
    for k in range(1, ts.size):
        for ti in extra[(extra > ts[k - 1]) & (extra < ts[k])]:
            if not ti > good[0]:
                continue
            fi = advance(good[0], good[1], ti, 0, k)
            if bool(fi["eq"].converged):
                good = (ti, fi)
        f = advance(good[0], good[1], ts[k], 0, k)
        out.append(f)
        if bool(f["eq"].converged):
            good = (ts[k], f)
        if progress is not None:
            progress(k)
    return SpatialPath(
        t=ts, nodes=np.stack([np.asarray(f["eq"].nodes) for f in out]),
        energy=np.array([float(f["eq"].energy) for f in out]),
        converged=np.array([bool(f["eq"].converged) for f in out]), stable=np.array([f["stable"] for f in out]),
        min_eigenvalue=np.array([f["lo"] for f in out]), result=[result_name(f["eq"].result) for f in out],
        modes=np.stack([f["dX"] for f in out]), equilibria=[f["eq"] for f in out], bifurcations=bifurcations,
        snaps=snaps, solves=counters["solves"], seconds=time.perf_counter() - t0)
