"""Static equilibria of assembled rod models: Newton, continuation, stability, implicit gradients.

Equilibrium is the KKT system of the dimensionless potential energy ``E(q)`` under the
holonomic constraints ``c(q) = 0`` and the tension-only ties ``g(q) <= 0``:

    grad_q E + A^T lam + G^T mu = 0,   c(q) = 0,   FB(mu, -g) = 0,

with ``FB(a, b) = a + b - sqrt(a^2 + b^2 + eps^2)`` the (smoothed) Fischer-Burmeister
function, zero iff ``a >= 0, b >= 0, a b = 0`` (up to ``eps^2``). Declared contact adds
gaps of the same kind (``docs/theory/contact.md``), with a small compliance
``FB(mu, c_contact mu - g)``: a contact candidate lets ``g <= c_contact mu`` (a penetration
of ``CONTACT_COMPLIANCE`` times the dimensionless force, ~1e-10 ``L_ref``), which keeps the
Newton matrix regular where several candidates touch at one point or along a line
(redundant active gaps, as node-segment contacts always are in line contact).

Solve: one ``optimistix.root_find`` inside one ``jit``, with :class:`DampedNewton` (Newton
steps on the KKT residual, globalised by a backtracking Armijo line search on
``||r||^2 / 2``; a full step whenever it is accepted, so quadratic convergence near the
solution) and ``optimistix.ImplicitAdjoint``: gradients of anything computed from the
equilibrium cost one extra (transposed) LU solve with the KKT Jacobian. Continuation
(:func:`continuation`) is the second globalisation, for loads far beyond a cold start's reach.

Linear algebra (``linear_solver=``): ``"dense"`` forms the KKT Jacobian by ``jacfwd`` and
factors it by a dense LU (``O(n^3)``); ``"sparse"`` assembles it from its stencil
(:mod:`jaxdeploy.rods.core.kkt_pattern`) by a few coloured JVPs/VJPs and factors it with KLU
inside ``jit`` (SuperLU on the host for large models), both through the lineax solver
:class:`jaxdeploy.rods.core.sparse.SparseKLU`, which also serves the implicit adjoint (its
transposed solve); ``"auto"`` (default) picks sparse from ``AUTO_SPARSE_MIN_UNKNOWNS``
unknowns in float64. Measured costs: benchmarks/RESULTS_rods.md.

Dispatch: :func:`solve` calls one ``jax.jit`` per topology and options with the model's
array leaves only (see ``_dispatch``), so a warm call costs one ``tree_flatten`` plus the
compiled work; inside a user's ``jit`` it is inlined. Inside the trace the scene's
parameters are stacked once (:func:`jaxdeploy.rods.planar.discrete.with_arrays`); a concrete model
with more than ``PACK_MIN_LEAVES`` array leaves (a network) is stacked by NumPy on the host
instead and enters the compiled solve as those few arrays (compile time independent of the
element count).

Stability: the smallest eigenvalue of the Hessian of the Lagrangian projected on the null
space of the active constraint Jacobian (equalities and taut ties), in units of
``B_ref / L_ref`` per (dimensionless coordinate)^2. ``stable`` is ``min_eigenvalue > -stability_tol``.

Precision: float64 is the reference (tolerances 1e-10 on the dimensionless residual and
step, ``converged`` requires ``max|r| <= 1e-8``). In float32 the defaults become 1e-5
(``converged``: ``max|r| <= 1e-3``) and positions are good to ~1e-5 relative (tested on
the pinned elastica: amplitude within 1e-5 of float64 at 16 segments).

Branch choice at bifurcations (documented behaviour): Newton follows the branch it starts
on. To pick a buckled branch, either declare an imperfection in the scene (a small natural
curvature or transverse load), or start from an initial mode: :func:`perturb` adds the
critical eigenmode of an (unstable or critical) equilibrium to its state, with the sign of
``amplitude`` choosing the side. :func:`continuation` then follows the branch, each step
warm-started from the previous converged state.
"""

from __future__ import annotations

import functools

import equinox as eqx
import jax
import jax.numpy as jnp
import lineax as lx
import numpy as np
import optimistix as optx

