"""Sparse Jacobians from a known sparsity pattern, and a sparse direct lineax solver (KLU).

Generic: nothing here knows about rods. Give a residual's Jacobian pattern (a superset of its
structural nonzeros, as row and column index arrays) and :class:`SparseKLU` becomes a
``lineax`` solver for that residual's ``JacobianLinearOperator``: it assembles the Jacobian's
values from a few Jacobian-vector and vector-Jacobian products (bidirectional partial
colouring, below) and factors it with KLU (``klujax``: a sparse LU for JAX on CPU that stays
inside ``jit``, batches under ``vmap``, and has a transposed solve). Because it is a lineax
solver, the same object serves the Newton step and ``optimistix.ImplicitAdjoint`` (lineax
transposes the solve for reverse mode by calling :meth:`SparseKLU.transpose`).

Colouring (why bidirectional): a KKT Jacobian of a rod in reduced coordinates has a few
*dense rows* (a constraint at an element's end depends on every angle of the element) and the
matching dense columns (its multiplier appears in every angle's stationarity row). Column
colouring alone (forward mode, e.g. ``sparsejac``) would need a colour per angle of such an
element (``O(N)`` products, i.e. dense cost); row colouring alone fails on the dense columns.
So: rows with more than ``dense_row`` entries are recovered from VJPs (rows colour-grouped so
that no two rows of a group share a column), every other entry from JVPs (columns grouped so
that no two columns of a group share a non-dense row). A tridiagonal-plus-arrow KKT matrix then
costs ~5 JVPs and ~2 VJPs whatever ``N`` (Curtis-Powell-Reid colouring; Coleman & Verma 1998
for the bidirectional partition).

Why KLU, and why SuperLU too (measured, this shared 2-core machine, float64): klujax 0.5.3
with a cached symbolic analysis solves a tridiagonal-plus-border matrix of n = 1e3 in 0.12 ms
and n = 1e5 in 22 ms inside ``jit``, while the dense path's whole solve at 405 unknowns already
takes ~170 ms. On a rod's KKT matrix, though, KLU's AMD ordering with threshold pivoting
pivots onto the dense constraint rows (the angle block's rigid-rotation mode is held only by
them) and fills in superlinearly (7 ms at 1,605 unknowns, 220 ms at 6,405), where SciPy's
SuperLU with COLAMD stays at fill 1.4 (2.9 ms at 1,605, 85 ms at 1e5). So ``backend="klu"``
(in jit, no host round trip) serves small models and ``backend="superlu"`` (``pure_callback``)
large ones; the switch is ``jaxdeploy.rods.planar.solve.KLU_MAX_UNKNOWNS``. ``sparsejac`` was not
used: its column-only colouring needs ``O(N)`` colours on these arrow-shaped matrices (above).

Limits: KLU runs in float64 only (``SparseKLU`` raises for other dtypes: use the dense path in
float32); a numerically singular matrix makes KLU fail hard (a runtime error, not a NaN;
SuperLU answers NaN instead),
so ``shift`` (a tiny regularising diagonal) is offered for Newton steps, where it costs
nothing at convergence (the residual is unchanged; only the step is perturbed by
``O(shift ||J^-1||)``), and non-finite Jacobian values are caught before factorisation and
answered with a NaN solution (lineax then reports ``singular``).
"""

from __future__ import annotations

import hashlib
from typing import Any

import equinox as eqx
import equinox.internal as eqxi
import jax
import jax.numpy as jnp
import lineax as lx
import numpy as np

__all__ = ["Pattern", "make_pattern", "sparse_jacobian_values", "SparseKLU", "to_dense", "inertia_verdict",
           "inertia_min_eig", "linearised_products"]

#: Rows with more entries than this are recovered by VJPs (see module doc).
DENSE_ROW = 12

#: Patterns larger than this hide their seed matrices from XLA's constant folding.
BARRIER_MIN_UNKNOWNS = 2000


