"""Gradient-based design loops (optax Adam and L-BFGS) with warm starts, history and checkpoints.

Everything physical happens in one compiled function, ``_value_and_grad`` (jitted once per
problem structure: new iterates, new values of the scene's numbers and resumed runs all
reuse it). It returns ``J(u)``, ``dJ/du`` and the evaluator's new carry: the solve is
warm-started from the carry of the previous accepted iterate (under ``lax.stop_gradient``)
and differentiated by the implicit function theorem. The optimiser's own arithmetic is a
second, small compiled function (``_direction``).

* **Adam** (``optax.adam(learning_rate)``): ``u <- u + adam(g)``; a step whose solve fails
  (non-finite loss or gradient, or ``converged = False``) is halved up to
  ``max_backtracks`` times before the iteration is rejected.
* **L-BFGS** (``optax.scale_by_lbfgs``: two-loop recursion over the last ``memory_size``
  pairs): direction ``d = -H g``, then a weak-Wolfe line search (Armijo
  ``J(u + t d) <= J + c1 t g.d``, curvature ``g(u + t d).d >= c2 g.d``; bisection/doubling of
  ``t`` from 1). Each trial is one call of the same compiled ``_value_and_grad``, so its
  gradient is reused by the next iteration (no extra solves) and the line search costs no
  compilation. The line search runs in Python because optax's zoom line search, traced
  inside the step, multiplies the compile time of a solve-heavy loss by about 7.

``gradient="fd"`` replaces ``dJ/du`` by central finite differences in ``u`` (``2 n`` extra
warm-started solves): the baseline of ``benchmarks/bench_design.py``.

Checkpoints (``checkpoint=path``, every ``checkpoint_every`` iterations and at the end)
hold ``u``, the optimiser state, the carry, the current ``J`` and ``g`` (bit exact, ``.npz``),
the history and the problem's fingerprint: resuming continues exactly where the
uninterrupted run would be, and a checkpoint of another scene or design space raises
``ValueError``.
"""

from __future__ import annotations

import functools
import json
import os
import sys
import time
import zipfile

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optax
from jax.flatten_util import ravel_pytree

from jaxdeploy.design.params import as_numpy
from jaxdeploy.design.problem import Problem
from jaxdeploy.design.result import DesignResult, raise_if_unconverged
from jaxdeploy.jsonio import loads_strict

__all__ = ["optimize", "Optimizer", "load_checkpoint", "compiled_steps", "METHODS"]

METHODS = ("adam", "lbfgs")
_STALLS = 3  # accepted L-BFGS iterations in a row that gain <= ftol relative: stationary


def compiled_steps() -> int:
    """Number of compiled variants of the loss-and-gradient step held by its jit cache (one per
    problem structure and option set): reading it never changes the solver (tests use it to
    check that new values, starts and resumed runs reuse the compiled step)."""
    return _value_and_grad._cached._cache_size()


@functools.lru_cache(maxsize=None)
def _transformation(method, learning_rate, memory_size):
    if method == "adam":
        return optax.adam(learning_rate)
    return optax.chain(optax.scale_by_lbfgs(memory_size=memory_size), optax.scale(-1.0))


class Optimizer(eqx.Module):
    """Static description of the optimiser (hashable; the optax transformation is cached).

    ``method``: ``"adam"`` or ``"lbfgs"``; ``learning_rate``: Adam's step in ``u`` (default
    0.05; unused by L-BFGS, whose step comes from the line search); ``memory_size``: L-BFGS
    pairs; ``linesearch_steps``: line-search trials at most; ``c1``, ``c2``: Wolfe constants;
    ``max_backtracks``: Adam step halvings after a failed solve; ``gradient``:
    ``"implicit"`` or ``"fd"``; ``fd_step``: central-difference step in ``u``.
    """

    method: str = eqx.field(static=True, default="lbfgs")
    learning_rate: float | None = eqx.field(static=True, default=None)
    memory_size: int = eqx.field(static=True, default=10)
    linesearch_steps: int = eqx.field(static=True, default=20)
    c1: float = eqx.field(static=True, default=1e-4)
    c2: float = eqx.field(static=True, default=0.9)
    max_backtracks: int = eqx.field(static=True, default=4)
    gradient: str = eqx.field(static=True, default="implicit")
    fd_step: float = eqx.field(static=True, default=1e-6)

    def __check_init__(self):
        if self.method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, got {self.method!r}")
        if self.gradient not in ("implicit", "fd"):
            raise ValueError(f"gradient must be 'implicit' or 'fd', got {self.gradient!r}")
        if self.learning_rate is not None and not (self.learning_rate > 0):
            raise ValueError(f"learning_rate must be > 0, got {self.learning_rate!r}")
        if self.method == "adam" and self.learning_rate is None:
            raise ValueError("learning_rate is required for Adam (Optimizer.create gives 0.05)")
        if not (0 < self.c1 < self.c2 < 1):
            raise ValueError(f"Wolfe constants must satisfy 0 < c1 < c2 < 1, got c1={self.c1}, c2={self.c2}")
        if self.gradient == "fd" and not (self.fd_step > 0):
            raise ValueError(f"fd_step must be > 0, got {self.fd_step!r}")

    @classmethod
    def create(cls, method="lbfgs", learning_rate=None, **kw) -> "Optimizer":
        if method == "adam" and learning_rate is None:
            learning_rate = 0.05
        return cls(method=method, learning_rate=learning_rate, **kw)

    @property
    def tx(self):
        return _transformation(self.method, self.learning_rate, self.memory_size)

    def describe(self) -> dict:
        return {"method": self.method, "learning_rate": self.learning_rate, "memory_size": self.memory_size,
                "linesearch_steps": self.linesearch_steps, "c1": self.c1, "c2": self.c2,
                "gradient": self.gradient, "fd_step": self.fd_step}


