"""Static equilibria of assembled rod models: Newton, continuation, stability, implicit gradients.

Equilibrium is the KKT system of the dimensionless potential energy ``E(q)`` under the
holonomic constraints ``c(q) = 0`` and the tension-only ties ``g(q) <= 0``:

    grad_q E + A^T lam + G^T mu = 0,   c(q) = 0,   FB(mu, -g) = 0,

with ``FB(a, b) = a + b - sqrt(a^2 + b^2 + eps^2)`` the (smoothed) Fischer-Burmeister
function, zero iff ``a >= 0, b >= 0, a b = 0`` (up to ``eps^2``).

Solve in two phases, both through optimistix, inside one ``jit``:

1. *globalised Newton*, on gradient-stopped parameters: plain ``optimistix.Newton`` from
   the guess (fast when the guess is good, e.g. warm starts); if it fails or leaves a
   non-finite state, Newton with a backtracking Armijo line search on ``||r||^2 / 2``
   (``optimistix.AbstractGaussNewton`` with ``NewtonDescent`` and ``BacktrackingArmijo``;
   for a square Jacobian the Gauss-Newton step is the Newton step) restarts from the guess
   (a ``lax.cond``: under ``vmap`` both branches run);
2. *polish*: ``optimistix.root_find`` with ``optimistix.Newton`` from phase 1's answer
   (usually one step) with ``ImplicitAdjoint``. Gradients of anything computed from the
   equilibrium therefore cost one extra (transposed) linear solve with the KKT Jacobian.

Stability: the smallest eigenvalue of the Hessian of the Lagrangian projected on the null
space of the active constraint Jacobian (equalities and taut ties), in units of
``B_ref / L_ref`` per (dimensionless coordinate)^2. ``stable`` is ``min_eigenvalue > -stability_tol``.

Branch choice at bifurcations (documented behaviour): Newton follows the branch it starts
on. To pick a buckled branch, either declare an imperfection in the scene (a small natural
curvature or transverse load), or start from an initial mode: :func:`perturb` adds the
critical eigenmode of an (unstable or critical) equilibrium to its state, with the sign of
``amplitude`` choosing the side. :func:`continuation` then follows the branch, each step
warm-started from the previous converged state.
"""

from __future__ import annotations

from collections.abc import Callable

import equinox as eqx
import jax
import jax.numpy as jnp
import lineax as lx
import numpy as np
import optimistix as optx

from . import rods as R

__all__ = ["Equilibrium", "solve", "continuation", "stack_models", "perturb", "kkt_residual", "stability"]

_FB_EPS = 1e-7


class _DampedNewton(optx.AbstractGaussNewton):
    """Newton on a square residual with a backtracking Armijo line search on ``||r||^2/2``."""

    rtol: float
    atol: float
    norm: Callable
    descent: optx.NewtonDescent
    search: optx.BacktrackingArmijo
    verbose: Callable

    def __init__(self, rtol, atol):
        self.rtol = rtol
        self.atol = atol
        self.norm = optx.max_norm
        self.descent = optx.NewtonDescent(linear_solver=lx.LU())
        self.search = optx.BacktrackingArmijo(decrease_factor=0.5, slope=0.1)
        self.verbose = optx.GaussNewton(rtol, atol).verbose


def kkt_residual(y, model: R.Model):
    """KKT residual (dimensionless) of the flat solver vector ``y``; a module-level function
    so that optimistix and jit see the same object on every call."""
    q, lam, mu = R.split_state(model, y)
    gq = jax.grad(R.lagrangian)(q, lam, mu, model)
    parts = [gq]
    if model.n_eq:
        parts.append(R.constraints(model, q))
    if model.ties:
        g = R.tie_gaps(model, q)
        parts.append(mu - g - jnp.sqrt(mu**2 + g**2 + _FB_EPS**2))
    return jnp.concatenate(parts)