class Pattern:
    """A sparsity pattern with its colouring and KLU symbolic analysis (host-side, hashable).

    ``rows``, ``cols``: int32 COO indices, sorted by (row, col), unique, diagonal included.
    ``col_seeds`` (n_jvp, n), ``row_seeds`` (n_vjp, n): 0/1 seed matrices; ``from_row``:
    which entries come from VJPs; ``color``: the seed index of each entry. Hash and equality
    by content digest, so that equal patterns share compiled code.
    """

    def __init__(self, rows, cols, n, dense_row=DENSE_ROW):
        rows = np.asarray(rows, np.int64)
        cols = np.asarray(cols, np.int64)
        diag = np.arange(n)
        rows, cols = np.concatenate([rows, diag]), np.concatenate([cols, diag])
        key = np.unique(rows * n + cols)
        self.n = int(n)
        self.rows = (key // n).astype(np.int32)
        self.cols = (key % n).astype(np.int32)
        self.nnz = int(key.size)
        self.digest = hashlib.sha1(self.rows.tobytes() + self.cols.tobytes() + str(dense_row).encode()).hexdigest()
        self._colour(dense_row)
        self._symbolic = None
        self.diag_index = np.searchsorted(key, diag * n + diag).astype(np.int32)

    def _colour(self, dense_row):
        n, r, c = self.n, self.rows, self.cols
        row_nnz = np.bincount(r, minlength=n)
        dense = row_nnz > dense_row
        # CSR and CSC views
        row_ptr = np.concatenate([[0], np.cumsum(row_nnz)])
        order_c = np.lexsort((r, c))
        col_nnz = np.bincount(c, minlength=n)
        col_ptr = np.concatenate([[0], np.cumsum(col_nnz)])
        rows_of_col = r[order_c]
        # greedy column colouring; conflicts through non-dense rows only
        col_color = np.full(n, -1, np.int64)
        for j in range(n):
            rr = rows_of_col[col_ptr[j]:col_ptr[j + 1]]
            rr = rr[~dense[rr]]
            if rr.size:
                nb = np.concatenate([c[row_ptr[i]:row_ptr[i + 1]] for i in rr])
                used = col_color[nb]
                used = used[used >= 0]
            else:
                used = np.zeros((0,), np.int64)
            k = 0
            if used.size:
                free = np.ones(used.max() + 2, bool)
                free[used] = False
                k = int(np.argmax(free))
            col_color[j] = k
        # greedy row colouring of the dense rows; conflicts through any shared column
        row_color = np.full(n, -1, np.int64)
        for i in np.nonzero(dense)[0]:
            cc = c[row_ptr[i]:row_ptr[i + 1]]
            nb = np.concatenate([rows_of_col[col_ptr[j]:col_ptr[j + 1]] for j in cc])
            used = row_color[nb]
            used = used[used >= 0]
            k = 0
            if used.size:
                free = np.ones(used.max() + 2, bool)
                free[used] = False
                k = int(np.argmax(free))
            row_color[i] = k
        n_jvp = int(col_color.max()) + 1 if n else 0
        n_vjp = int(row_color.max()) + 1 if dense.any() else 0
        self.col_seeds = np.zeros((n_jvp, n))
        self.col_seeds[col_color, np.arange(n)] = 1.0
        self.row_seeds = np.zeros((n_vjp, n))
        if n_vjp:
            d = np.nonzero(dense)[0]
            self.row_seeds[row_color[d], d] = 1.0
        self.from_row = dense[r]
        self.color = np.where(self.from_row, row_color[r], col_color[c]).astype(np.int32)
        self.n_jvp, self.n_vjp = n_jvp, n_vjp

    @property
    def symbolic(self):
        """KLU symbolic analysis (computed once, host side, kept alive with the pattern)."""
        if self._symbolic is None:
            import klujax

            with jax.ensure_compile_time_eval():
                self._symbolic = klujax.analyze(self.rows, self.cols, self.n)
        return self._symbolic

    def __hash__(self):
        return hash(self.digest)

    def __eq__(self, other):
        return isinstance(other, Pattern) and other.digest == self.digest

    def __repr__(self):
        return f"Pattern(n={self.n}, nnz={self.nnz}, jvps={self.n_jvp}, vjps={self.n_vjp})"


_PATTERNS: dict = {}


def make_pattern(rows, cols, n, dense_row=DENSE_ROW) -> Pattern:
    """A :class:`Pattern`, cached by content (one colouring and KLU analysis per pattern; the
    cache keeps the KLU symbolic object alive for as long as compiled code may use it)."""
    p = Pattern(rows, cols, n, dense_row)
    return _PATTERNS.setdefault(p.digest, p)


def sparse_jacobian_values(matvec, rmatvec, pattern: Pattern, dtype):
    """Values (nnz,) of the Jacobian at the pattern's entries from ``n_jvp`` products
    ``matvec(v) = J v`` and ``n_vjp`` products ``rmatvec(u) = J^T u`` (batched by ``vmap``)."""
    # Large seed matrices pass an optimisation barrier: as XLA constants they made it
    # constant-fold the products' constant parts (> 1 s per scatter on a 2,000-element network).
    opaque = jax.lax.optimization_barrier if pattern.n > BARRIER_MIN_UNKNOWNS else (lambda x: x)
    vals = jnp.zeros((pattern.nnz,), dtype)
    if pattern.n_jvp:
        JS = jax.vmap(matvec)(opaque(jnp.asarray(pattern.col_seeds, dtype)))  # (n_jvp, n): rows of (J S)^T
        vals = JS[pattern.color, pattern.rows]
    if pattern.n_vjp:
        UJ = jax.vmap(rmatvec)(opaque(jnp.asarray(pattern.row_seeds, dtype)))  # (n_vjp, n)
        vals = jnp.where(pattern.from_row, UJ[pattern.color, pattern.cols], vals)
    return vals


def linearised_products(operator):
    """``(mv, rmv)``: ``v -> J v`` and ``u -> J^T u`` of a square lineax operator, its primal
    computation linearised once.

    For a ``JacobianLinearOperator`` this linearises a plain Python function rather than
    ``lx.linearise`` (which hands JAX an ``equinox.Module`` as the function: JAX's debug info
    then takes its ``str``, a pretty-print of the whole model and the closure-converted
    residual, seconds per trace on a 2,000-element network)."""
    if isinstance(operator, lx.JacobianLinearOperator) and operator.jac in (None, "fwd"):
        fn, args = operator.fn, operator.args

        def residual(z):
            return fn(z, args)

        x = operator.x
        _, mv = jax.linearize(residual, x)
        tr = jax.linear_transpose(mv, x)
        return mv, lambda u: tr(u)[0]
    lin = lx.linearise(operator)
    return lin.mv, lin.transpose().mv


def to_dense(pattern: Pattern, vals):
    """Dense matrix from pattern values (tests and small-model diagnostics)."""
    return jnp.zeros((pattern.n, pattern.n), vals.dtype).at[pattern.rows, pattern.cols].add(vals)


def _superlu_host(rows, cols, n, vals, b, transpose):
    """Host (SciPy SuperLU, COLAMD) factor and solve; NaN where the factorisation fails."""
    import scipy.sparse as sp
    import scipy.sparse.linalg as spl

    vals, b = np.asarray(vals), np.asarray(b)
    try:
        lu = spl.splu(sp.csc_matrix((vals, (rows, cols)), shape=(n, n)), permc_spec="COLAMD")
        x = lu.solve(b, trans="T" if transpose else "N")
    except RuntimeError:  # "Factor is exactly singular"
        x = np.full_like(b, np.nan)
    return x.astype(b.dtype)


def _superlu(pattern: Pattern, vals, b, transpose: bool):
    import functools

    host = functools.partial(_superlu_host, pattern.rows, pattern.cols, pattern.n, transpose=transpose)
    return jax.pure_callback(host, jax.ShapeDtypeStruct(b.shape, b.dtype), vals, b, vmap_method="sequential")


def _klu(pattern: Pattern, vals, b, transpose: bool):
    import klujax

    sym = jnp.asarray(pattern.symbolic.raw, jnp.uint64)
    prim = klujax.tsolve_with_symbol_f64 if transpose else klujax.solve_with_symbol_f64
    # the primitives directly: the public wrappers re-sort the (constant) indices inside jit,
    # which XLA then constant-folds at compile time (seconds at 1e5 entries); ours are sorted.
    x = prim.bind(jnp.asarray(pattern.rows), jnp.asarray(pattern.cols), vals[None, :], b[None, :, None], sym)
    return x.reshape(b.shape)


class SparseKLU(lx.AbstractLinearSolver):
    """lineax solver: sparse Jacobian by colouring, KLU factorisation (see module doc).

    Works on a square operator with one flat float64 vector in and out (e.g.
    ``lx.JacobianLinearOperator`` of a residual). ``shift``: optional per-row values (array, n)
    added to the diagonal (regularisation for Newton steps; ``None`` for exact solves).
    ``values``: optional ``values(x, args) -> (nnz,)``, the Jacobian's entries in the pattern's
    order assembled directly (e.g. from local derivatives) instead of by coloured products; a
    module-level function, so that compiled code is shared.
    """

    pattern: Pattern = eqx.field(static=True)
    shift: Any = None  # None or an array (n,) added to the diagonal
    backend: str = eqx.field(static=True, default="klu")  # "klu" (in jit) or "superlu" (host)
    values: Any = eqx.field(static=True, default=None)  # None (coloured products) or values(x, args)

    def init(self, operator, options):
        del options
        if operator.in_size() != self.pattern.n or operator.out_size() != self.pattern.n:
            raise ValueError(f"SparseKLU: operator of size {operator.in_size()} x {operator.out_size()}, "
                             f"pattern of size {self.pattern.n}")
        dtype = jax.eval_shape(lambda: operator.in_structure()).dtype
        if jnp.dtype(dtype) != jnp.float64:
            raise ValueError(f"SparseKLU needs float64 (KLU is double precision), got {dtype}; "
                             "enable jax_enable_x64 or use the dense solver")
        if self.values is not None:
            vals = self.values(operator.x, operator.args)
        else:
            mv, rmv = linearised_products(operator)
            vals = sparse_jacobian_values(mv, rmv, self.pattern, dtype)
        if self.shift is not None:
            vals = vals.at[self.pattern.diag_index].add(jnp.asarray(self.shift, dtype))
        return vals, eqxi.Static(False)

    def compute(self, state, vector, options):
        del options
        vals, transpose = state
        ok = jnp.all(jnp.isfinite(vals))
        # a non-finite matrix would make KLU fail hard: factor the identity instead, answer NaN
        eye = jnp.zeros_like(vals).at[self.pattern.diag_index].set(1.0)
        factor = _klu if self.backend == "klu" else _superlu
        x = factor(self.pattern, jnp.where(ok, vals, eye), vector, transpose.value)
        x = jnp.where(ok, x, jnp.nan)
        return x, lx.RESULTS.successful, {}

    def transpose(self, state, options):
        vals, transpose = state
        return (vals, eqxi.Static(not transpose.value)), {}

    def conj(self, state, options):
        return state, {}

    def assume_full_rank(self):
        return True


def _saddle(rows, cols, n, n_primal, vals, active, shift, delta):
    """``[[sym(H) + shift I, C^T], [C, -delta I]]`` (SciPy CSC) and ``m``, assembled in one
    COO pass from a KKT Jacobian's entries (no ``bmat``: its checks cost more than the
    factorisation at a few thousand unknowns)."""
    import scipy.sparse as sp

    vals = np.asarray(vals)
    cons_cols = np.nonzero(np.asarray(active))[0]
    m = cons_cols.size
    pos = np.full(n, -1)
    pos[cons_cols] = n_primal + np.arange(m)
    prim = (rows < n_primal) & (cols < n_primal)
    ct = (rows < n_primal) & (pos[cols] >= 0)
    rp, cp, vp = rows[prim], cols[prim], 0.5 * vals[prim]
    rc, cc, vc = rows[ct], pos[cols[ct]], vals[ct]
    d = np.arange(n_primal + m)
    dv = np.concatenate([np.full(n_primal, shift), np.full(m, -delta)])
    R = np.concatenate([rp, cp, rc, cc, d])
    C = np.concatenate([cp, rp, cc, rc, d])
    V = np.concatenate([vp, vp, vc, vc, dv])
    return sp.csc_matrix((V, (R, C)), shape=(n_primal + m, n_primal + m)), m


def _inertia_of(K, m):
    """Verdict 1.0 / 0.0 / NaN from the inertia of the saddle matrix ``K`` (see
    :func:`_inertia_host`), and the number of negative directions (-1 when undecided)."""
    import scipy.sparse.linalg as spl

    # COLAMD first: same fill as MMD on A + A^T for a rod's KKT matrix, its ordering 50x faster
    # (0.45 vs 25 ms at 1,200 unknowns); the symmetric-permutation check below guards both.
    for spec in ("COLAMD", "MMD_AT_PLUS_A"):
        try:
            lu = spl.splu(K, permc_spec=spec, diag_pivot_thresh=0.0, options=dict(SymmetricMode=True))
        except RuntimeError:
            continue
        if np.array_equal(lu.perm_r, lu.perm_c):
            neg = int(np.sum(lu.U.diagonal() < 0))
            return (1.0 if neg == m else 0.0), neg - m
    return np.nan, -1


def _inertia_host(rows, cols, n, n_primal, vals, active, shift, delta):
    """Host verdict from the inertia of ``K = [[H + shift I, C^T], [C, -delta I]]``.

    ``H``: the primal block of the Jacobian; ``C``: the constraint rows, read from the
    Jacobian's primal-row / constraint-column entries (``C^T`` columns, exact for a KKT
    Jacobian whatever the constraint rows look like). Symmetric ordering and no pivoting
    (SuperLU, ``diag_pivot_thresh = 0``): then ``P K P^T = L D L^T`` up to scaling and the
    signs of ``U``'s diagonal are ``K``'s inertia (Sylvester). ``K``'s Schur complement on the
    ``-delta I`` block is ``H + shift + C^T C / delta``, positive definite for small ``delta``
    iff ``Z^T (H + shift) Z`` is (Finsler's lemma): the verdict is ``#negative pivots == m``.
    Returns 1.0 (stable), 0.0 (unstable) or NaN (factorisation interchanged rows or broke down).
    """
    K, m = _saddle(rows, cols, n, n_primal, vals, active, shift, delta)
    return np.asarray(_inertia_of(K, m)[0], np.asarray(vals).dtype)


#: Negative directions resolved by the shift-invert Lanczos of :func:`inertia_min_eig`; with
#: more (a state far from any stable one) it reports the most negative of these.
MAX_NEGATIVE_MODES = 6


#: Most Lanczos steps of :func:`_lanczos` before it hands over to ARPACK.
LANCZOS_MAX_STEPS = 60


def _lanczos(apply, n, k, which, v0, tol=1e-10, max_steps=LANCZOS_MAX_STEPS):
    """``k`` extreme eigenpairs of the symmetric operator ``apply`` (``which``: ``"LA"`` the
    largest, ``"SA"`` the smallest), ascending, by Lanczos with full reorthogonalisation
    (Golub & Van Loan, Matrix Computations, Sec. 10.1), or ``None`` if they have not
    converged in ``max_steps`` steps. Converged: every wanted Ritz pair has the residual
    bound ``|beta_j s_ji| <= tol max|theta|``. Why our own: ARPACK's reverse-communication
    loop cost 1-15 ms per call beyond its ~11 triangular solves at 6,400 unknowns (measured,
    benchmarks/PROFILE_rods.md), more than the solves and the factorisations together."""
    m_max = min(n, max_steps)
    Q = np.zeros((m_max + 1, n), v0.dtype)
    alpha, beta = np.zeros(m_max), np.zeros(m_max)
    Q[0] = v0 / np.linalg.norm(v0)
    for j in range(m_max):
        w = np.asarray(apply(Q[j]), v0.dtype)
        alpha[j] = Q[j] @ w
        w = w - Q[: j + 1].T @ (Q[: j + 1] @ w)  # full reorthogonalisation, twice is enough
        w = w - Q[: j + 1].T @ (Q[: j + 1] @ w)
        beta[j] = np.linalg.norm(w)
        m = j + 1
        if m < k and beta[j] > 0:
            Q[j + 1] = w / beta[j]
            continue
        T = np.diag(alpha[:m]) + np.diag(beta[: m - 1], 1) + np.diag(beta[: m - 1], -1)
        theta, S = np.linalg.eigh(T)
        sel = slice(m - k, m) if which == "LA" else slice(0, k)
        scale = max(float(np.max(np.abs(theta))), np.finfo(v0.dtype).tiny)
        invariant = beta[j] <= np.finfo(v0.dtype).eps * scale * 10
        if invariant or np.all(np.abs(beta[j] * S[-1, sel]) <= tol * scale):
            th, Sv = theta[sel], S[:, sel]
            return th, (Q[:m].T @ Sv)
        Q[j + 1] = w / beta[j]
    return None


def _extreme_eigenpairs(apply, n, k, which, v0):
    """:func:`_lanczos`, and ARPACK (``eigsh``, restarted) when it has not converged;
    ``(w, v)`` may come back empty when neither converges (the caller keeps the verdict)."""
    import scipy.sparse.linalg as spl

    out = _lanczos(apply, n, k, which, v0)
    if out is not None:
        return out
    op = spl.LinearOperator((n, n), matvec=apply, dtype=v0.dtype)
    ncv = min(n - 1, max(10, 2 * k + 4))
    try:
        return spl.eigsh(op, k=k, which=which, v0=v0, ncv=ncv, tol=1e-10, maxiter=2000)
    except spl.ArpackNoConvergence as err:  # keep what converged
        return np.asarray(err.eigenvalues), np.asarray(err.eigenvectors).reshape(n, -1)


def _reduced_min_eig_host(rows, cols, n, n_primal, vals, active, shift, delta):
    """Verdict, smallest eigenvalue and its mode of ``Z^T H Z`` by shift-invert Lanczos.

    The saddle matrix ``S = [[H + shift I, C^T], [C, 0]]`` is factored once (SuperLU, COLAMD,
    partial pivoting); ``x -> u``, the primal part of ``S^{-1} [x; 0]``, is ``Z M^{-1} Z^T x``
    with ``M = Z^T (H + shift I) Z`` (``Z`` an orthonormal null-space basis of ``C``): a
    symmetric operator whose nonzero eigenvalues are ``1 / (mu_i + shift)`` for the
    eigenvalues ``mu_i`` of the reduced Hessian, with eigenvectors ``Z v_i`` (the constraint
    directions are its null space). Lanczos (:func:`_extreme_eigenpairs`) on it: when the
    inertia says no ``mu_i < -shift`` (stable), the largest eigenvalue gives ``mu_min``; when
    it counts ``k`` of them (``k <= MAX_NEGATIVE_MODES``), the ``k`` most negative give every
    ``mu_i < -shift`` and ``mu_min`` is their least. Exact (no penalty) and a few dozen sparse
    triangular solves. Returns ``(verdict, mu_min, mode)``: verdict 1/0, ``mu_min`` finite
    (``-inf`` for a non-finite Hessian, ``inf`` when nothing is free), ``mode`` unit norm.
    """
    import scipy.sparse.linalg as spl

    vals = np.asarray(vals)
    dt = vals.dtype
    zero = np.zeros(n_primal, dt)
    if not np.all(np.isfinite(vals)):
        return np.asarray(0.0, dt), np.asarray(-np.inf, dt), zero
    K, m = _saddle(rows, cols, n, n_primal, vals, active, shift, delta)
    if m >= n_primal:
        return np.asarray(1.0, dt), np.asarray(np.inf, dt), zero
    verdict, k_neg = _inertia_of(K, m)
    S, _ = _saddle(rows, cols, n, n_primal, vals, active, shift, 0.0)  # the -delta block removed
    try:
        lu = spl.splu(S, permc_spec="COLAMD")
    except RuntimeError:  # exactly singular: mu = -shift is an eigenvalue (critical)
        lu = spl.splu(_saddle(rows, cols, n, n_primal, vals, active, shift + 1e-12, 0.0)[0], permc_spec="COLAMD")
    pad = np.zeros(m, dt)

    def apply(x):
        return lu.solve(np.concatenate([np.asarray(x, dt).ravel(), pad]))[:n_primal]

    # a fixed pseudo-random start: a constant vector can be exactly orthogonal to the wanted
    # mode of a symmetric structure (then no Krylov method sees it)
    v0 = np.random.default_rng(0).standard_normal(n_primal).astype(dt)
    if np.isnan(verdict):  # no inertia: the sign of the most negative eigenvalue decides
        w, v = _extreme_eigenpairs(apply, n_primal, 1, "SA", v0)
        verdict, k_neg = (0.0, 1) if (w.size and w[0] < 0) else (1.0, 0)
    if k_neg == 0:
        w, v = _extreme_eigenpairs(apply, n_primal, 1, "LA", v0)
        i = 0
    else:
        k = min(k_neg, MAX_NEGATIVE_MODES)
        w, v = _extreme_eigenpairs(apply, n_primal, k, "SA", v0)
        w = np.where(w < 0, w, -np.inf)  # only the negative ones are mu < -shift
        i = int(np.argmax(w))  # least negative 1/(mu + shift): the most negative mu
    if w.size == 0:  # nothing converged: the verdict alone
        return np.asarray(verdict, dt), np.asarray(-np.inf if verdict == 0 else np.inf, dt), zero
    mu = 1.0 / w[i] - shift
    mode = v[:, i] / np.linalg.norm(v[:, i])
    return np.asarray(verdict, dt), np.asarray(mu, dt), mode.astype(dt)


def inertia_verdict(pattern: Pattern, vals, n_primal: int, active, shift: float, delta: float = 1e-8):
    """Stability verdict (1 stable, 0 unstable, NaN undecided) from the inertia of the
    regularised KKT matrix (see :func:`_inertia_host`); ``active`` (n,) bool marks the
    constraint (multiplier) columns that count. One sparse symmetric factorisation on the host
    (``pure_callback``), no eigendecomposition."""
    import functools

    host = functools.partial(_inertia_host, pattern.rows, pattern.cols, pattern.n, int(n_primal),
                             shift=float(shift), delta=float(delta))
    return jax.pure_callback(host, jax.ShapeDtypeStruct((), vals.dtype), vals, active, vmap_method="sequential")


def inertia_min_eig(pattern: Pattern, vals, n_primal: int, active, shift: float, delta: float = 1e-8):
    """``(verdict, min_eigenvalue, mode)`` of the reduced Hessian of a KKT Jacobian without a
    dense eigendecomposition: the verdict of :func:`inertia_verdict` (1 stable, 0 unstable),
    then shift-invert Lanczos with one sparse factorisation of the saddle matrix for the
    smallest eigenvalue and its unit eigenvector (see :func:`_reduced_min_eig_host`). Host
    side (``pure_callback``); nothing returned is NaN."""
    import functools

    host = functools.partial(_reduced_min_eig_host, pattern.rows, pattern.cols, pattern.n, int(n_primal),
                             shift=float(shift), delta=float(delta))
    out = (jax.ShapeDtypeStruct((), vals.dtype), jax.ShapeDtypeStruct((), vals.dtype),
           jax.ShapeDtypeStruct((int(n_primal),), vals.dtype))
    return jax.pure_callback(host, out, vals, active, vmap_method="sequential")