def _fd_grad(problem, u, carry, h):
    keys = list(u)
    flat = jnp.stack([u[k] for k in keys])
    E = jnp.eye(flat.shape[0], dtype=flat.dtype) * h

    def f(x):
        return problem.loss({k: x[i] for i, k in enumerate(keys)}, carry)[0]

    g = (jax.vmap(f)(flat[None] + E) - jax.vmap(f)(flat[None] - E)) / (2 * h)
    return {k: g[i] for i, k in enumerate(keys)}


def _global_norm(g):
    return jnp.sqrt(sum(jnp.sum(x**2) for x in jax.tree_util.tree_leaves(g)))


@eqx.filter_jit
def _value_and_grad(problem: Problem, u, carry, fd_step):
    """``(J, g, new_carry, record, outputs)`` at ``u``; ``fd_step`` None: implicit gradient, else central FD."""
    (J, aux), g = jax.value_and_grad(problem.loss, has_aux=True)(u, carry)
    terms, outputs, new_carry, diag = aux
    if fd_step is not None:
        g = _fd_grad(problem, u, jax.lax.stop_gradient(new_carry), fd_step)
    gnorm = _global_norm(g)
    ok = jnp.isfinite(J) & jnp.isfinite(gnorm) & diag["converged"]
    return J, g, new_carry, {"loss": J, "terms": terms, "grad_norm": gnorm, "ok": ok, **diag}, outputs


def _init_state(opt: Optimizer, u):
    """The optimiser state over the flat vector of ``u`` (see :func:`_direction`)."""
    return opt.tx.init(ravel_pytree(u)[0])


@eqx.filter_jit
def _direction(opt: Optimizer, g, opt_state, u):
    # The transformation runs on one flat vector, not on the dict of scalars: L-BFGS over a
    # design of a few hundred keys (a gridshell's element lengths) otherwise traces its two-loop
    # recursion leaf by leaf, and the compilation takes minutes and gigabytes.
    # optax mixes Python floats with its int32 step count (``decay ** count``): it is not written
    # for strict dtype promotion, so its update is traced under the standard rules.
    uf, unravel = ravel_pytree(u)
    gf, _ = ravel_pytree(g)
    with jax.numpy_dtype_promotion("standard"):
        d, new_state = opt.tx.update(gf, opt_state, uf)
    return unravel(d), new_state, jnp.dot(gf, d)


@eqx.filter_jit
def _axpy(u, t, d):
    return jax.tree_util.tree_map(lambda a, b: a + t * b, u, d)


@eqx.filter_jit
def _dot(a, b):
    return sum(jnp.sum(x * y) for x, y in zip(jax.tree_util.tree_leaves(a), jax.tree_util.tree_leaves(b)))


class _Iterate(eqx.Module):
    u: dict
    opt_state: object
    carry: object
    J: jax.Array
    g: dict
    record: dict
    outputs: dict


def _eval(problem, opt, u, carry):
    return _value_and_grad(problem, u, carry, opt.fd_step if opt.gradient == "fd" else None)