class Equilibrium(eqx.Module):
    """An equilibrium (or the last iterate of a failed solve: check ``converged``).

    ``y``: flat dimensionless solver vector (warm start for the next solve); ``nodes``: node
    positions (m), shape (n_elements, n_segments + 1, 2); ``converged``; ``result``: the
    optimistix result of the final Newton phase; ``iterations``: Newton steps of both
    phases; ``residual_norm``: max-norm of the dimensionless KKT residual; ``stable``;
    ``min_eigenvalue`` (dimensionless, see module doc); ``mode``: its eigenvector in primal
    coordinates (zero if stability was not computed).
    """

    y: jnp.ndarray
    nodes: jnp.ndarray
    converged: jnp.ndarray
    result: optx.RESULTS
    iterations: jnp.ndarray
    residual_norm: jnp.ndarray
    stable: jnp.ndarray
    min_eigenvalue: jnp.ndarray
    mode: jnp.ndarray


def _host_reduced_min_eig(H, A):
    """NumPy (LAPACK) reduced-Hessian eigenpair: null space of ``A`` by SVD, then ``eigh``."""
    H = np.asarray(H)
    A = np.asarray(A)
    n = H.shape[0]
    if A.shape[0]:
        _, s, vt = np.linalg.svd(A, full_matrices=True)
        tol = np.finfo(H.dtype).eps ** 0.5 * max(float(s.max(initial=0.0)), 1.0)
        rank = int(np.sum(s > tol))
        Z = vt[rank:].T
    else:
        Z = np.eye(n, dtype=H.dtype)
    if Z.shape[1] == 0:
        return np.asarray(np.inf, H.dtype), np.zeros(n, H.dtype)
    M = Z.T @ H @ Z
    M = (M + M.T) / 2
    if not np.all(np.isfinite(M)):
        return np.asarray(-np.inf, H.dtype), np.zeros(n, H.dtype)
    w, v = np.linalg.eigh(M)
    return np.asarray(w[0], H.dtype), (Z @ v[:, 0]).astype(H.dtype)


def stability(model: R.Model, y):
    """``(min_eigenvalue, mode)`` of the reduced Hessian at ``y`` (no gradient flows).

    The Hessian of the Lagrangian and the active constraint Jacobian are built in JAX; the
    projection and the symmetric eigenproblem run in NumPy/LAPACK through
    ``jax.pure_callback`` (a pure function, vmap-safe). Why: with jax 0.10.2 on CPU,
    ``jnp.linalg.eigh``/``svd`` of a 103 x 103 matrix take 25-65 ms here against ~1.6 ms in
    LAPACK, and the verdict is never differentiated.
    """
    y = jax.lax.stop_gradient(y)
    model = jax.lax.stop_gradient(model)
    q, lam, mu = R.split_state(model, y)
    H = jax.hessian(R.lagrangian)(q, lam, mu, model)
    n = H.shape[0]
    rows = [jnp.zeros((0, n), H.dtype)]
    if model.n_eq:
        rows.append(jax.jacfwd(R.constraints, argnums=1)(model, q))
    if model.ties:
        g = R.tie_gaps(model, q)
        active = (g > -1e-8) | (mu > 1e-8)
        rows.append(jax.jacfwd(R.tie_gaps, argnums=1)(model, q) * active[:, None])
    A = jnp.concatenate(rows)
    out = (jax.ShapeDtypeStruct((), H.dtype), jax.ShapeDtypeStruct((n,), H.dtype))
    return jax.pure_callback(_host_reduced_min_eig, out, H, A, vmap_method="sequential")


def _tolerances(dtype, rtol, atol):
    f64 = jnp.dtype(dtype) == jnp.float64
    rtol = (1e-10 if f64 else 1e-5) if rtol is None else rtol
    atol = (1e-10 if f64 else 1e-5) if atol is None else atol
    return rtol, atol, (1e-8 if f64 else 1e-3)


#: Number of times the solve has been traced (compiled); read by tests, never by the solver.
TRACE_COUNT = {"solve": 0}


