"""Bulge propagation: the Maxwell construction with and without an inextensible shell.

Along the uniform closed-end path the propagation pressure ``P_p`` is where an unbulged
state ``u`` and a bulged state ``b`` coexist at one pressure with equal grand potential
``g = w - p v / 2`` (``docs/theory/bulging.md#maxwell``; Chater & Hutchinson, J. Appl. Mech. 51, 269, 1984).
Equal ``g`` is equivalent to the equal-area rule ``P_p (v_b - v_u) = int_{v_u}^{v_b} P dv``
(Jones et al., PRL 130, 128201, 2023, Eq. 1) because ``dw = p dv / 2`` along the path. Everything is dimensionless
(``p = P R / (mu H)``, ``v = l1^2 l2``; see :mod:`jaxdeploy.physics.tube`).

The construction is solved as one scalar root in the pressure ``pp``: for each trial ``pp``
the unbulged hoop stretch is the root of ``p(l1) = pp`` on the rising branch ``(1, l1_m]``
and the bulged one on the stiffening branch ``[l1_valley, l1_lock)``; the residual
``H(pp) = g_u(pp) - g_b(pp)`` is monotone (``dH/dpp = (v_b - v_u)/2 > 0``). Every root is an
optimistix bisection in a guaranteed bracket (see :mod:`jaxdeploy._roots`), so results are at
machine precision, never NaN, and differentiable by the implicit function theorem (first
derivatives: ``grad``, ``jacfwd``; second derivatives are not supported).

Shell of radius ``R_s`` (``l_s = R_s / R``), two readings (``docs/theory/bulging.md#shell-readings``):

* ``"sliding"`` (default, reading a): in the bulged phase the core fills the shell,
  ``l1 = l_s``, and slides axially without friction; its axial stretch follows the core's
  own axial balance at the current pressure, ``dw/dl2 (l_s, l2) = pp l_s^2 / 2`` (closed
  ends), i.e. the bulged phase minimises ``g`` over ``l2`` at ``l1 = l_s``. This is the
  energy-consistent coexistence for a frictionless inextensible shell, hence the default.
* ``"wall"`` (reading b, the paper's wording): ``P(V)`` is a vertical wall at the volume
  ``V_b*`` where the uniform core first fills the shell; the bulged state is the free
  uniform state at ``l1 = l_s``. It gives a slightly higher ``P_p`` (a smaller drop).

Regimes (:data:`REGIMES`; no NaN is ever returned):

* ``BULGING``: free core with a propagating bulge.
* ``NO_PEAK``: ``p(l1)`` is monotone (Gent with ``Jm`` below about 18): no instability;
  ``p_peak = p_prop = inf``, ``drop = 0`` (free core); with a shell the core can reach
  (``l_s`` below the locking stretch) ``p_prop = p(l_s)``, its filling pressure.
* ``NO_PROPAGATION``: a peak but no stiffening branch (neo-Hookean): the Maxwell line goes to
  ``p = 0`` with ``v_b -> inf``; ``p_prop = 0``, ``drop = 1``, bulged stretches ``inf``.
* ``SHELL_BELOW_PEAK``: ``l_s <= l1_m``: the core fills the shell before the peak, there is no
  instability and no drop: ``drop = 0`` and ``p_prop = p(l_s)`` (the filling pressure, which
  tends to ``p_m`` as ``l_s -> l1_m``, so ``p_prop`` is continuous across the threshold).
* ``SHELL_INACTIVE``: ``l_s >=`` the free bulged hoop stretch: the shell never acts; results
  are the free core's.
* ``SHELL_ACTIVE``: the shell sets the bulged state.

Accuracy knobs: ``n_grid`` (scan that brackets the extrema of ``p(l1)``; extrema closer than a
cell are missed) and ``rtol``/``atol`` (bisection interval of every root; default 1e-13, floored
at 8 machine epsilons of the dtype). ``benchmarks/bench_bulging.py`` charts what each costs.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from jaxdeploy import _validate
from jaxdeploy.results import RESULTS, from_regime, is_successful, raise_if_failed
from jaxdeploy._roots import bracketed_root, default_tolerances, hybrid_root, shrink
from jaxdeploy.physics.tube import Tube, axial_stretch, energy, extrema, pressure, pressure_scale

__all__ = ["SHELL_MODELS", "DEFAULT_SHELL_MODEL", "REGIMES", "BulgeResult", "check_inputs",
           "contact_axial_stretch", "maxwell", "bulge", "master_curve"]

SHELL_MODELS = ("sliding", "wall")
DEFAULT_SHELL_MODEL = "sliding"
REGIMES = ("BULGING", "NO_PEAK", "NO_PROPAGATION", "SHELL_BELOW_PEAK", "SHELL_INACTIVE", "SHELL_ACTIVE")
BULGING, NO_PEAK, NO_PROPAGATION, SHELL_BELOW_PEAK, SHELL_INACTIVE, SHELL_ACTIVE = range(6)


class BulgeResult(eqx.Module):
    """Outcome of a Maxwell construction; pressures dimensionless (units of ``mu H / R``).

    ``lambda_peak, p_peak``: the pressure maximum of the free uniform path.
    ``p_prop``: propagation (plateau) pressure. ``drop = (p_peak - p_prop) / p_peak``.
    ``lambda_unbulged_*`` and ``lambda_bulge_*``: hoop and axial stretches of the coexisting
    phases; ``v_unbulged``, ``v_bulge``: their volumes per reference length ``l1^2 l2``.
    ``regime``: index into :data:`REGIMES` (which sentinel conventions apply).
    ``result``: a :class:`jaxdeploy.results.RESULTS` member, the regime's member when every
    root polish converged, else ``RESULTS.not_converged``; ``converged`` is derived from it.
    """

    lambda_peak: jax.Array
    p_peak: jax.Array
    p_prop: jax.Array
    drop: jax.Array
    lambda_unbulged_hoop: jax.Array
    lambda_unbulged_axial: jax.Array
    lambda_bulge_hoop: jax.Array
    lambda_bulge_axial: jax.Array
    v_unbulged: jax.Array
    v_bulge: jax.Array
    regime: jax.Array
    result: RESULTS

    @property
    def converged(self) -> jax.Array:
        """Boolean array: every root polish converged (derived from ``result``)."""
        return is_successful(self.result)

    def regime_name(self):
        """Regime names (a str, or a list for batched results)."""
        codes = np.asarray(self.regime)
        if codes.ndim == 0:
            return REGIMES[int(codes)]
        return [REGIMES[int(c)] for c in codes.ravel()]

    def in_si(self, tube: Tube) -> dict:
        """``p_peak`` and ``p_prop`` in Pa for ``tube`` (``p * mu H / R``)."""
        scale = pressure_scale(tube)
        return dict(p_peak_pa=self.p_peak * scale, p_prop_pa=self.p_prop * scale)


# --- residuals (module-level so compiled solves are cached across calls) ---------------


def _pressure_residual(l1, args):
    tube, pp = args
    return pressure(tube, l1) - pp


def _g(tube, l1, l2, pp):
    return energy(tube, l1, l2) - 0.5 * pp * l1**2 * l2


def _axial_balance_residual(l2, args):
    tube, ls, pp = args
    return jax.grad(_g, argnums=2)(tube, ls, l2, pp)


class _Branches(eqx.Module):
    """Brackets of the rising and stiffening branches and the root tolerances."""

    tube: Tube
    l1_peak: jax.Array
    l1_valley: jax.Array
    l1_top: jax.Array
    rtol: float = eqx.field(static=True)
    atol: float = eqx.field(static=True)
    hybrid: bool = eqx.field(static=True, default=False)

    def _root(self, fn, args, lower, upper):
        if self.hybrid:
            return hybrid_root(fn, args, lower, upper), jnp.array(True)
        return bracketed_root(fn, args, lower, upper, rtol=self.rtol, atol=self.atol)

    def fast(self):
        """The same branches solved by :func:`~jaxdeploy._roots.hybrid_root` (no adjoint).

        Inside the Maxwell residuals both phases are stationary points of ``g`` and enter
        through ``lax.stop_gradient``, so they need neither an adjoint nor more than the
        accuracy that a fixed-cost safeguarded Newton delivers (machine precision away from
        double roots; an error ``d`` changes ``g`` by only ``O(d^2)``). Reported stretches are
        re-solved with the differentiable bisection at full tolerance.
        """
        return _Branches(self.tube, self.l1_peak, self.l1_valley, self.l1_top, self.rtol, self.atol, True)

    def rising(self, pp):
        return self._root(_pressure_residual, (self.tube, pp), 1.0, self.l1_peak)

    def stiffening(self, pp):
        return self._root(_pressure_residual, (self.tube, pp), self.l1_valley, self.l1_top)

    def shell_axial(self, ls, pp):
        """Axial stretch of the shell-constrained phase (``l1 = ls``) at pressure ``pp``."""
        if self.tube.end_condition == "fixed_stretch":
            return jnp.asarray(self.tube.axial_stretch, ls.dtype), jnp.array(True)
        lo = ls**-0.5 * 0.5
        limit = self.tube.material.i1_limit
        if isinstance(limit, float) and limit == float("inf"):
            hi = 4.0 * self.l1_top
        else:
            # I1(ls, l2) = limit solved for x = l2^2: x^2 - (limit - ls^2) x + ls^-2 = 0.
            c = limit - ls**2
            x = 0.5 * (c + jnp.sqrt(jnp.maximum(c**2 - 4.0 / ls**2, 0.0)))
            hi = jnp.sqrt(x) * shrink(ls.dtype, 1e-12)
        return self._root(_axial_balance_residual, (self.tube, ls, pp), lo, hi)


# In each residual the phases' stretches enter through ``lax.stop_gradient``: both phases are
# stationary points of ``g`` (hoop and axial balance), so by the envelope theorem the first
# derivatives of the residual with respect to ``pp`` and to every parameter are exactly the
# partial ones at fixed stretches. This keeps the traced program small (no derivative of the
# inner root finds is traced) while the implicit adjoint of the outer root stays exact. The
# price: exact to first order only (grad, jacfwd, jvp), not for second derivatives.
_sg = jax.lax.stop_gradient


def _scaled_difference(tube, lu, l2u, lb, l2b, pp):
    """``(g_u - g_b) / (1 + w_b)``: the same root, with rounding noise at machine epsilon.

    The bulged phase's wall energy ``w_b`` reaches ``O(Jm)`` and ``g_b = w_b - pp v_b / 2`` is a
    difference of two such terms; unscaled, its rounding noise would exceed the absolute
    residual tolerance of the bisection's termination test. A positive factor
    (stop-gradient'ed) leaves the root and the implicit derivative ``-H_theta / H_pp`` unchanged.
    """
    w_b = energy(tube, lb, l2b)
    return (_g(tube, lu, l2u, pp) - _g(tube, lb, l2b, pp)) / _sg(1.0 + jnp.abs(w_b))


def _free_residual(pp, br: _Branches):
    lu, _ = _sg(br).fast().rising(_sg(pp))
    lb, _ = _sg(br).fast().stiffening(_sg(pp))
    t = br.tube
    return _scaled_difference(t, lu, axial_stretch(t, lu), lb, axial_stretch(t, lb), pp)


def _sliding_residual(pp, args):
    br, ls = args
    lu, _ = _sg(br).fast().rising(_sg(pp))
    l2s, _ = _sg(br).fast().shell_axial(_sg(ls), _sg(pp))
    t = br.tube
    return _scaled_difference(t, lu, axial_stretch(t, lu), ls, l2s, pp)


def _wall_residual(pp, args):
    br, ls = args
    lu, _ = _sg(br).fast().rising(_sg(pp))
    t = br.tube
    return _scaled_difference(t, lu, axial_stretch(t, lu), ls, axial_stretch(t, ls), pp)


# --- the construction ----------------------------------------------------------------


def _free(tube: Tube, n_grid, rtol, atol):
    ext = extrema(tube, n_grid=n_grid, rtol=rtol, atol=atol)
    dtype = ext.l1_max.dtype
    rtol, atol = default_tolerances(dtype, rtol, atol)
    top = jnp.where(ext.has_valley, ext.l1_max * shrink(dtype, 1e-9), ext.l1_max)
    br = _Branches(tube, ext.lambda_peak, ext.lambda_valley, top, rtol, atol)
    ok_ext = ext.converged
    bulging = ext.has_peak & ext.has_valley
    # Outer bracket: [p_valley, min(p_peak, p(top))]; a dummy finite bracket when not bulging.
    p_hi = jnp.minimum(ext.p_peak, pressure(tube, top))
    lo = jnp.where(bulging, ext.p_valley, 0.25)
    hi = jnp.where(bulging, p_hi, 0.5)
    pp, ok = bracketed_root(_free_residual, br, lo, hi, rtol=rtol, atol=atol)
    lu, ok_u = br.rising(pp)
    lb, ok_b = br.stiffening(pp)
    l2u, l2b = axial_stretch(tube, lu), axial_stretch(tube, lb)
    inf = jnp.asarray(jnp.inf, dtype)
    one = jnp.ones((), dtype)
    regime = jnp.where(~ext.has_peak, NO_PEAK, jnp.where(~ext.has_valley, NO_PROPAGATION, BULGING))
    p_peak = jnp.where(ext.has_peak, ext.p_peak, inf)
    l_peak = jnp.where(ext.has_peak, ext.lambda_peak, inf)
    p_prop = jnp.where(regime == BULGING, pp, jnp.where(regime == NO_PEAK, inf, 0.0))
    drop = jnp.where(regime == BULGING, (ext.p_peak - pp) / ext.p_peak, jnp.where(regime == NO_PEAK, 0.0, 1.0))
    b = regime == BULGING
    result = BulgeResult(
        lambda_peak=l_peak,
        p_peak=p_peak,
        p_prop=p_prop,
        drop=drop,
        lambda_unbulged_hoop=jnp.where(b, lu, one),
        lambda_unbulged_axial=jnp.where(b, l2u, one),
        lambda_bulge_hoop=jnp.where(b, lb, inf),
        lambda_bulge_axial=jnp.where(b, l2b, inf),
        v_unbulged=jnp.where(b, lu**2 * l2u, one),
        v_bulge=jnp.where(b, lb**2 * l2b, inf),
        regime=regime,
        result=from_regime(regime, ok_ext & (~b | (ok & ok_u & ok_b))),
    )
    return result, br, ext


def _shelled(tube, free: BulgeResult, br: _Branches, ext, ls, shell_model):
    dtype = br.l1_top.dtype
    has_peak = ext.has_peak
    below = ~has_peak | (ls <= ext.lambda_peak)
    inactive = has_peak & ~below & (ls >= free.lambda_bulge_hoop)
    active = has_peak & ~below & ~inactive
    # Safe stand-in for the discarded branches (finite values and gradients there).
    far = jnp.where(ext.has_valley, free.lambda_bulge_hoop, 2.0 * ext.lambda_peak)
    ls_safe = jnp.where(active, ls, 0.5 * (ext.lambda_peak + far))
    residual = _sliding_residual if shell_model == "sliding" else _wall_residual
    lo = jnp.zeros((), dtype)
    hi = jnp.where(has_peak, ext.p_peak, 1.0)
    pp, ok = bracketed_root(residual, (br, ls_safe), lo, hi, rtol=br.rtol, atol=br.atol)
    lu, ok_u = br.rising(pp)
    l2u = axial_stretch(tube, lu)
    if shell_model == "sliding":
        l2b, ok_b = br.shell_axial(ls_safe, pp)
    else:
        l2b, ok_b = axial_stretch(tube, ls_safe), jnp.array(True)
    # Below the peak: the uniform core fills the shell at p(l_s); no instability. Without a
    # peak, a shell beyond the locking stretch is never reached: the free result stands.
    fills = below & (ls < ext.l1_max)
    ls_below = jnp.where(fills, ls, 1.0 + 0.5 * (jnp.minimum(ext.lambda_peak, ext.l1_max) - 1.0))
    l2_below = axial_stretch(tube, ls_below)
    p_below = pressure(tube, ls_below)
    inactive = inactive | (below & ~fills)

    def pick(active_value, inactive_value, below_value):
        return jnp.where(active, active_value, jnp.where(inactive, inactive_value, below_value))

    p_peak_for_drop = jnp.where(has_peak, ext.p_peak, 1.0)
    regime = jnp.where(
        ~has_peak, NO_PEAK, jnp.where(below, SHELL_BELOW_PEAK, jnp.where(inactive, SHELL_INACTIVE, SHELL_ACTIVE))
    )
    return BulgeResult(
        lambda_peak=free.lambda_peak,
        p_peak=free.p_peak,
        p_prop=pick(pp, free.p_prop, p_below),
        drop=pick((ext.p_peak - pp) / p_peak_for_drop, free.drop, jnp.zeros((), dtype)),
        lambda_unbulged_hoop=pick(lu, free.lambda_unbulged_hoop, ls_below),
        lambda_unbulged_axial=pick(l2u, free.lambda_unbulged_axial, l2_below),
        lambda_bulge_hoop=pick(ls_safe, free.lambda_bulge_hoop, ls_below),
        lambda_bulge_axial=pick(l2b, free.lambda_bulge_axial, l2_below),
        v_unbulged=pick(lu**2 * l2u, free.v_unbulged, ls_below**2 * l2_below),
        v_bulge=pick(ls_safe**2 * l2b, free.v_bulge, ls_below**2 * l2_below),
        regime=regime,
        result=from_regime(regime, free.converged & (~active | (ok & ok_u & ok_b))),
    )


@eqx.filter_jit
def _construct(tube, shell_ratios, shell_model, n_grid, rtol, atol):
    free, br, ext = _free(tube, n_grid, rtol, atol)
    if shell_ratios is None:
        return free, None
    shells = jax.vmap(lambda ls: _shelled(tube, free, br, ext, ls, shell_model))(shell_ratios)
    return free, shells


def check_inputs(tube, shell_ratios, shell_model=DEFAULT_SHELL_MODEL, n_grid=256):
    """Validate the inputs of :func:`maxwell` eagerly (``ValueError`` naming the field) and return
    the shell ratios as a strongly typed 1-D array (or None). Callers that run a cached compiled
    construction (the command line) call it first, since validation inside a trace runs only once."""
    _check(tube, shell_model, n_grid)
    if shell_ratios is None:
        return None
    _validate.finite("shell_ratio", shell_ratios)
    _validate.greater_than("shell_ratio", shell_ratios, 1.0, "1 (R_s must exceed R)")
    if isinstance(shell_ratios, jax.core.Tracer):
        shell_ratios = jnp.atleast_1d(_as_arrays(jnp.asarray(shell_ratios)))
    else:  # converted on the host: no conversion program to compile before a cached kernel runs
        host = np.asarray(shell_ratios)
        dtype = host.dtype if np.issubdtype(host.dtype, np.floating) else jnp.result_type(float)
        shell_ratios = jax.device_put(np.atleast_1d(host).astype(dtype))
    if shell_ratios.ndim != 1:
        raise ValueError(f"shell_ratio must be a scalar or 1-D array, got shape {shell_ratios.shape}")
    return shell_ratios


def _check(tube, shell_model, n_grid):
    if not isinstance(tube, Tube):
        raise ValueError(f"tube must be a jaxdeploy.physics.tube.Tube, got {type(tube).__name__}")
    _validate.one_of("shell_model", shell_model, SHELL_MODELS)
    if tube.end_condition == "zero_axial_force":
        raise ValueError(
            "end_condition must be 'closed' or 'fixed_stretch' for a Maxwell construction, got "
            "'zero_axial_force' (the axial load then follows the state and has no potential)"
        )
    if not (isinstance(n_grid, int) and n_grid >= 8):
        raise ValueError(f"n_grid must be an integer >= 8, got {n_grid!r}")


def _as_arrays(tree):
    """Leaves as JAX float arrays (Python floats would be static under filter_jit and recompile)."""

    def convert(x):
        # Strongly typed (not weak) so Python floats and NumPy scalars share one compiled program.
        dtype = jnp.result_type(x) if jnp.issubdtype(jnp.result_type(x), jnp.floating) else jnp.result_type(float)
        return jnp.asarray(x, dtype=dtype)

    return jax.tree_util.tree_map(convert, tree)


def contact_axial_stretch(tube: Tube, shell_ratio, p, *, rtol=None, atol=None):
    """Axial stretch of a core that fills its shell (``l1 = R_s/R``) at dimensionless pressure ``p``.

    Sliding reading: the root of ``dw/dl2 (l_s, l2) = p l_s^2 / 2`` (closed ends; the fixed
    stretch for ``fixed_stretch``). The contact branch's volume is ``v = l_s^2 l2``.
    """
    from jaxdeploy.physics.tube import stretch_limit

    ls = jnp.asarray(shell_ratio, jnp.result_type(float))
    rtol, atol = default_tolerances(ls.dtype, rtol, atol)
    br = _Branches(tube, ls, ls, stretch_limit(tube), rtol, atol)
    l2, _ = br.shell_axial(ls, jnp.asarray(p, ls.dtype))
    return l2


def maxwell(
    tube: Tube,
    shell_ratios=None,
    *,
    shell_model: str = DEFAULT_SHELL_MODEL,
    n_grid: int = 256,
    rtol: float | None = None,
    atol: float | None = None,
    throw: bool = False,
):
    """Free and shelled Maxwell constructions in one compiled call.

    ``shell_ratios``: ``None`` or a 1-D array of ``R_s / R`` (each > 1). Returns
    ``(free, shells)``: two :class:`BulgeResult`, ``shells`` batched over the ratios (or None).
    The free construction is computed once and shared by all shells; a 1,000-point master
    curve is one jitted call. New values of any argument reuse the compiled code (the
    structure, ``shell_model``, ``n_grid`` and tolerances are the only static inputs).
    ``throw``: raise if a root polish failed (default: report it in ``result``).
    """
    shell_ratios = check_inputs(tube, shell_ratios, shell_model, n_grid)
    free, shells = _construct(_as_arrays(tube), shell_ratios, shell_model, n_grid, rtol, atol)
    free = raise_if_failed(free, free.result, throw, "maxwell (free construction)")
    if shells is not None:
        shells = raise_if_failed(shells, shells.result, throw, "maxwell (shelled construction)")
    return free, shells


def bulge(
    tube: Tube,
    shell_ratio=None,
    *,
    shell_model: str = DEFAULT_SHELL_MODEL,
    n_grid: int = 256,
    rtol: float | None = None,
    atol: float | None = None,
    throw: bool = False,
) -> BulgeResult:
    """Maxwell construction for one tube: free when ``shell_ratio`` is None, else one shell.

    ``shell_ratio = R_s / R`` (> 1). Differentiable (``jax.grad``/``jacfwd``) with respect to
    the shell ratio and every material and geometric parameter; vmappable over both.
    """
    if shell_ratio is None:
        return maxwell(tube, None, shell_model=shell_model, n_grid=n_grid, rtol=rtol, atol=atol, throw=throw)[0]
    scalar = jnp.ndim(shell_ratio) == 0
    _, shells = maxwell(
        tube,
        jnp.reshape(_as_arrays(shell_ratio), (-1,)),
        shell_model=shell_model,
        n_grid=n_grid,
        rtol=rtol,
        atol=atol,
        throw=throw,
    )
    if scalar:
        return jax.tree_util.tree_map(lambda x: x[0], shells)
    return shells


def master_curve(tube: Tube, shell_ratios, *, shell_model: str = DEFAULT_SHELL_MODEL, **knobs):
    """Pressure drop ``(P_m - P_p) / P_m`` against ``R_s / R`` (Fig. 2c analogue): a 1-D array."""
    _, shells = maxwell(tube, shell_ratios, shell_model=shell_model, **knobs)
    return shells.drop