from jaxdeploy import _validate as V
from jaxdeploy._deprecate import warn_once
from jaxdeploy.results import RESULTS, from_optimistix, is_successful, raise_if_failed, where
from jaxdeploy.rods.planar import discrete as R
from jaxdeploy.rods.planar import stability as _stab
from jaxdeploy.rods.core.equilibrium import Equilibrium as BaseEquilibrium
from jaxdeploy.rods.core.kkt_pattern import kkt_pattern
from jaxdeploy.rods.core.newton import CONTACT_COMPLIANCE, DampedNewton  # noqa: F401  (re-exported)
from jaxdeploy.rods.core.sparse import SparseKLU
from jaxdeploy.rods.planar.kkt import kkt_residual
# re-exported: the stability verdict lives in jaxdeploy.rods.planar.stability
from jaxdeploy.rods.planar.stability import DENSE_STABILITY_MAX, sparse_min_eig, sparse_stability, stability  # noqa: F401

__all__ = ["CONTACT_COMPLIANCE", "Equilibrium", "DampedNewton", "scale_loads", "solve", "continuation", "stack_models",
           "perturb", "kkt_residual", "stability", "sparse_stability", "sparse_min_eig", "check_options",
           "DENSE_STABILITY_MAX", "KLU_MAX_UNKNOWNS", "AUTO_SPARSE_MIN_UNKNOWNS", "PACK_MIN_LEAVES", "ADJOINTS"]



class Equilibrium(BaseEquilibrium):
    """A planar equilibrium (or the last iterate of a failed solve: check ``converged``); the
    fields of :class:`jaxdeploy.rods.core.equilibrium.Equilibrium`.

    ``y``: flat dimensionless solver vector ``(q, lam, mu)`` (warm start for the next solve);
    ``nodes``: node positions (m), shape (n_elements, n_segments + 1, 2); ``result``: a
    :class:`jaxdeploy.results.RESULTS` member (``successful``; or ``nonfinite``,
    ``nonpositive_stiffness``, the Newton phase's own failure such as ``max_steps_reached`` or
    ``singular``, or ``residual_too_large`` when it stopped above the convergence tolerance);
    ``converged`` is derived from it; ``iterations``: Newton steps of both
    phases; ``residual``: max-norm of the dimensionless KKT residual; ``stable``;
    ``min_eigenvalue`` (dimensionless, see module doc); ``mode``: its eigenvector in primal
    coordinates. With ``solve(..., stability=False)`` nothing was computed: ``min_eigenvalue``
    and ``mode`` are ``None`` (empty PyTree nodes, so the result still jits, vmaps and scans)
    and ``stable`` is ``False``; :attr:`stability_computed` tells the two cases apart. On the sparse path above
    ``DENSE_STABILITY_MAX`` primal unknowns the verdict comes from the factorisation's inertia
    and ``min_eigenvalue``, ``mode`` from shift-invert Lanczos (:func:`sparse_min_eig`).
    """

    @property
    def residual_norm(self) -> jnp.ndarray:
        """Deprecated name of :attr:`residual` (warns once)."""
        warn_once("Equilibrium.residual_norm", "Equilibrium.residual")
        return self.residual


def _tolerances(dtype, rtol, atol):
    f64 = jnp.dtype(dtype) == jnp.float64
    rtol = (1e-10 if f64 else 1e-5) if rtol is None else rtol
    atol = (1e-10 if f64 else 1e-5) if atol is None else atol
    return rtol, atol, (1e-8 if f64 else 1e-3)




def scale_loads(model: R.Model, factor) -> R.Model:
    """The model with every declared load (point forces, torques, weights) times ``factor``."""
    if model.arrays is not None:  # packed: scale the arrays (the scene's leaves may be placeholders)
        a = {k: (factor * v if k in ("force", "torque", "weight") else v) for k, v in model.arrays.items()}
        return eqx.tree_at(lambda m: m.arrays, model, a)
    sc = model.scene
    nl, nt = len(sc.loads), len(sc.torques)
    heavy = [i for i, e in enumerate(sc.elements) if e.weight is not None]
    if not (nl or nt or heavy):
        return model
    nodes = lambda sc: ([sc.loads[i].force for i in range(nl)] + [sc.torques[i].torque for i in range(nt)]  # noqa: E731
                        + [sc.elements[i].weight for i in heavy])
    return model.with_scene(eqx.tree_at(nodes, sc, replace_fn=lambda x: factor * x))