def _solve_impl(model, y0, rtol, atol, max_steps, with_stability, stability_tol):
    TRACE_COUNT["solve"] += 1  # trace-time only: counts compilations, not calls
    dtype = y0.dtype
    rtol, atol, conv_tol = _tolerances(dtype, rtol, atol)
    y0 = jax.lax.stop_gradient(y0)
    frozen = jax.lax.stop_gradient(model)
    # phase 1: plain Newton from the guess; on failure, Newton with an Armijo line search
    newton = optx.Newton(rtol, atol, linear_solver=lx.LU())
    sol_a = optx.root_find(kkt_residual, newton, y0, args=frozen, max_steps=max_steps, throw=False)
    ok_a = (sol_a.result == optx.RESULTS.successful) & jnp.all(jnp.isfinite(sol_a.value))

    def damped(_):
        sol_b = optx.root_find(kkt_residual, _DampedNewton(rtol, atol), y0, args=frozen,
                               max_steps=max_steps, throw=False)
        ok_b = jnp.all(jnp.isfinite(sol_b.value))
        return jnp.where(ok_b, sol_b.value, y0), jnp.asarray(sol_b.stats["num_steps"], jnp.int32)

    y1, steps_b = jax.lax.cond(ok_a, lambda _: (sol_a.value, jnp.zeros((), jnp.int32)), damped, None)
    # phase 2: polish with Newton under the implicit adjoint (gradients: one transposed solve)
    sol2 = optx.root_find(kkt_residual, newton, jax.lax.stop_gradient(y1), args=model, max_steps=8,
                          throw=False, adjoint=optx.ImplicitAdjoint(linear_solver=lx.LU()))
    y = sol2.value
    r = jax.lax.stop_gradient(kkt_residual(y, model))
    rnorm = jnp.max(jnp.abs(r)) if r.size else jnp.zeros((), dtype)
    L_ref, B_ref = R.scales(model)
    ok_B = jnp.all(model.scene.stiffness() > 0)
    converged = (sol2.result == optx.RESULTS.successful) & (rnorm <= conv_tol) & jnp.all(jnp.isfinite(y)) & ok_B
    q = R.split_state(model, y)[0]
    nodes = R.node_positions(model, q)
    if with_stability:
        lmin, mode = stability(model, y)
        mode = jnp.where(jnp.isfinite(mode), mode, 0.0)
    else:
        lmin, mode = jnp.asarray(jnp.nan, dtype), jnp.zeros((model.n_q,), dtype)
    stable = converged & (lmin > -stability_tol) if with_stability else jnp.asarray(False)
    iters = sol_a.stats["num_steps"] + steps_b + sol2.stats["num_steps"]
    return Equilibrium(y, nodes, converged, sol2.result, iters, rnorm, stable, lmin, mode)


_solve_jit = eqx.filter_jit(_solve_impl)


def _strong(tree):
    """Drop weak types from float leaves (``jnp.asarray(3.0)`` is weakly typed and would
    otherwise key a new compilation when swapped into a model with ``eqx.tree_at``)."""
    return jax.tree_util.tree_map(lambda x: x.astype(x.dtype) if eqx.is_inexact_array(x) else x, tree)


def _prepare_guess(model, guess):
    if guess is None:
        return R.initial_guess(model)
    if isinstance(guess, Equilibrium):
        guess = guess.y
    g = jnp.asarray(guess)
    if g.shape != (model.n_y,):
        raise ValueError(f"guess must be an Equilibrium or a flat vector of shape ({model.n_y},), got shape {g.shape}")
    return g


