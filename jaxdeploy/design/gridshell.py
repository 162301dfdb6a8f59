"""Correction design of a gridshell beyond the Chebyshev lengths: element
lengths ``L = L_cheb exp(p)`` optimised with Adam (optax) so that the deployed rods lie closer
to the target surface; gradients by the implicit adjoint of the equilibrium solve.

Objective: ``J(p) = mean_k d_k^2`` (m^2) over every rod node, ``d_k`` its distance to the
target (closest-point Newton, differentiable by the implicit function theorem), plus
``reg * mean(p^2)`` (keeps lengths near the net's). Each iteration costs one solve and its
adjoint; a failed solve (``converged`` False) stops the loop and is reported.
"""

from __future__ import annotations

import time

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optax

from jaxdeploy import _validate as V
from jaxdeploy.rods.gridshell.shell import Gridshell, check_net_on, check_shell, distance_to_surface, with_lengths
from jaxdeploy.rods.gridshell.shell import solve_gridshell as deploy

__all__ = ["CorrectionResult", "correct_lengths"]


class CorrectionResult(eqx.Module):
    lengths: np.ndarray
    rms_distance_before: float
    rms_distance_after: float
    iterations: int
    converged: bool
    seconds_per_iteration: float
    history: tuple


def _objective(p, shell, surface, uv_guess, reg):
    L0 = jnp.asarray(shell.element_lengths)
    eq = deploy(with_lengths(shell, L0 * jnp.exp(p)), stability=False)
    d2, _ = distance_to_surface(surface, eq.nodes, jax.lax.stop_gradient(uv_guess), squared=True)
    return jnp.mean(d2) + reg * jnp.mean(p**2), (eq.converged, jnp.sqrt(jnp.mean(d2)))


_value_and_grad = eqx.filter_jit(jax.value_and_grad(_objective, has_aux=True))


def correct_lengths(shell: Gridshell, net, surface, *, iterations=10, learning_rate=2e-3, reg=0.0):
    """Optimise the element lengths (module docstring). Returns a :class:`CorrectionResult`
    (RMS distances in m, before = the Chebyshev lengths)."""
    if isinstance(iterations, bool) or not isinstance(iterations, int) or iterations < 1:
        raise ValueError(f"iterations must be an integer >= 1, got {iterations!r}")
    V.positive("learning_rate", learning_rate)
    V.nonnegative("reg", reg)
    check_shell(shell)
    check_net_on(net, surface)
    X0 = np.asarray(deploy(shell, stability=False).nodes)
    ref = np.concatenate([net.points, net.attach_point])
    refuv = np.concatenate([net.uv, net.attach_uv])
    uv_guess = jnp.asarray(refuv[np.argmin(((X0[:, None] - ref[None]) ** 2).sum(-1), axis=1)])
    opt = optax.adam(learning_rate)
    p = jnp.zeros(len(shell.element_lengths))
    state = opt.init(p)
    hist = []
    best = (np.inf, p)
    ok = True
    t_iter = []
    for _ in range(iterations + 1):
        t0 = time.perf_counter()
        (J, (conv, rms)), g = _value_and_grad(p, shell, surface, uv_guess, reg)
        jax.block_until_ready(g)
        t_iter.append(time.perf_counter() - t0)
        if not bool(conv) or not bool(jnp.all(jnp.isfinite(g))):
            ok = False
            break
        hist.append(float(rms))
        if float(rms) < best[0]:
            best = (float(rms), p)
        with jax.numpy_dtype_promotion("standard"):  # optax is not strict-promotion safe (see design.optimize)
            upd, state = opt.update(g, state)
            p = optax.apply_updates(p, upd)
    return CorrectionResult(
        lengths=np.asarray(jnp.asarray(shell.element_lengths) * jnp.exp(best[1])),
        rms_distance_before=hist[0] if hist else float("nan"), rms_distance_after=best[0],
        iterations=len(hist) - 1, converged=ok,
        seconds_per_iteration=float(np.median(t_iter[1:])) if len(t_iter) > 1 else float("nan"),
        history=tuple(hist),
    )