#: Diagonal regularisation of the sparse Newton matrix (dimensionless; + on the primal rows,
#: - on the multiplier rows): keeps KLU from failing hard on an exactly singular step matrix.
#: The residual is untouched, so the converged state is exact; the adjoint solve is unshifted.
_SPARSE_SHIFT = 1e-12


#: Sparse factorisation backend: KLU (klujax, inside jit) below this many unknowns, SciPy's
#: SuperLU (COLAMD, through ``pure_callback``) from it on. Why (measured, pinned elastica):
#: KLU's AMD ordering plus threshold pivoting meets the near-singular angle block of a rod
#: (its rigid-rotation mode is held only by the dense end-constraint row) and pivots onto the
#: dense rows, with fill that grows superlinearly: 0.05 ms at 405 unknowns, 7 ms at 1,605 and
#: 220 ms at 6,405, against SuperLU/COLAMD's 2.9 ms at 1,605 and 85 ms at 1e5 (fill 1.4).
KLU_MAX_UNKNOWNS = 1000


def _linear_solvers(model, kind, dtype):
    """``(newton_solver, adjoint_solver)`` for ``kind`` in ``("dense", "sparse")``."""
    if kind == "dense":
        return None, lx.LU()
    pattern = kkt_pattern(model)
    backend = "klu" if model.n_y < KLU_MAX_UNKNOWNS else "superlu"
    shift = np.concatenate([np.full(model.n_q, _SPARSE_SHIFT), np.full(model.n_y - model.n_q, -_SPARSE_SHIFT)])
    return SparseKLU(pattern, jnp.asarray(shift, dtype), backend), SparseKLU(pattern, None, backend)


def _solve_impl(model, y0, rtol, atol, max_steps, with_stability, stability_tol, load_steps=1, linear_solver="dense"):
    dtype = y0.dtype
    rtol, atol, conv_tol = _tolerances(dtype, rtol, atol)
    model = R.with_arrays(model)  # stack the scene's parameters once for every trace below
    newton_ls, adjoint_ls = _linear_solvers(model, linear_solver, dtype)
    y0 = jax.lax.stop_gradient(y0)
    if load_steps > 1:  # load continuation from the guess (no gradient flows through it)
        frozen = jax.lax.stop_gradient(model)

        def ramp(y, s):
            sol = optx.root_find(kkt_residual, DampedNewton(rtol, atol, linear_solver=newton_ls), y,
                                 args=scale_loads(frozen, s),
                                 max_steps=max_steps, throw=False)
            ok = (sol.result == optx.RESULTS.successful) & jnp.all(jnp.isfinite(sol.value))
            return jnp.where(ok, sol.value, y), None

        factors = (jnp.arange(1, load_steps, dtype=dtype) / load_steps)
        y0, _ = jax.lax.scan(ramp, y0, factors)
    sol = optx.root_find(kkt_residual, DampedNewton(rtol, atol, linear_solver=newton_ls), y0, args=model,
                         max_steps=max_steps, throw=False, adjoint=optx.ImplicitAdjoint(linear_solver=adjoint_ls))
    y = sol.value
    # the residual at y is DampedNewton's last one (its state.f), not a second evaluation:
    # 13 fewer XLA thunks per call, no measurable time (benchmarks/PROFILE_rods.md, section 5)
    r = jax.lax.stop_gradient(sol.state.f)
    rnorm = jnp.max(jnp.abs(r)) if r.size else jnp.zeros((), dtype)
    L_ref, B_ref = R.scales(model)
    ok_B = jnp.all(model.arrays["B"] > 0)
    result = where(rnorm <= conv_tol, from_optimistix(sol.result), RESULTS.residual_too_large)
    result = where(sol.result == optx.RESULTS.successful, result, from_optimistix(sol.result))
    result = where(ok_B, result, RESULTS.nonpositive_stiffness)
    result = where(jnp.all(jnp.isfinite(y)), result, RESULTS.nonfinite)
    converged = is_successful(result)
    q = R.split_state(model, y)[0]
    nodes = R.node_positions(model, q)
    if with_stability:
        stable, lmin, mode = _stab.verdict(model, y, converged, stability_tol, linear_solver)
    else:  # not computed: no value at all (None), rather than a NaN that reads like a result
        lmin, mode = None, None
        stable = jnp.asarray(False)
    iters = sol.stats["num_steps"]
    return Equilibrium(y=y, nodes=nodes, result=result, iterations=iters, residual=rnorm, stable=stable,
                       min_eigenvalue=lmin, mode=mode)


