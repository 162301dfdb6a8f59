"""Correction design of a gridshell beyond the Chebyshev lengths: element lengths
``L = L_cheb exp(p)`` optimised so that the deployed rods lie closer to the target surface,
as a :class:`~jaxdeploy.design.problem.Problem` run by the shared optimisers
(:func:`jaxdeploy.design.optimize.optimize`, L-BFGS by default); gradients by the implicit
adjoint of the equilibrium solve.

Objective: ``J(p) = mean_k d_k^2 / d0^2 + reg * mean(p^2)`` (dimensionless) over every rod
node, ``d_k`` its distance to the target (closest-point Levenberg-Marquardt, differentiable by
the implicit function theorem) and ``d0`` the RMS distance of the Chebyshev lengths (so that
``J = 1`` at the start); the ``reg`` term (keeps lengths near the net's) is compiled only when
``reg > 0``. Each evaluation costs one solve from the net and its adjoint; a failed solve
(``converged`` False) rejects the step, and repeated failures stop the run with
``result = RESULTS.not_converged``.
"""

from __future__ import annotations

import warnings

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from jaxdeploy import _validate as V
from jaxdeploy.design.problem import AbstractEvaluator, evaluator_record
from jaxdeploy.rods.gridshell.shell import Gridshell, check_net_on, check_shell, distance_to_surface, with_lengths
from jaxdeploy.rods.gridshell.shell import solve_gridshell as deploy

__all__ = ["GridshellEvaluator", "LengthCorrection", "correction_problem", "correct_lengths"]


def _iterations(eq):
    return eq.iterations


class GridshellEvaluator(AbstractEvaluator):
    """Deployed gridshell for the log length changes ``log_length/<element>`` (``p``; element
    order of ``shell.element_edges``): outputs ``mean_sq_distance`` (m^2, mean over nodes of
    the squared distance to ``surface``), ``rms_distance`` (m), ``mean_sq_log_length``
    (``mean(p^2)``) and ``nodes`` (n, 3) m. ``uv_guess``: surface coordinates to start each
    closest-point search from. No carry: every solve starts from the net's layout."""

    shell: Gridshell
    surface: eqx.Module
    uv_guess: jnp.ndarray
    keys: tuple = eqx.field(static=True)

    def __call__(self, values, carry):
        p = jnp.stack([values[k] for k in self.keys])
        eq = deploy(with_lengths(self.shell, jnp.asarray(self.shell.element_lengths) * jnp.exp(p)), stability=False)
        d2, _ = distance_to_surface(self.surface, eq.nodes, self.uv_guess, squared=True)
        msd = jnp.mean(d2)
        out = {"mean_sq_distance": msd, "rms_distance": jnp.sqrt(msd), "mean_sq_log_length": jnp.mean(p**2),
               "nodes": eq.nodes}
        return out, carry, evaluator_record(eq.converged, _iterations(eq), eq.residual)

    def check(self, space):
        missing = [k for k in self.keys if k not in space.keys]
        if missing:
            raise ValueError(f"gridshell evaluator reads {missing[:3]}{'...' if len(missing) > 3 else ''}, "
                             "which the design space lacks")

    def describe(self):
        import hashlib

        digest = hashlib.sha256(np.ascontiguousarray(np.asarray(self.shell.element_lengths, float)).tobytes())
        return {"kind": "gridshell", "n_elements": len(self.keys), "segments": int(self.shell.segments),
                "n_nodes": int(np.shape(self.uv_guess)[0]), "surface": type(self.surface).__name__,
                "effects": list(self.shell.model.effects), "element_lengths": digest.hexdigest()[:16]}

    def summary(self) -> dict:
        m = self.shell.model
        return {"evaluates": "the deployed gridshell (3D rods) and its distance to the target surface",
                "sizes": {"elements": len(self.keys), "nodes": int(np.shape(self.uv_guess)[0]),
                          "segments_per_element": int(self.shell.segments)},
                "effects": list(m.effects)}


def _keys(n):
    return tuple(f"log_length/e{i:05d}" for i in range(n))