def solve(model: R.Model, guess=None, *, rtol=None, atol=None, max_steps: int = 100,
          stability: bool = True, stability_tol: float = 1e-9, throw: bool = False) -> Equilibrium:
    """Static equilibrium of ``model`` (jitted; compiled once per topology and options).

    ``guess``: ``None`` (the scene layout), a previous :class:`Equilibrium` (warm start), or
    a flat vector. ``rtol``/``atol``: Newton tolerances on the dimensionless state and
    residual (default 1e-10 in float64, 1e-5 in float32). ``max_steps``: globalised Newton
    steps. ``stability``: compute the reduced-Hessian verdict (an extra ``O(n^3)`` SVD and
    eigendecomposition; switch off for speed inside optimisation loops). ``throw``: raise
    (``eqx.error_if``) instead of returning ``converged = False``.

    Differentiable (implicit function theorem) in every leaf of ``model.scene``.
    """
    if not isinstance(model, R.Model):
        raise ValueError(f"model must be a Model (see jaxdeploy.rods.assemble), got {type(model).__name__}")
    if not isinstance(max_steps, int) or max_steps < 1:
        raise ValueError(f"max_steps must be an integer >= 1, got {max_steps!r}")
    model = _strong(model)
    y0 = _strong(_prepare_guess(model, guess))
    eq = _solve_jit(model, y0, rtol, atol, max_steps, bool(stability), float(stability_tol))
    if throw:
        eq = eqx.error_if(eq, ~eq.converged, "jaxdeploy.solve: Newton did not converge")
    return eq


def stack_models(models) -> R.Model:
    """Stack models of one topology along a new leading axis (for :func:`continuation`)."""
    models = list(models)
    if not models:
        raise ValueError("models must hold at least one model, got 0")
    dyn0, st0 = eqx.partition(models[0], eqx.is_array)
    dyns = []
    for i, m in enumerate(models):
        d, s = eqx.partition(m, eqx.is_array)
        if jax.tree_util.tree_structure(d) != jax.tree_util.tree_structure(dyn0) or not eqx.tree_equal(s, st0):
            raise ValueError(f"models[{i}] has a different topology from models[0]")
        dyns.append(d)
    return eqx.combine(jax.tree_util.tree_map(lambda *x: jnp.stack(x), *dyns), st0)


def _continuation_impl(models, y0, rtol, atol, max_steps, with_stability, stability_tol):
    dyn, static = eqx.partition(models, eqx.is_array)

    def step(y, d):
        m = eqx.combine(d, static)
        eq = _solve_impl(m, y, rtol, atol, max_steps, with_stability, stability_tol)
        return jnp.where(eq.converged, eq.y, y), eq

    _, eqs = jax.lax.scan(step, y0, dyn)
    return eqs


_continuation_jit = eqx.filter_jit(_continuation_impl)


def continuation(models: R.Model, guess=None, *, rtol=None, atol=None, max_steps: int = 100,
                 stability: bool = True, stability_tol: float = 1e-9) -> Equilibrium:
    """Follow a branch through stacked models (leading axis = steps), as one ``lax.scan``.

    Each step is warm-started from the previous converged state (a failed step keeps the
    last good one as the next guess). ``guess`` seeds the first step (default: the layout of
    the first model). Returns an :class:`Equilibrium` whose leaves have the leading axis.
    Build ``models`` with :func:`stack_models` (e.g. scenes at increasing load or pressure).
    """
    dyn, static = eqx.partition(models, eqx.is_array)
    first = eqx.combine(jax.tree_util.tree_map(lambda x: x[0], dyn), static)
    y0 = _strong(_prepare_guess(first, guess))
    return _continuation_jit(_strong(models), y0, rtol, atol, max_steps, bool(stability), float(stability_tol))


def perturb(model: R.Model, eq: Equilibrium, amplitude: float):
    """Initial guess ``eq.y`` plus ``amplitude`` times its critical mode (angles scaled so that
    the largest angle change is ``|amplitude|`` rad); the sign picks the branch."""
    mode = eq.mode
    th = mode[: model.n_elements * model.n]
    scale = jnp.max(jnp.abs(th))
    # deterministic sign: the first angle entry above half the largest one is positive
    first = th[jnp.argmax(jnp.abs(th) > 0.5 * scale)]
    mode = mode * jnp.where(first < 0, -1.0, 1.0) / jnp.where(scale > 0, scale, 1.0)
    pad = jnp.zeros((model.n_y - model.n_q,), mode.dtype)
    return eq.y + amplitude * jnp.concatenate([mode, pad])