_DISPATCH: dict = {}

#: Concrete models with more array leaves than this (networks: a few scalars per element) are
#: packed on the host (:func:`_host_arrays`) before the compiled solve. Why (measured, 32 x 32
#: lattice, 2,080 elements, ~8,000 scalar leaves): stacking the leaves inside XLA made a
#: single residual take 26 s to compile (a 2,080-operand concatenate per parameter and a
#: reduction split per operand), the whole solve ~100 s; packed, the compiled graph is the
#: same size for every N.
PACK_MIN_LEAVES = 256


def _host_arrays(treedef, leaves):
    """The :func:`~jaxdeploy.rods.planar.discrete.with_arrays` arrays of the model with these
    flattened ``leaves``, stacked by NumPy on the host (a concrete model only: nothing to
    differentiate). One unflatten: equinox tree maps cost ~20 us per element each."""
    host = jax.tree_util.tree_unflatten(treedef, [np.asarray(x) if isinstance(x, jax.Array) else x for x in leaves])
    return {k: jnp.asarray(v) for k, v in R.scene_arrays(host, np).items()}


class _Compiled:
    """One compiled solve per topology and options (an entry of ``_DISPATCH``): the jitted
    function of the model's array leaves and the guess, with the topology's facts that a
    warm call needs (``n_y``, the linear solver picked), read once."""

    __slots__ = ("fn", "mask", "packed", "treedef", "n_y", "kind")

    def __init__(self, fn, mask, packed, treedef, n_y, kind):
        self.fn, self.mask, self.packed, self.treedef, self.n_y, self.kind = fn, mask, packed, treedef, n_y, kind


class _OpaqueScene:
    """A leafless (packed) scene held as PyTree *aux data*: the compiled solve reads only the
    packed arrays and the scene's static structure, and every ``tree_flatten`` of the model
    during tracing (optimistix, lineax and equinox flatten their arguments hundreds of times)
    then skips the scene's thousands of module nodes. Measured: ~780 flattens of the 16 x 16
    lattice's model took 2.1 s of a 4.3 s trace (benchmarks/PROFILE_rods.md). Attribute
    access is forwarded to the scene; equality is identity (one wrapper per trace)."""

    __slots__ = ("scene",)

    def __init__(self, scene):
        self.scene = scene

    def __getattr__(self, name):  # only called for names that are not slots
        if name == "scene":
            raise AttributeError(name)
        return getattr(self.scene, name)

    def __hash__(self):
        return id(self.scene)

    def __eq__(self, other):
        return isinstance(other, _OpaqueScene) and other.scene is self.scene


jax.tree_util.register_pytree_node(_OpaqueScene, lambda s: ((), s.scene), lambda scene, _: _OpaqueScene(scene))


def _compile_entry(model, treedef, mask, statics, opts, packed, kind):
    if packed:  # the scene's array leaves enter as empty tuples (no leaves: nothing to trace,
        # and any use of one raises): only the packed arrays are read
        holders = [()] * sum(mask)
    full_opts = opts[:-1] + (kind,)

    def run(arrays, y0):
        it = iter(holders if packed else arrays)
        st = iter(statics)
        full = [next(it) if a else next(st) for a in mask]
        m = jax.tree_util.tree_unflatten(treedef, full)
        if packed:
            m = eqx.tree_at(lambda mm: (mm.scene, mm.arrays), m, (_OpaqueScene(m.scene), arrays),
                            is_leaf=lambda x: x is None)
        return _solve_impl(m, y0, *full_opts)

    return _Compiled(jax.jit(run), mask, packed, treedef, model.n_y, kind)


