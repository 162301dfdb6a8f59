"""Equilibrium of a spatial rod network: KKT Newton on the stationarity of the Lagrangian
``L = U(x) + lambda . c(x)``, a stability verdict and implicit gradients (optimistix
``ImplicitAdjoint``), by one of two linear-algebra paths (``linear_solver=``):

* ``"dense"`` (or a lineax solver instance): reduced coordinates (:func:`kkt_residual`),
  ``optimistix.Newton`` with a dense lineax solve (``LU`` by default) and a
  Levenberg-Marquardt fallback; the Jacobian is formed by ``jacfwd`` (``n`` products) and
  factored densely, ``O(n^3)`` per step: for small networks. A scene with exact symmetries
  (a rod pinned at both ends can spin about its chord) has a singular KKT matrix: pass
  ``linear_solver=lineax.SVD()`` (minimum-norm Newton steps).
* ``"sparse"``: maximal coordinates with closure constraints
  (:mod:`jaxdeploy.rods.spatial._sparse`: every row local), the Jacobian from its stencil by
  coloured products, KLU / SuperLU factorisation (:class:`jaxdeploy.rods.core.sparse.SparseKLU`),
  the planar solver's :class:`~jaxdeploy.rods.planar.solve.DampedNewton`; ``O(n)`` per step.
  Float64 only. Above ``DENSE_STABILITY_MAX`` reduced unknowns (the planar models' threshold too:
  :data:`jaxdeploy.rods.core.equilibrium.DENSE_STABILITY_MAX`) the stability verdict comes from the
  inertia of the KKT factorisation and ``min_eigenvalue`` from shift-invert Lanczos on one sparse
  factorisation (:func:`jaxdeploy.rods.core.sparse.inertia_min_eig`: the reduced Hessian in maximal
  coordinates, scaled by ``max B / l``: its sign is the dense path's, its value is not); below,
  both from the dense reduced Hessian.
* ``"auto"`` (default): sparse from :data:`AUTO_SPARSE_MIN_UNKNOWNS` reduced unknowns plus
  multipliers (contact multipliers included) on, in float64.

A declared contact (:mod:`jaxdeploy.rods.spatial._contact`) adds its multipliers and smoothed
Fischer-Burmeister rows to either path's residual; on the dense path the solve is then the planar
solver's :class:`~jaxdeploy.rods.planar.solve.DampedNewton` too.

Both paths give the same equilibrium and gradients to round-off (``tests/test_spatial_sparse.py``).
Measured costs: ``benchmarks/RESULTS_gridshell.md``.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import lineax as lx
import numpy as np
import optimistix as optx

from jaxdeploy._deprecate import alias, warn_once
from jaxdeploy.results import RESULTS, from_optimistix, is_successful, raise_if_failed, where
from jaxdeploy.rods.core.equilibrium import DENSE_STABILITY_MAX
from jaxdeploy.rods.core.equilibrium import Equilibrium as BaseEquilibrium
from jaxdeploy.rods.core.newton import DampedNewton
from jaxdeploy.rods.planar.solve import KLU_MAX_UNKNOWNS
from jaxdeploy.rods.core.sparse import SparseKLU, inertia_min_eig, sparse_jacobian_values
from jaxdeploy.rods.spatial import _contact as C
from jaxdeploy.rods.spatial import _sparse as S
from jaxdeploy.rods.spatial._assemble import initial_guess
from jaxdeploy.rods.spatial._local import kkt_values as local_kkt_values
from jaxdeploy.rods.spatial._local import supports as local_supports
from jaxdeploy.rods.spatial._model import (SpatialModel, axial_strain, constraints, edge_strain, energy, energy_of,
                                           frames, nodes)


__all__ = ["Equilibrium", "LOCAL_JACOBIAN_MIN_UNKNOWNS", "reduced_min_eig", "kkt_residual", "lagrangian", "solve", "stability3", "sparse_stability3",
           "AUTO_SPARSE_MIN_UNKNOWNS", "DENSE_STABILITY_MAX"]

#: ``linear_solver="auto"`` picks the sparse path from this many reduced unknowns plus
#: multipliers on (float64). Measured: benchmarks/RESULTS_gridshell.md.
AUTO_SPARSE_MIN_UNKNOWNS = 150


def lagrangian(model: SpatialModel, x, lam, mu=None):
    """``U + lambda . c`` (J), plus the contact term ``(B_ref / L_ref) mu . g / L_ref`` when declared.
    The model comes first (the planar :func:`jaxdeploy.rods.planar.discrete.lagrangian`'s order);
    the former ``lagrangian(x, lam, model, mu)`` still works (deprecated, warns once)."""
    if not isinstance(model, SpatialModel) and isinstance(lam, SpatialModel):
        warn_once("jaxdeploy.rods.spatial.lagrangian(x, lam, model, mu)", "lagrangian(model, x, lam, mu)")
        model, x, lam = lam, model, x
    out = energy(model, x) + jnp.dot(lam, constraints(model, x))
    if model.contact is not None:
        out = out + C.contact_lagrangian(model, nodes(model, x), mu)
    return out


def _split(model, y):
    nx, m = model.n_x, model.n_constraints
    return y[:nx], y[nx:nx + m], y[nx + m:]


def kkt_residual(y, model: SpatialModel):
    """``(dL/dx, c(x))`` for ``y = (x, lambda)``; with a declared contact ``y = (x, lambda, mu)``
    (``mu`` dimensionless, ``force / F_ref``) and the Fischer-Burmeister rows appended."""
    x, lam, mu = _split(model, y)
    g = jax.grad(lagrangian, argnums=1)(model, x, lam, mu)
    parts = [g, constraints(model, x)]
    if model.contact is not None:
        parts.append(C.contact_fb_rows(model, nodes(model, x), mu))
    return jnp.concatenate(parts)


class Equilibrium(BaseEquilibrium):
    """A spatial solve's outcome: the fields of :class:`jaxdeploy.rods.core.equilibrium.Equilibrium`
    and the spatial ones.

    Shared: ``y`` (flat state ``(x, multipliers, contact multipliers)``, reduced coordinates;
    the contact multipliers dimensionless, ``force / F_ref``), ``nodes`` (n_nodes, 3) m,
    ``result`` (a :class:`jaxdeploy.results.RESULTS` member: ``successful``; or the Newton
    iteration's failure such as ``max_steps_reached`` or ``singular``, ``residual_too_large``,
    ``nonfinite``), ``converged`` derived from it, ``iterations`` (Newton plus any fallback
    steps), ``residual`` (max-norm of the KKT residual: in J per unit of the unknowns on the
    dense path, dimensionless (scaled by ``max B / l``) on the sparse path), and when asked
    (``stability=True``) ``stable``, ``min_eigenvalue`` (of the reduced Hessian: J per unit of the
    reduced unknowns on the dense stability path; in maximal coordinates, dimensionless, on the
    sparse one (module docstring); never NaN) and ``mode`` (its unit eigenvector in the reduced
    unknowns ``x``; on the sparse path the Lanczos vector's rod starts and Cayley vectors), else
    all three None.

    Spatial: ``x`` (reduced unknowns: rod starts and Cayley vectors, ``y[:n_x]``), ``multipliers``
    (of the model's constraints, physical units), ``frames`` (E, 4), ``energy`` J,
    ``max_axial_strain``, ``contact_forces`` (N, one per contact candidate; None without a
    declared contact)."""

    x: jnp.ndarray
    multipliers: jnp.ndarray
    frames: jnp.ndarray
    energy: jnp.ndarray
    max_axial_strain: jnp.ndarray
    contact_forces: jnp.ndarray | None = None  # (n_contacts,) N, with a declared contact

    @property
    def steps(self) -> jnp.ndarray:
        """Deprecated name of :attr:`iterations` (warns once)."""
        warn_once("jaxdeploy.rods.spatial.Equilibrium.steps", "Equilibrium.iterations")
        return self.iterations


def reduced_min_eig(H, J):
    """``(min_eigenvalue, mode, max|eigenvalue|)`` of ``Z^T H Z``, ``Z`` the last ``n - m``
    columns of the complete QR of ``J^T`` (``mode = Z v``, unit)."""
    m = J.shape[0]
    if m == 0:
        Z = jnp.eye(H.shape[0], dtype=H.dtype)
    else:
        Q, _ = jnp.linalg.qr(J.T, mode="complete")
        Z = Q[:, m:]
    Hr = Z.T @ H @ Z
    ev, v = jnp.linalg.eigh(0.5 * (Hr + Hr.T))
    return ev[0], Z @ v[:, 0], jnp.max(jnp.abs(ev))


def stability3(model: SpatialModel, x, lam, tol=1e-8):
    """``(stable, min_eigenvalue)``: the Hessian of the Lagrangian reduced to the tangent space of
    the constraints, ``Z^T H Z`` with ``Z`` the last ``n - m`` columns of the complete QR of
    ``(dc/dx)^T`` (assumes independent constraints). Exact symmetries give zero eigenvalues; the
    verdict is ``min_eigenvalue > -tol * max|eigenvalue|``. :func:`solve` also reports the
    eigenvector (``Equilibrium.mode``)."""
    return _dense_verdict(model, x, lam, tol)[:2]


def _dense_verdict(model, x, lam, tol=1e-8):
    """``(stable, min_eigenvalue, mode)`` of :func:`stability3`."""
    H = jax.hessian(lagrangian, argnums=1)(model, x, lam)
    J = jax.jacfwd(constraints, argnums=1)(model, x)
    lo, mode, scale = reduced_min_eig(H, J)
    return lo > -tol * scale, lo, mode


def stability3_contact(model: SpatialModel, x, lam, mu, tol=1e-8):
    """``(stable, min_eigenvalue)`` with a declared contact: the Hessian of the Lagrangian
    (contact term included) on the null space of the equalities and the *touching* contacts
    (``g > -1e-8 L_ref`` or ``mu > 1e-8``). Touching node-segment gaps are redundant (line
    contact, a shared closest point), so the null space comes from an SVD with a rank
    tolerance (``1e-8`` of the largest singular value) rather than a QR; the range directions
    are shifted far above the spectrum so that the smallest eigenvalue is the null space's."""
    return _contact_verdict(model, x, lam, mu, tol)[:2]


def _contact_verdict(model, x, lam, mu, tol=1e-8):
    """``(stable, min_eigenvalue, mode)`` of :func:`stability3_contact` (``mode`` unit, in ``x``)."""
    H = jax.hessian(lagrangian, argnums=1)(model, x, lam, mu)
    X = lambda z: nodes(model, z)  # noqa: E731
    Jc = jax.jacfwd(constraints, argnums=1)(model, x)
    Jg = jax.jacfwd(lambda z: C.contact_gaps3(model, X(z)))(x)
    L, _ = C.contact_scales(model)
    act = (C.contact_gaps3(model, X(x)) > -1e-8 * L) | (mu > 1e-8)
    J = jnp.concatenate([Jc, jnp.where(act[:, None], Jg / L, 0.0)])
    n = x.shape[0]
    _, sv, vt = jnp.linalg.svd(J, full_matrices=True)
    rank_tol = 1e-8 * jnp.maximum(jnp.max(sv, initial=0.0), 1e-300)
    null = jnp.concatenate([sv <= rank_tol, jnp.ones(max(0, n - sv.shape[0]), bool)])[:n]
    Hv = vt @ H @ vt.T
    w = null.astype(H.dtype)
    Hn = w[:, None] * Hv * w[None, :]
    scale = jnp.max(jnp.abs(Hn))
    ev, v = jnp.linalg.eigh(0.5 * (Hn + Hn.T) + (1.0 - w) * (10.0 * scale + 1.0) * jnp.eye(n, dtype=H.dtype))
    lo = ev[0]
    return lo > -tol * jnp.maximum(scale, 1e-300), lo, vt.T @ v[:, 0]


def _contact_root(model, y0, rtol, atol, max_steps, linear_solver):
    """With a declared contact: the planar solver's :class:`~jaxdeploy.rods.planar.solve.DampedNewton`
    (full Newton steps, then a line-searched restart; the complementarity's kinks make undamped
    steps overshoot), its implicit adjoint through the same linear solver (``SVD`` for scenes
    with exact symmetries)."""
    ls = None if isinstance(linear_solver, lx.LU) else linear_solver
    return optx.root_find(kkt_residual, DampedNewton(rtol, atol, linear_solver=ls), y0, args=model,
                          max_steps=max_steps, throw=False,
                          adjoint=optx.ImplicitAdjoint(linear_solver=linear_solver))


@eqx.filter_jit
def _solve(model, y0, rtol, atol, max_steps, linear_solver, stability):
    if model.contact is not None:
        return _finish(model, _contact_root(model, y0, rtol, atol, max_steps, linear_solver), rtol, atol, stability)
    sol = optx.root_find(
        kkt_residual, optx.Newton(rtol=rtol, atol=atol, linear_solver=linear_solver), y0, args=model,
        max_steps=max_steps, throw=False,
    )
    newton_ok = (sol.result == optx.RESULTS.successful) & jnp.all(jnp.isfinite(sol.value))

    # Fallback when Newton fails (an undamped step through a near-singular KKT matrix, e.g. at
    # a symmetric configuration): Levenberg-Marquardt on |r|^2 from the same guess, damped and
    # still quadratically convergent at a regular root. Runs only when needed (lax.cond).
    def fallback(_):
        lm = optx.least_squares(
            kkt_residual, optx.LevenbergMarquardt(rtol=rtol, atol=atol), y0, args=model,
            max_steps=4 * max_steps, throw=False,
        )
        return lm.value, lm.result == optx.RESULTS.successful, lm.stats["num_steps"]

    y, lm_ok, lm_steps = jax.lax.cond(newton_ok, lambda _: (sol.value, jnp.array(True), sol.stats["num_steps"] * 0),
                                      fallback, None)
    return _finish(model, sol, rtol, atol, stability, y, lm_ok, lm_steps, newton_ok)


def _finish(model, sol, rtol, atol, stability, y=None, lm_ok=None, lm_steps=0, newton_ok=None):
    """The :class:`Equilibrium` of a root find (``y``, ``lm_ok``, ``newton_ok``: the dense
    path's Levenberg-Marquardt fallback, when it ran)."""
    if y is None:
        y = sol.value
        newton_ok = (sol.result == optx.RESULTS.successful) & jnp.all(jnp.isfinite(y))
        lm_ok = jnp.asarray(False)
    x, lam, mu = _split(model, y)
    r = kkt_residual(y, model)
    res = jnp.max(jnp.abs(r)) if r.size else jnp.zeros(())
    q = frames(model, x)
    tol = 1e3 * (atol + rtol * jnp.max(jnp.abs(y)))
    result = where(lm_ok, where(res < tol, RESULTS.successful, RESULTS.residual_too_large),
                   from_optimistix(sol.result))
    result = where(newton_ok, RESULTS.successful, result)
    result = where(jnp.all(jnp.isfinite(y)) & jnp.isfinite(res), result, RESULTS.nonfinite)
    stable = lo = mode = None
    if stability:
        sg = jax.lax.stop_gradient
        if model.contact is None:
            stable, lo, mode = _dense_verdict(model, sg(x), sg(lam))
        else:
            stable, lo, mode = _contact_verdict(model, sg(x), sg(lam), sg(mu))
        stable = stable & is_successful(result)
        mode = jnp.where(jnp.isfinite(mode), mode, 0.0)
    forces = None if model.contact is None else mu * C.contact_scales(model)[1]
    return Equilibrium(y=y, x=x, multipliers=lam, nodes=nodes(model, x, q), frames=q, energy=energy(model, x),
                       result=result, residual=res, iterations=sol.stats["num_steps"] + lm_steps,
                       max_axial_strain=axial_strain(model, x), stable=stable, min_eigenvalue=lo, mode=mode,
                       contact_forces=forces)


#: Diagonal regularisation of the sparse Newton matrix (scaled units; + on the primal rows, -
#: on the multiplier rows): keeps KLU from failing hard on an exactly singular step matrix
#: (a symmetry of the scene); the residual is untouched, the adjoint solve unshifted.
_SPARSE_SHIFT = 1e-12


#: ``jacobian="auto"`` of the sparse path assembles the Newton matrix from local derivatives from
#: this many maximal-coordinate unknowns on (where the model allows), below it by coloured products.
#: Measured (benchmarks/RESULTS_gridshell.md, hemisphere gridshell): per Jacobian 15.0 against 8.7 ms
#: at 7,575 unknowns, 134 against 36 ms at 29,923; the local assembly compiles 1.5-3 s longer.
LOCAL_JACOBIAN_MIN_UNKNOWNS = 20000


def _sparse_solvers(model, jacobian="auto"):
    """Pattern, Newton and adjoint solvers. ``jacobian``: ``"coloured"``, the Newton matrix from
    coloured products of the whole residual; ``"local"``, from local derivatives
    (:mod:`jaxdeploy.rods.spatial._local`, exact too) where the model allows; ``"auto"``
    (default), local from :data:`LOCAL_JACOBIAN_MIN_UNKNOWNS` unknowns on. The adjoint always
    uses coloured products (its operator's ``args`` are not the model)."""
    pattern = S.spatial_kkt_pattern(model)
    backend = "klu" if pattern.n < KLU_MAX_UNKNOWNS else "superlu"
    npr = S.n_ext_primal(model)
    shift = np.concatenate([np.full(npr, _SPARSE_SHIFT), np.full(pattern.n - npr, -_SPARSE_SHIFT)])
    local = jacobian == "local" or (jacobian == "auto" and pattern.n >= LOCAL_JACOBIAN_MIN_UNKNOWNS)
    values = local_kkt_values if (local and local_supports(model)) else None
    return (pattern, SparseKLU(pattern, jnp.asarray(shift), backend, values=values),
            SparseKLU(pattern, None, backend))


def sparse_stability3(model: SpatialModel, y, tol=1e-8):
    """``(stable, min_eigenvalue)`` at the maximal-coordinate state ``y`` (closure multipliers
    included: they carry the rods' internal forces): ``Z^T (H + tol I) Z`` positive definite on
    the constraints' tangent space (``H`` the Hessian of the Lagrangian scaled by ``max B / l``),
    from the inertia of the regularised KKT matrix, and the smallest eigenvalue of ``Z^T H Z`` by
    shift-invert Lanczos (:func:`jaxdeploy.rods.core.sparse.inertia_min_eig`; never NaN: ``-inf`` for
    a non-finite Hessian). Host-side sparse factorisations; no gradient flows. :func:`solve` also
    reports the Lanczos eigenvector, mapped onto the reduced unknowns (``Equilibrium.mode``)."""
    return _sparse_verdict(model, y, tol)[:2]


def _sparse_verdict(model, y, tol=1e-8):
    """``(stable, min_eigenvalue, mode)`` of :func:`sparse_stability3`; ``mode`` is the Lanczos
    eigenvector's rod-start and Cayley-vector components (the reduced unknowns' layout), unit."""
    y = jax.lax.stop_gradient(y)
    model = jax.lax.stop_gradient(model)
    pattern = S.spatial_kkt_pattern(model)
    op = lx.linearise(lx.JacobianLinearOperator(lambda z, a: S.ext_residual(z, a), y, model))
    vals = sparse_jacobian_values(op.mv, op.transpose().mv, pattern, y.dtype)
    npr = S.n_ext_primal(model)
    active = jnp.arange(pattern.n) >= npr
    if model.contact is not None:  # touching contacts count as constraints, the others not
        X, mu_c = S.from_extended(model, y)[2], S.contact_multipliers(model, y)
        L, _ = C.contact_scales(model)
        touching = (C.contact_gaps3(model, X) > -1e-8 * L) | (mu_c > 1e-8)
        active = active & jnp.concatenate([jnp.ones(pattern.n - model.n_contacts, bool), touching])
    verdict, lo, vec = inertia_min_eig(pattern, vals, npr, active, tol)
    mode = S.from_extended(model, jnp.concatenate([vec, jnp.zeros(pattern.n - npr, vec.dtype)]))[0]
    norm = jnp.linalg.norm(mode)
    return verdict == 1, lo, mode / jnp.where(norm > 0, norm, 1.0)


@eqx.filter_jit
def _solve_sparse(model, y0, rtol, atol, max_steps, stability, jacobian="auto"):
    pattern, newton_ls, adjoint_ls = _sparse_solvers(model, jacobian)
    sol = optx.root_find(S.ext_residual, DampedNewton(rtol, atol, linear_solver=newton_ls), y0, args=model,
                         max_steps=max_steps, throw=False, adjoint=optx.ImplicitAdjoint(linear_solver=adjoint_ls))
    y = sol.value
    r = jax.lax.stop_gradient(sol.state.f)  # the residual at y, kept by DampedNewton (no second copy traced)
    res = jnp.max(jnp.abs(r))
    result = where(res <= 1e3 * atol, from_optimistix(sol.result), RESULTS.residual_too_large)
    result = where(sol.result == optx.RESULTS.successful, result, from_optimistix(sol.result))
    result = where(jnp.all(jnp.isfinite(y)) & jnp.isfinite(res), result, RESULTS.nonfinite)
    x, lam, X, phi = S.from_extended(model, y)
    mu_c = S.contact_multipliers(model, y)
    q = frames(model, x)
    stable = lo = mode = None
    if stability:
        sg = jax.lax.stop_gradient
        if model.n_x <= DENSE_STABILITY_MAX and model.contact is not None:
            stable, lo, mode = _contact_verdict(model, sg(x), sg(lam), sg(mu_c))
        elif model.n_x <= DENSE_STABILITY_MAX:
            stable, lo, mode = _dense_verdict(model, sg(x), sg(lam))
        else:
            stable, lo, mode = _sparse_verdict(model, y)
        stable = stable & is_successful(result)
        mode = jnp.where(jnp.isfinite(mode), mode, 0.0)
    forces = None if model.contact is None else mu_c * C.contact_scales(model)[1]
    return Equilibrium(y=jnp.concatenate([x, lam, mu_c]), x=x, multipliers=lam, nodes=X, frames=q,
                       energy=energy_of(model, X, phi, q, S.ext_strains(model, y)), result=result, residual=res,
                       iterations=sol.stats["num_steps"], max_axial_strain=edge_strain(model, X), stable=stable,
                       min_eigenvalue=lo, mode=mode, contact_forces=forces)


_LINEAR_SOLVERS = ("auto", "dense", "sparse")


def solve(model: SpatialModel, guess=None, *, rtol=1e-10, atol=1e-10, max_steps=100,
          linear_solver="auto", stability=False, throw: bool = False) -> Equilibrium:
    """Equilibrium of ``model`` from ``guess`` (an :class:`Equilibrium`; its flat ``y``; the
    unknowns ``x``; or a tuple ``(x, multipliers)`` or ``(x, multipliers, contact multipliers)``;
    default: the layout). ``linear_solver``: ``"auto"`` (default),
    ``"dense"``, ``"sparse"`` (module docstring), or a lineax solver for the dense KKT step
    (``SVD`` for scenes with exact symmetries). ``stability``: compute the verdict, the smallest
    eigenvalue and its mode (off by default: the dense path's cost is an ``O(n^3)``
    eigendecomposition). ``throw``: raise (``eqx.error_if``, also under ``jit``) instead of
    returning an unconverged result. Jitted (compiled once per topology and path);
    differentiable in every leaf of ``model`` through the implicit function theorem. Without
    ``throw`` it never raises for non-convergence: read ``result`` / ``converged``."""
    if not isinstance(model, SpatialModel):
        raise ValueError(f"model must be a SpatialModel (see jaxdeploy.rods.assemble), got {type(model).__name__}")
    if not isinstance(throw, bool):
        raise ValueError(f"throw must be a bool, got {throw!r}")
    if guess is None:
        guess = initial_guess(model)
    if isinstance(guess, Equilibrium):
        mu = None if guess.contact_forces is None or model.contact is None else \
            guess.contact_forces / C.contact_scales(model)[1]
        guess = (guess.x, guess.multipliers) if mu is None else (guess.x, guess.multipliers, mu)
    n_y = model.n_x + model.n_constraints + model.n_contacts
    if not isinstance(guess, tuple) and n_y != model.n_x and getattr(guess, "shape", None) == (n_y,):
        g = jnp.asarray(guess)  # a flat state y = (x, multipliers, contact multipliers)
        guess = (g[:model.n_x], g[model.n_x:model.n_x + model.n_constraints], g[model.n_x + model.n_constraints:])
    if not isinstance(guess, tuple):
        guess = (guess,)
    if not 1 <= len(guess) <= 3:
        raise ValueError(f"guess must be x, (x, multipliers) or (x, multipliers, contact multipliers), "
                         f"got a tuple of {len(guess)}")
    x0 = jnp.asarray(guess[0])
    lam0 = jnp.asarray(guess[1]) if len(guess) > 1 else jnp.zeros(model.n_constraints, x0.dtype)
    mu0 = jnp.asarray(guess[2]) if len(guess) > 2 else jnp.zeros(model.n_contacts, x0.dtype)
    if x0.shape != (model.n_x,) or lam0.shape != (model.n_constraints,) or mu0.shape != (model.n_contacts,):
        raise ValueError(f"guess must hold x of shape ({model.n_x},), multipliers of shape "
                         f"({model.n_constraints},) and contact multipliers of shape ({model.n_contacts},), "
                         f"got {x0.shape}, {lam0.shape} and {mu0.shape}")
    f64 = jnp.dtype(x0.dtype) == jnp.float64
    if isinstance(linear_solver, str):
        if linear_solver not in _LINEAR_SOLVERS:
            raise ValueError(f"linear_solver must be one of {_LINEAR_SOLVERS} or a lineax solver, got {linear_solver!r}")
        if linear_solver == "sparse" and not f64:
            raise ValueError(f"linear_solver='sparse' needs float64 (KLU is double precision), got dtype {x0.dtype}")
        if linear_solver == "auto":
            big = model.n_x + model.n_constraints + model.n_contacts >= AUTO_SPARSE_MIN_UNKNOWNS
            linear_solver = "sparse" if (f64 and big) else "dense"
    if linear_solver == "sparse":
        y0 = S.to_extended(model, x0, lam0, nodes(model, x0), mu0)
        eq = _solve_sparse(model, y0, rtol, atol, max_steps, stability)
    else:
        if linear_solver == "dense":
            linear_solver = lx.LU()
        eq = _solve(model, jnp.concatenate([x0, lam0, mu0]), rtol, atol, max_steps, linear_solver, stability)
    return raise_if_failed(eq, eq.result, throw, "jaxdeploy.rods.solve (spatial)")


#: Deprecated alias of :func:`solve` (warns once).
solve3 = alias(solve, "jaxdeploy.rods.spatial.solve3", "jaxdeploy.rods.spatial.solve")


def __getattr__(name):
    if name == "Equilibrium3":
        warn_once("jaxdeploy.rods.spatial.Equilibrium3", "jaxdeploy.rods.spatial.Equilibrium")
        return Equilibrium
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