def correction_problem(shell: Gridshell, net, surface, *, reg=0.0):
    """The correction design as a :class:`~jaxdeploy.design.problem.Problem` (module
    docstring) and the RMS distance (m) of the Chebyshev lengths, ``(problem, d0)``."""
    from jaxdeploy.design.objectives import Objective, OutputValue
    from jaxdeploy.design.params import DesignSpace, Param
    from jaxdeploy.design.problem import Problem

    V.nonnegative("reg", reg)
    check_shell(shell)
    check_net_on(net, surface)
    X0 = np.asarray(deploy(shell, stability=False).nodes)
    ref = np.concatenate([net.points, net.attach_point])
    refuv = np.concatenate([net.uv, net.attach_uv])
    uv_guess = jnp.asarray(refuv[np.argmin(((X0[:, None] - ref[None]) ** 2).sum(-1), axis=1)])
    keys = _keys(len(shell.element_lengths))
    ev = GridshellEvaluator(shell, surface, uv_guess, keys)
    d2, _ = distance_to_surface(surface, jnp.asarray(X0), uv_guess, squared=True)
    d0 = float(np.sqrt(np.mean(np.asarray(d2))))
    if not (np.isfinite(d0) and d0 > 0):
        raise ValueError(f"the Chebyshev gridshell's RMS distance to the surface must be finite and > 0, got {d0}")
    terms = {"distance": (1.0, OutputValue("mean_sq_distance", d0**2))}
    if reg > 0:
        terms["regularisation"] = (float(reg), OutputValue("mean_sq_log_length"))
    space = DesignSpace(tuple(Param(k, 0.0) for k in keys))
    return Problem(space, ev, Objective(terms)), d0


class LengthCorrection(eqx.Module):
    """Outcome of :func:`correct_lengths`: ``lengths`` (m, one per element), RMS distances to
    the surface ``rms_distance_before`` (the Chebyshev lengths) and ``rms_distance_after`` (m),
    ``iterations``, ``result`` (:class:`jaxdeploy.results.RESULTS`: ``successful`` when every
    iteration's solve converged, whether the run stopped converged or used its iterations;
    ``not_converged`` when repeated failed solves stopped it), ``status`` (the optimiser's stop
    status), ``seconds_per_iteration`` (median wall time of an iteration, compilation excluded),
    ``history`` (RMS distance in m after each accepted iteration, the start first) and
    ``design`` (the :class:`~jaxdeploy.design.result.DesignResult`)."""

    lengths: np.ndarray
    rms_distance_before: float
    rms_distance_after: float
    iterations: int
    result: object
    status: str
    seconds_per_iteration: float
    history: tuple
    design: object

    @property
    def converged(self) -> bool:
        """Derived from :attr:`result` (``successful``)."""
        from jaxdeploy.results import RESULTS

        return self.result == RESULTS.successful


def correct_lengths(shell: Gridshell, net, surface, *, iterations=10, method="lbfgs", learning_rate=2e-3, reg=0.0,
                    progress=False, throw=False) -> LengthCorrection:
    """Optimise the element lengths (module docstring) for at most ``iterations`` iterations of
    ``method`` (``"lbfgs"``, default, or ``"adam"`` with ``learning_rate`` in ``p``). Returns a
    :class:`LengthCorrection` (RMS distances in m, before = the Chebyshev lengths); ``throw``:
    raise when the run failed instead of returning ``result = not_converged``."""
    from jaxdeploy.design.optimize import optimize
    from jaxdeploy.results import RESULTS

    if isinstance(iterations, bool) or not isinstance(iterations, int) or iterations < 1:
        raise ValueError(f"iterations must be an integer >= 1, got {iterations!r}")
    V.positive("learning_rate", learning_rate)
    V.nonnegative("reg", reg)
    if method not in ("lbfgs", "adam"):
        raise ValueError(f"method must be 'lbfgs' or 'adam', got {method!r}")
    prob, d0 = correction_problem(shell, net, surface, reg=reg)
    res = optimize(prob, method=method, steps=iterations, learning_rate=learning_rate if method == "adam" else None,
                   progress=progress, gtol=0.0, keep_outputs=False)
    keys = prob.evaluator.keys
    p = np.asarray([res.values[k] for k in keys])
    acc = np.asarray(res.history["accepted"], bool)
    rms = d0 * np.sqrt(np.maximum(np.asarray(res.history["term/distance"], float), 0.0))
    hist = tuple(float(x) for x in rms[acc])
    t = np.diff(np.asarray(res.history["time"], float))
    failed = res.status == "failed"
    if throw and failed:
        raise RuntimeError(f"correct_lengths: {RESULTS[RESULTS.not_converged]} (status 'failed' after "
                           f"{res.iterations} iterations)")
    return LengthCorrection(
        lengths=np.asarray(shell.element_lengths) * np.exp(p), rms_distance_before=float(rms[0]),
        rms_distance_after=float(rms[-1]), iterations=int(res.iterations),
        result=RESULTS.not_converged if failed else RESULTS.successful, status=res.status,
        seconds_per_iteration=float(np.median(t[1:])) if t.size > 1 else float(t[0]) if t.size else float("nan"),
        history=hist, design=res)


def __getattr__(name):
    if name == "CorrectionResult":
        warnings.warn("CorrectionResult is deprecated: correct_lengths returns a LengthCorrection (its 'converged' "
                      "is derived from a RESULTS member, 'result')", DeprecationWarning, stacklevel=2)
        return LengthCorrection
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