def _entry(model, leaves, treedef, opts, dtype):
    """The :class:`_Compiled` for this flattened model, ``opts`` (its last item the
    *requested* ``linear_solver``) and the guess's dtype; built on first use."""
    mask = tuple(isinstance(x, (jax.Array, np.ndarray)) for x in leaves)
    statics = tuple(x for x, a in zip(leaves, mask) if not a)
    packed = (sum(mask) > PACK_MIN_LEAVES and model.arrays is None
              and not any(isinstance(x, jax.core.Tracer) for x in leaves))
    key = (treedef, mask, statics, opts, packed, jnp.dtype(dtype))
    ent = _DISPATCH.get(key)
    if ent is None:
        kind = _pick_linear_solver(model, jnp.zeros((0,), dtype), opts[-1])
        ent = _DISPATCH[key] = _compile_entry(model, treedef, mask, statics, opts, packed, kind)
    return ent


def _dispatch(model, y0, opts, leaves=None, treedef=None, ent=None):
    """Call the compiled solve for ``model``'s topology and ``opts`` with the model's array
    leaves only: one ``tree_flatten`` and a plain ``jax.jit`` call (its C++ fast path).

    Why not ``eqx.filter_jit``: it partitions and hashes the whole model PyTree on every call,
    ~1.3 ms of Python at 100 segments against ~0.3 ms of compiled work (profile:
    benchmarks/PROFILE_rods.md). Non-array leaves are part of the cache key (as filter_jit
    would treat them); weakly typed array leaves are made strong (as ``_strong``).
    """
    if leaves is None:
        leaves, treedef = jax.tree_util.tree_flatten(model)
    if ent is None:
        ent = _entry(model, leaves, treedef, opts, y0.dtype)
    arrays = [x.astype(x.dtype) if getattr(x, "weak_type", False) else x for x, a in zip(leaves, ent.mask) if a]
    return ent.fn(_host_arrays(treedef, leaves) if ent.packed else arrays, y0)


def _strong(tree):
    """Drop weak types from float leaves (``jnp.asarray(3.0)`` is weakly typed and would
    otherwise key a new compilation when swapped into a model with ``eqx.tree_at``)."""
    return jax.tree_util.tree_map(lambda x: x.astype(x.dtype) if eqx.is_inexact_array(x) else x, tree)


def _guess_array(model, guess):
    """``guess`` as a JAX array (``None``: the scene layout; an :class:`Equilibrium`: its
    ``y``), refused if it is not an array-like of floats; shape checked by :func:`_check_guess`."""
    if guess is None:
        return R.initial_guess(model)
    if isinstance(guess, Equilibrium):
        guess = guess.y
    if isinstance(guess, (str, bytes)) or not hasattr(guess, "shape") and not isinstance(guess, (list, tuple)):
        raise ValueError(f"guess must be an Equilibrium or a flat float vector of shape ({model.n_y},), "
                         f"got {type(guess).__name__}")
    g = guess if isinstance(guess, jax.Array) else jnp.asarray(guess)
    if not jnp.issubdtype(g.dtype, jnp.floating):
        raise ValueError(f"guess must be an Equilibrium or a flat float vector of shape ({model.n_y},), "
                         f"got dtype {g.dtype}")
    if g.weak_type:
        g = g.astype(g.dtype)
    return g


def _check_guess(g, n_y):
    """Shape, dtype and (when concrete, on the host) finiteness of the guess array."""
    if g.shape != (n_y,) or not jnp.issubdtype(g.dtype, jnp.floating):
        allowed = f"an Equilibrium or a flat float vector of shape ({n_y},)"
        got = f"shape {g.shape}" if g.shape != (n_y,) else f"dtype {g.dtype}"
        raise ValueError(f"guess must be {allowed}, got {got}")
    if not isinstance(g, jax.core.Tracer):  # on the host: no kernel to compile for the check
        h = np.asarray(g)
        if not np.isfinite(h).all():
            raise ValueError(f"guess must be finite, got {int(np.sum(~np.isfinite(h)))} non-finite entries")
    return g


def _prepare_guess(model, guess):
    return _check_guess(_guess_array(model, guess), model.n_y)