def _adam_iteration(problem, opt, it: _Iterate):
    d, state, _ = _direction(opt, it.g, it.opt_state, it.u)
    t, evals = 1.0, 0
    for _ in range(opt.max_backtracks + 1):
        u = _axpy(it.u, jnp.asarray(t, float), d)
        J, g, c, rec, out = _eval(problem, opt, u, it.carry)
        evals += 1
        if bool(rec["ok"]):
            return _Iterate(u, state, c, J, g, rec, out), True, evals, np.inf
        t *= 0.5
    return it, False, evals, np.inf


def _lbfgs_iteration(problem, opt, it: _Iterate):
    d, state, gd = _direction(opt, it.g, it.opt_state, it.u)
    gd = float(gd)
    if not (gd < 0 and np.isfinite(gd)):  # not a descent direction: restart from steepest descent
        state = _init_state(opt, it.u)
        d, state, gd = _direction(opt, it.g, state, it.u)
        gd = float(gd)
    predicted = -gd if np.isfinite(gd) else np.inf  # first-order decrease of the full step
    J0 = float(it.J)
    t, lo, hi = 1.0, 0.0, np.inf
    best, evals = None, 0
    for _ in range(opt.linesearch_steps):
        u = _axpy(it.u, jnp.asarray(t, float), d)
        J, g, c, rec, out = _eval(problem, opt, u, it.carry)
        evals += 1
        Jt = float(J)
        if not bool(rec["ok"]) or not Jt <= J0 + opt.c1 * t * gd:
            hi = t
        elif float(_dot(g, d)) < opt.c2 * gd:
            best, lo = _Iterate(u, state, c, J, g, rec, out), t
            if hi == np.inf:
                t = 2.0 * t
                continue
        else:
            return _Iterate(u, state, c, J, g, rec, out), True, evals, predicted
        t = 0.5 * (lo + hi) if hi < np.inf else 2.0 * t
    if best is not None:  # Armijo holds, curvature not reached within the budget: take it
        return best, True, evals, predicted
    return it, False, evals, predicted


# -- checkpoints ---------------------------------------------------------------------------
CHECKPOINT_FORMAT = "jaxdeploy.design.checkpoint/3"  # /3: the optimiser state over the flat design vector


def _save_checkpoint(path, state, meta):
    """Write ``state`` (a PyTree of arrays) and ``meta`` (JSON, with the format version) to
    ``path`` (.npz) atomically: a temporary file in the same folder, ``fsync``, ``os.replace``.
    A kill at any moment leaves either the previous checkpoint or the new one."""
    import io

    from jaxdeploy.jsonio import write_atomic

    leaves = [np.asarray(x) for x in jax.tree_util.tree_leaves(state)]
    arrays = {f"leaf_{i:05d}": x for i, x in enumerate(leaves)}
    buf = io.BytesIO()
    np.savez(buf, meta=np.asarray(json.dumps({"format": CHECKPOINT_FORMAT, **meta})), **arrays)
    write_atomic(path, buf.getvalue())


def load_checkpoint(path, problem: Problem, template, optimizer: dict | None = None):
    """``(state, meta)`` from ``path``; ``ValueError`` if it is not a checkpoint of ``problem``
    (or, when ``optimizer`` is given, of another optimiser description)."""
    try:
        with np.load(path, allow_pickle=False) as data:
            meta = loads_strict(str(data["meta"]), f"checkpoint {str(path)!r} metadata")
            leaves = [data[k] for k in sorted(k for k in data.files if k.startswith("leaf_"))]
    except (OSError, KeyError, ValueError, EOFError, zipfile.BadZipFile) as err:
        raise ValueError(f"checkpoint {str(path)!r} is not a jaxdeploy design checkpoint (truncated or foreign; "
                         f"it is left as it is: remove it or choose another path): {err}") from err
    if meta.get("format") != CHECKPOINT_FORMAT:
        raise ValueError(f"checkpoint {str(path)!r} has format {meta.get('format')!r}, not {CHECKPOINT_FORMAT!r} "
                         "(written by another version; it is left as it is)")
    fp = problem.fingerprint()
    if meta.get("fingerprint") != fp:
        raise ValueError(
            f"checkpoint {str(path)!r} was written for another problem (scene, design space or objective): "
            f"fingerprint {meta.get('fingerprint', '?')[:12]} != {fp[:12]}"
        )
    if optimizer is not None and meta.get("optimizer") != optimizer:
        raise ValueError(f"checkpoint {str(path)!r} was written with optimizer {meta.get('optimizer')}, "
                         f"not {optimizer}")
    tleaves, treedef = jax.tree_util.tree_flatten(template)
    if len(tleaves) != len(leaves) or any(np.shape(a) != np.shape(b) for a, b in zip(tleaves, leaves)):
        raise ValueError(f"checkpoint {str(path)!r} does not match the optimiser state (another method or memory size)")
    state = jax.tree_util.tree_unflatten(treedef, [jnp.asarray(x, dtype=jnp.asarray(t).dtype)
                                                   for x, t in zip(leaves, tleaves)])
    return state, meta