def check_options(max_steps, rtol, atol, stability_tol, linear_solver=None):
    """The options shared by :func:`solve` and :func:`continuation`, refused before tracing
    (a valid combination of hashable options is remembered: a warm call skips the checks)."""
    key = (type(max_steps), max_steps, type(rtol), rtol, type(atol), atol, type(stability_tol), stability_tol,
           linear_solver)
    try:
        if key in _VALID_OPTIONS:
            return
    except TypeError:  # unhashable (an array tolerance): check every time
        key = None
    _check_options_now(max_steps, rtol, atol, stability_tol, linear_solver)
    if key is not None and len(_VALID_OPTIONS) < 4096:
        _VALID_OPTIONS.add(key)


_VALID_OPTIONS: set = set()


def _check_options_now(max_steps, rtol, atol, stability_tol, linear_solver=None):
    if not isinstance(max_steps, (int, np.integer)) or isinstance(max_steps, bool) or max_steps < 1:
        raise ValueError(f"max_steps must be an integer >= 1, got {max_steps!r}")
    for name, tol in (("rtol", rtol), ("atol", atol)):
        if tol is not None:
            V.positive(name, tol)
    V.nonnegative("stability_tol", stability_tol)
    if linear_solver is not None and linear_solver not in _LINEAR_SOLVERS:
        raise ValueError(f"linear_solver must be one of {_LINEAR_SOLVERS}, got {linear_solver!r}")


#: ``linear_solver="auto"`` picks the sparse path from this many unknowns ``n_y`` on (float64
#: only; KLU is double precision). Measured (pinned elastica, fastest warm public call, shared
#: 2-core machine): dense 0.29 ms vs sparse 0.30 ms at 37 unknowns, 0.60 vs 0.30 ms at 65,
#: 1.2 vs 0.42 ms at 105; benchmarks/RESULTS_rods.md has the table to 1e5 unknowns.
AUTO_SPARSE_MIN_UNKNOWNS = 64

_LINEAR_SOLVERS = ("auto", "dense", "sparse")


def _pick_linear_solver(model, y0, linear_solver):
    if linear_solver not in _LINEAR_SOLVERS:
        raise ValueError(f"linear_solver must be one of {_LINEAR_SOLVERS}, got {linear_solver!r}")
    f64 = jnp.dtype(y0.dtype) == jnp.float64
    if linear_solver == "sparse" and not f64:
        raise ValueError(f"linear_solver='sparse' needs float64 (KLU is double precision), got dtype {y0.dtype}; "
                         "enable jax_enable_x64 or use linear_solver='dense'")
    if linear_solver == "auto":
        return "sparse" if (f64 and model.n_y >= AUTO_SPARSE_MIN_UNKNOWNS) else "dense"
    return linear_solver


@functools.partial(jax.custom_vjp, nondiff_argnums=(0, 1))
def _attach(static, kind, dyn, y):
    """Identity in ``y``; its VJP is the implicit derivative of ``kkt_residual(y, p) = 0``."""
    return y


def _attach_fwd(static, kind, dyn, y):
    return y, (dyn, y)


def _attach_bwd(static, kind, res, ybar):
    """``pbar = -(dr/dp)^T lam`` with ``(dr/dy)^T lam = ybar``: one transposed solve with the
    solve's own linear solver (dense LU, or the sparse factorisation) and one VJP."""
    dyn, y = res
    model = R.with_arrays(eqx.combine(dyn, static))
    _, solver = _linear_solvers(model, kind, y.dtype)
    op = lx.JacobianLinearOperator(kkt_residual, y, model)
    state = solver.init(op, {})
    tstate, topts = solver.transpose(state, {})
    lam = solver.compute(tstate, ybar, topts)[0]
    lam = jnp.where(jnp.isfinite(lam), lam, 0.0)
    _, vjp = jax.vjp(lambda d: kkt_residual(y, R.with_arrays(eqx.combine(d, static))), dyn)
    (dbar,) = vjp(-lam)
    return dbar, jnp.zeros_like(y)


_attach.defvjp(_attach_fwd, _attach_bwd)

ADJOINTS = ("optimistix", "implicit")


def solve(model: R.Model, guess=None, *, rtol=None, atol=None, max_steps: int = 100,
          stability: bool = True, stability_tol: float = 1e-9, throw: bool = False,
          load_steps: int = 1, linear_solver: str = "auto", adjoint: str = "optimistix") -> Equilibrium:
    """Static equilibrium of ``model`` (jitted; compiled once per topology and options).

    ``guess``: ``None`` (the scene layout), a previous :class:`Equilibrium` (warm start), or
    a flat vector. ``rtol``/``atol``: Newton tolerances on the dimensionless state and
    residual (default 1e-10 in float64, 1e-5 in float32). ``max_steps``: globalised Newton
    steps. ``stability``: compute the reduced-Hessian verdict (dense: an extra ``O(n^3)`` SVD
    and eigendecomposition; sparse: one symmetric factorisation and a few Lanczos solves;
    switch off for speed inside optimisation loops: then ``min_eigenvalue`` and ``mode`` are
    ``None``, see :class:`Equilibrium`). ``throw``: raise
    (``eqx.error_if``) instead of returning ``converged = False``. ``load_steps``: if > 1,
    first ramp all loads (forces, torques, weights) from the guess in that many equal
    steps (a ``lax.scan`` of solves, one more compiled solve): the robust cold start for
    large deflections; each step costs about one warm solve. ``linear_solver``: ``"dense"``
    (``jacfwd`` Jacobian, dense LU: ``O(n^3)`` per Newton step, fastest for a few dozen
    unknowns), ``"sparse"`` (Jacobian from its stencil by colouring, KLU: ``O(n)`` for rods
    and networks; float64 only) or ``"auto"`` (sparse from :data:`AUTO_SPARSE_MIN_UNKNOWNS`
    unknowns on, in float64). Both give the same equilibrium and gradients (to round-off).

    Differentiable (implicit function theorem) in every leaf of ``model.scene``, by one of two
    ``adjoint`` choices with the same values: ``"optimistix"`` (default): ``optimistix``'s
    ``ImplicitAdjoint`` on the KKT residual, which also serves forward mode (``jvp``,
    ``jacfwd``); ``"implicit"``: the solve runs on gradient-stopped parameters and a custom VJP
    attaches ``dy/dp`` (``(dr/dy)^T lam = ybar`` by one transposed solve with the same linear
    solver, then ``pbar = -(dr/dp)^T lam``): reverse mode only, about one Newton step per
    gradient (the design layer's choice; ``docs/theory/rods.md#gradients``).
    """
    if not isinstance(model, R.Model):
        raise ValueError(f"model must be a Model (see jaxdeploy.rods.assemble), got {type(model).__name__}")
    check_options(max_steps, rtol, atol, stability_tol)
    if not isinstance(load_steps, int) or isinstance(load_steps, bool) or load_steps < 1:
        raise ValueError(f"load_steps must be an integer >= 1, got {load_steps!r}")
    if adjoint not in ADJOINTS:
        raise ValueError(f"adjoint must be one of {ADJOINTS}, got {adjoint!r}")
    opts = (rtol, atol, max_steps, bool(stability), float(stability_tol), load_steps, linear_solver)
    g = _guess_array(model, guess)
    if adjoint == "implicit":
        frozen = jax.lax.stop_gradient(model)
        leaves, treedef = jax.tree_util.tree_flatten(frozen)
        ent = _entry(frozen, leaves, treedef, opts, g.dtype)
        eq = _dispatch(frozen, _check_guess(g, ent.n_y), opts, leaves, treedef, ent)
        dyn, static = eqx.partition(model, eqx.is_inexact_array)
        y = _attach(static, ent.kind, dyn, jax.lax.stop_gradient(eq.y))
        eq = eqx.tree_at(lambda e: (e.y, e.nodes), eq, (y, R.node_positions(model, R.split_state(model, y)[0])))
    else:
        leaves, treedef = jax.tree_util.tree_flatten(model)
        ent = _entry(model, leaves, treedef, opts, g.dtype)
        eq = _dispatch(model, _check_guess(g, ent.n_y), opts, leaves, treedef, ent)
    return raise_if_failed(eq, eq.result, throw, "jaxdeploy.rods.solve (planar: Newton did not converge)")