# -- history ------------------------------------------------------------------------------
def _append(history, record, it, wall, evals, accepted):
    r = jax.device_get(record)
    history.setdefault("iteration", []).append(it)
    history.setdefault("time", []).append(wall)
    history.setdefault("evaluations", []).append(evals)
    history.setdefault("accepted", []).append(bool(accepted))
    for k, v in r.items():
        if k == "terms":
            for tk, tv in v.items():
                history.setdefault(f"term/{tk}", []).append(float(tv))
        elif k == "ok":
            continue
        elif k == "converged":
            history.setdefault(k, []).append(bool(v))
        elif k == "solver_iterations":
            history.setdefault(k, []).append(int(v))
        else:
            history.setdefault(k, []).append(float(v))


def _progress(progress, total, initial):
    if progress is None:
        progress = sys.stderr.isatty()
    if not progress:
        return None
    from tqdm.auto import tqdm

    return tqdm(total=total, initial=initial, desc="design", unit="it", leave=False)


def optimize(problem: Problem, *, method: str | Optimizer = "lbfgs", steps: int = 200,
             learning_rate: float | None = None, target_loss: float | None = None, gtol: float = 0.0,
             checkpoint=None, checkpoint_every: int = 10, resume: bool = True, progress: bool | None = None,
             callback=None, max_failures: int = 3, keep_outputs: bool = False,
             ftol: float = 1e-12, throw: bool = False) -> DesignResult:
    """Minimise ``problem``'s objective over its free parameters; returns a :class:`DesignResult`.

    ``method``: ``"adam"``, ``"lbfgs"`` or an :class:`Optimizer`. ``steps``: total iterations
    (a resumed run counts the checkpoint's). Stops early when ``J <= target_loss`` or the
    gradient norm (in ``u``) is ``<= gtol``, or after ``max_failures`` consecutive rejected
    iterations (``status = "failed"``). ``ftol`` (L-BFGS): stationarity test, ``status = "ftol"``
    (converged) when the quasi-Newton step predicts a decrease ``-g.d <= ftol * J_0`` (``J_0``
    the initial loss; ``-g.d = g.H.g`` is the squared Newton decrement): the line search cannot
    improve on round-off there, so a run that reached the optimum stops converged instead of
    collecting rejected steps and reporting ``"failed"``; ``"failed"`` is kept for runs whose
    steps are rejected away from a stationary point (failed solves, non-finite losses).
    ``checkpoint``: ``.npz`` path written every
    ``checkpoint_every`` iterations and at the end; with ``resume`` an existing checkpoint of
    the same problem and optimiser is continued. ``progress``: a tqdm bar (default: only on a
    terminal). ``callback(iteration, record)``: called after every iteration (raise to
    interrupt). ``keep_outputs``: return the evaluator's outputs at the result in
    ``result.outputs`` and at the start in ``result.start_outputs`` (in memory; they are not
    part of the JSON; the start's are None for a resumed run).

    History entry ``k`` describes the iterate after iteration ``k`` (entry 0: the start).

    The outcome is ``result.result`` (a :class:`jaxdeploy.results.RESULTS` member derived from
    ``status``: ``successful`` for the converged stops, ``max_steps_reached``, ``not_converged``
    for ``"failed"``); ``throw=True`` raises ``RuntimeError`` instead of returning a result that
    is not ``successful`` (the checkpoint is written first).
    """
    if not isinstance(problem, Problem):
        raise ValueError(f"problem must be a Problem, got {type(problem).__name__}")
    opt = method if isinstance(method, Optimizer) else Optimizer.create(method, learning_rate)
    if not (isinstance(steps, int) and steps >= 0):
        raise ValueError(f"steps must be an integer >= 0, got {steps!r}")
    if not (isinstance(checkpoint_every, int) and checkpoint_every >= 1):
        raise ValueError(f"checkpoint_every must be an integer >= 1, got {checkpoint_every!r}")
    fp = problem.fingerprint()
    t0 = time.perf_counter()
    u0 = problem.space.initial()
    opt_state0 = _init_state(opt, u0)
    carry0 = problem.init_carry()
    history: dict = {}
    status, elapsed0, start = "max_steps", 0.0, 0
    start_outputs = None
    resumed = checkpoint is not None and resume and os.path.exists(checkpoint)
    if resumed:
        template = _Iterate(u0, opt_state0, carry0, jnp.zeros(()), u0, *_record_template(problem, opt, u0, carry0))
        it, meta = load_checkpoint(checkpoint, problem, template, opt.describe())
        history, start, elapsed0 = meta["history"], int(meta["iteration"]), float(meta.get("elapsed", 0.0))
        status = meta.get("status", status)
        counters = meta.get("counters", {})
    else:
        J, g, c, rec, out = _eval(problem, opt, u0, carry0)
        it = _Iterate(u0, opt_state0, c, J, g, rec, out)
        start_outputs = jax.device_get(out) if keep_outputs else None
        _append(history, rec, 0, time.perf_counter() - t0, 1, bool(rec["ok"]))
        if not bool(rec["ok"]):
            raise ValueError("the initial design cannot be evaluated (solve failed or non-finite loss); "
                             f"diagnostics {jax.device_get(rec)}")
        counters = {}

    def save(k):
        if checkpoint is not None:
            _save_checkpoint(checkpoint, it, {"fingerprint": fp, "iteration": k, "history": history,
                                              "optimizer": opt.describe(), "status": status,
                                              "counters": {"failures": failures, "stalls": stalls},
                                              "elapsed": elapsed0 + time.perf_counter() - t0})

    if not (isinstance(ftol, (int, float)) and ftol >= 0 and np.isfinite(ftol)):
        raise ValueError(f"ftol must be a finite number >= 0, got {ftol!r}")
    j_scale = max(abs(float(history["loss"][0])) if history.get("loss") else abs(float(it.J)),
                  np.finfo(float).tiny)
    step = _adam_iteration if opt.method == "adam" else _lbfgs_iteration
    bar = _progress(progress, steps, start)
    failures, k, stalls = int(counters.get("failures", 0)), start, int(counters.get("stalls", 0))
    done = status in ("target_loss", "gtol", "ftol", "failed") or (
        target_loss is not None and float(it.J) <= target_loss) or float(it.record["grad_norm"]) <= gtol
    if done and status == "max_steps":
        status = "target_loss" if target_loss is not None and float(it.J) <= target_loss else "gtol"
    try:
        while k < steps and not done:
            J_prev = float(it.J)
            it, accepted, evals, predicted = step(problem, opt, it)
            k += 1
            stalls = stalls + 1 if accepted and J_prev - float(it.J) <= ftol * abs(J_prev) else 0
            _append(history, it.record, k, elapsed0 + time.perf_counter() - t0, evals, accepted)
            failures = 0 if accepted else failures + 1
            J, gn = float(it.J), float(it.record["grad_norm"])
            if bar is not None:
                bar.update(1)
                bar.set_postfix(loss=f"{J:.3e}", grad=f"{gn:.2e}")
            if target_loss is not None and J <= target_loss:
                status, done = "target_loss", True
            elif gn <= gtol:
                status, done = "gtol", True
            elif (not accepted and predicted <= ftol * j_scale) or (opt.method == "lbfgs" and stalls >= _STALLS):
                status, done = "ftol", True
            elif failures >= max_failures:
                status, done = "failed", True
            if k % checkpoint_every == 0 or done or k == steps:
                save(k)
            if callback is not None:
                callback(k, it.record)
    finally:
        if bar is not None:
            bar.close()
    rec = jax.device_get(it.record)
    outputs = jax.device_get(it.outputs) if keep_outputs else None
    final = {"loss": float(rec["loss"]), "terms": {n: float(v) for n, v in rec["terms"].items()},
             "grad_norm": float(rec["grad_norm"]), "converged": bool(rec["converged"])}
    res = DesignResult(
        values=as_numpy(problem.space.values(it.u)), space=problem.space, history=history, final=final,
        status=status, iterations=k, elapsed=elapsed0 + time.perf_counter() - t0, optimizer=opt.describe(),
        problem=problem.describe(), outputs=outputs, start_outputs=start_outputs,
    )
    return raise_if_unconverged(res, throw, "optimize")


def _record_template(problem, opt, u, carry):
    """The record's and outputs' structure (shapes and dtypes) without running the solve."""
    shapes = eqx.filter_eval_shape(_value_and_grad, problem, u, carry, opt.fd_step if opt.gradient == "fd" else None)
    return jax.tree_util.tree_map(lambda s: jnp.zeros(s.shape, s.dtype), (shapes[3], shapes[4]))