def stack_models(models) -> R.Model:
    """Stack models of one topology along a new leading axis (for :func:`continuation`)."""
    models = list(models)
    if not models:
        raise ValueError("models must hold at least one model, got 0")
    for i, m in enumerate(models):
        if not isinstance(m, R.Model):
            raise ValueError(f"models[{i}] must be a Model (see jaxdeploy.rods.assemble), got {type(m).__name__}")
    dyn0, st0 = eqx.partition(models[0], eqx.is_array)
    dyns = []
    for i, m in enumerate(models):
        d, s = eqx.partition(m, eqx.is_array)
        if jax.tree_util.tree_structure(d) != jax.tree_util.tree_structure(dyn0) or not eqx.tree_equal(s, st0):
            raise ValueError(f"models[{i}] has a different topology from models[0]")
        dyns.append(d)
    return eqx.combine(jax.tree_util.tree_map(lambda *x: jnp.stack(x), *dyns), st0)


def _continuation_impl(models, y0, rtol, atol, max_steps, with_stability, stability_tol, linear_solver="dense"):
    dyn, static = eqx.partition(models, eqx.is_array)

    def step(y, d):
        m = eqx.combine(d, static)
        eq = _solve_impl(m, y, rtol, atol, max_steps, with_stability, stability_tol, 1, linear_solver)
        return jnp.where(eq.converged, eq.y, y), eq

    _, eqs = jax.lax.scan(step, y0, dyn)
    return eqs


_continuation_jit = eqx.filter_jit(_continuation_impl)


def continuation(models: R.Model, guess=None, *, rtol=None, atol=None, max_steps: int = 100,
                 stability: bool = True, stability_tol: float = 1e-9, linear_solver: str = "auto",
                 throw: bool = False) -> Equilibrium:
    """Follow a branch through stacked models (leading axis = steps), as one ``lax.scan``.

    Each step is warm-started from the previous converged state (a failed step keeps the
    last good one as the next guess). ``guess`` seeds the first step (default: the layout of
    the first model). Returns an :class:`Equilibrium` whose leaves have the leading axis.
    Build ``models`` with :func:`stack_models` (e.g. scenes at increasing load or pressure).
    ``linear_solver`` as in :func:`solve`. ``throw``: raise (``eqx.error_if``, also under
    ``jit``) when any step failed, instead of returning its ``result``.
    """
    if not isinstance(models, R.Model):
        raise ValueError(f"models must be Models stacked by stack_models, got {type(models).__name__}")
    check_options(max_steps, rtol, atol, stability_tol, linear_solver)
    if jnp.ndim(models.scene.elements[0].length) != 1:
        raise ValueError("models must be Models stacked by stack_models (a leading step axis), got an "
                         "unstacked Model; use solve for one model")
    dyn, static = eqx.partition(models, eqx.is_array)
    first = eqx.combine(jax.tree_util.tree_map(lambda x: x[0], dyn), static)
    y0 = _strong(_prepare_guess(first, guess))
    kind = _pick_linear_solver(first, y0, linear_solver)
    eqs = _continuation_jit(_strong(models), y0, rtol, atol, max_steps, bool(stability), float(stability_tol),
                            kind)
    return raise_if_failed(eqs, eqs.result, throw, "jaxdeploy.rods.planar.solve.continuation (a step did not converge)")


def perturb(model: R.Model, eq: Equilibrium, amplitude: float):
    """Initial guess ``eq.y`` plus ``amplitude`` times its critical mode (angles scaled so that
    the largest angle change is ``|amplitude|`` rad); the sign picks the branch."""
    if not isinstance(model, R.Model):
        raise ValueError(f"model must be a Model (see jaxdeploy.rods.assemble), got {type(model).__name__}")
    if not isinstance(eq, Equilibrium):
        raise ValueError(f"eq must be an Equilibrium (from solve), got {type(eq).__name__}")
    V.finite("amplitude", amplitude)
    if eq.mode is None:
        raise ValueError("eq must carry a critical mode, got an Equilibrium without one (solved with "
                         "stability=False); solve with stability=True")
    mode = eq.mode
    th = mode[: model.n_elements * model.n]
    scale = jnp.max(jnp.abs(th))
    # deterministic sign: the first angle entry above half the largest one is positive
    first = th[jnp.argmax(jnp.abs(th) > 0.5 * scale)]
    mode = mode * jnp.where(first < 0, -1.0, 1.0) / jnp.where(scale > 0, scale, 1.0)
    pad = jnp.zeros((model.n_y - model.n_q,), mode.dtype)
    return eq.y + amplitude * jnp.concatenate([mode, pad])
