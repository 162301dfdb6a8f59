"""Thin-walled hyperelastic tube: uniform inflation states ``l2(l1)``, ``P(l1)``, ``v(l1)`` and the peak.

A tube of reference mid-surface radius ``R`` (m), wall thickness ``H`` (m), length ``L`` (m)
and membrane material ``W(l1, l2)`` (Pa) is inflated uniformly: hoop stretch ``l1 = r / R``,
axial stretch ``l2 = ell / L``. With ``W_i = dW/dl_i`` (``docs/theory/materials-and-tubes.md#tube-balances``):

* hoop (Laplace) balance ``P = H W_1 / (R l1 l2)``;
* axial balance ``2 pi R H W_2 = F + pi R^2 l1^2 P``.

End conditions (``end_condition``):

* ``"closed"`` (default, the experiment): closed, axially free ends, ``F = 0``, hence
  ``2 l2 W_2 = l1 W_1``; for ``W = W(I1)`` solved in closed form by
  ``l2^2 = (l1^2 + sqrt(l1^4 + 8 / l1^2)) / 4``, otherwise by a Newton root find;
* ``"zero_axial_force"``: no axial wall force, ``W_2 = 0`` (``l2 = l1^-1/2`` for ``W(I1)``);
* ``"fixed_stretch"``: ``l2 = axial_stretch`` held fixed.

All state functions are dimensionless: pressure ``p = P R / (mu H) = w_1 / (l1 l2)`` with
``w = W / mu``; volume per reference length ``v = V / (pi R^2 L) = l1^2 l2``; grand potential
per reference wall volume ``g = w - p v / 2`` (the wall energy minus the pressure work,
``2 pi R H mu g`` per unit reference length). Multiply by :func:`pressure_scale` (``mu H / R``,
Pa) and ``pi R^2 L`` (m^3) for SI values.
"""

from __future__ import annotations

import warnings
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from jaxdeploy import _validate
from jaxdeploy.results import RESULTS, from_optimistix, is_successful, raise_if_failed, where
from jaxdeploy._roots import bracketed_root, default_tolerances, shrink
from jaxdeploy.physics.materials import Material, latex

__all__ = ["END_CONDITIONS", "THIN_WALL_WARN", "THIN_WALL_MAX", "Tube", "pressure_scale", "volume_scale",
           "axial_stretch", "pressure", "pressure_slope", "volume", "energy", "grand_potential", "state",
           "stretch_limit", "Extrema", "extrema", "uniform_path"]

END_CONDITIONS = ("closed", "zero_axial_force", "fixed_stretch")

#: ``H/R`` from which the thin-wall assumption is flagged with a warning.
THIN_WALL_WARN = 0.1
#: ``H/R`` at and above which the thin-wall model is refused.
THIN_WALL_MAX = 0.5


class Tube(eqx.Module):
    """A thin-walled tube: ``R`` (mid-surface radius, m), ``H`` (wall thickness, m), ``L`` (m).

    ``material`` is any :class:`~jaxdeploy.physics.materials.Material` (default: the latex Gent core).
    ``end_condition`` is static: one of :data:`END_CONDITIONS`.
    """

    radius: jax.Array | float = 1.0
    thickness: jax.Array | float = 0.05
    length: jax.Array | float = 1.0
    material: Material = eqx.field(default_factory=latex)
    end_condition: str = eqx.field(default="closed", static=True)
    axial_stretch: jax.Array | float = 1.0

    def __check_init__(self):
        _validate.positive("R", self.radius)
        _validate.positive("H", self.thickness)
        _validate.positive("L", self.length)
        _validate.one_of("end_condition", self.end_condition, END_CONDITIONS)
        _validate.positive("axial_stretch", self.axial_stretch)
        if not isinstance(self.material, Material):
            raise ValueError(f"material must be a jaxdeploy Material, got {self.material!r}")
        if _validate.is_concrete((self.radius, self.thickness)):
            ratio = np.asarray(self.thickness, float) / np.asarray(self.radius, float)
            if bool(np.any(ratio >= THIN_WALL_MAX)):
                raise ValueError(
                    f"H/R must be < {THIN_WALL_MAX} (thin-wall membrane model), got {ratio.tolist()}"
                )
            if bool(np.any(ratio >= THIN_WALL_WARN)):
                warnings.warn(
                    f"H/R = {ratio.tolist()} >= {THIN_WALL_WARN}: the thin-wall membrane model loses "
                    "accuracy for thick walls",
                    stacklevel=3,
                )

    @property
    def thickness_ratio(self):
        """``H / R``."""
        return self.thickness / self.radius


def pressure_scale(tube: Tube):
    """``mu H / R`` in Pa: multiply a dimensionless pressure ``p`` by this for ``P``."""
    return tube.material.mu * tube.thickness / tube.radius


def volume_scale(tube: Tube):
    """``pi R^2 L`` in m^3: multiply a dimensionless volume ``v`` by this for ``V``."""
    return jnp.pi * tube.radius**2 * tube.length


def _w(tube: Tube, l1, l2):
    return tube.material.energy(l1, l2) / tube.material.mu


def _axial_residual(l2, args):
    tube, l1 = args
    w1, w2 = jax.grad(_w, argnums=(1, 2))(tube, l1, l2)
    if tube.end_condition == "closed":
        return 2.0 * l2 * w2 - l1 * w1
    return w2  # zero_axial_force


def axial_stretch(tube: Tube, l1, *, rtol=None, atol=None, throw: bool = False, with_result: bool = False):
    """Axial stretch ``l2`` of the uniform state at hoop stretch ``l1`` under the end condition.

    Closed form for ``W(I1)`` materials with closed ends and for a fixed stretch; otherwise an
    ``optimistix.Newton`` root of the axial balance, whose outcome is kept: ``throw=True``
    raises if it failed, ``with_result=True`` returns ``(l2, result)`` with a
    :class:`jaxdeploy.results.RESULTS` member (``successful`` for the closed forms).
    """
    l1 = jnp.asarray(l1)
    if not jnp.issubdtype(l1.dtype, jnp.floating):
        l1 = l1.astype(jnp.result_type(float))
    exact = RESULTS.successful
    if tube.end_condition == "fixed_stretch":
        l2 = jnp.broadcast_to(jnp.asarray(tube.axial_stretch, l1.dtype), l1.shape)
        return (l2, exact) if with_result else l2
    if tube.end_condition == "closed":
        guess = jnp.sqrt(0.25 * (l1**2 + jnp.sqrt(l1**4 + 8.0 / l1**2)))
    else:
        guess = l1**-0.5
    if tube.material.i1_only:  # closed form for both end conditions
        return (guess, exact) if with_result else guess
    import optimistix as optx  # Newton for the general (non-I1) end condition, imported on use

    rtol, atol = default_tolerances(l1.dtype, rtol, atol)
    sol = optx.root_find(
        _axial_residual, optx.Newton(rtol=rtol, atol=atol), guess, (tube, l1), max_steps=64, throw=False
    )
    result = from_optimistix(sol.result)
    l2 = raise_if_failed(sol.value, result, throw, "axial_stretch")
    return (l2, result) if with_result else l2


def pressure(tube: Tube, l1):
    """Dimensionless pressure ``p = P R / (mu H) = w_1 / (l1 l2)`` of the uniform state."""
    l2 = axial_stretch(tube, l1)
    w1 = jax.grad(_w, argnums=1)(tube, l1, l2)
    return w1 / (l1 * l2)


def pressure_slope(tube: Tube, l1):
    """``dp/dl1`` along the uniform path (autodiff through the end condition)."""
    return jax.grad(pressure, argnums=1)(tube, l1)


def volume(tube: Tube, l1):
    """Dimensionless volume per reference length ``v = l1^2 l2``."""
    return l1**2 * axial_stretch(tube, l1)


def energy(tube: Tube, l1, l2):
    """Dimensionless wall energy ``w = W / mu`` at stretches ``(l1, l2)``."""
    return _w(tube, l1, l2)


def grand_potential(tube: Tube, l1, p):
    """``g = w(l1, l2(l1)) - p v(l1) / 2`` of the uniform state at hoop stretch ``l1`` and pressure ``p``."""
    l2 = axial_stretch(tube, l1)
    return _w(tube, l1, l2) - 0.5 * p * l1**2 * l2


def state(tube: Tube, l1):
    """Uniform state at ``l1``: dict of ``l1, l2, p, v`` (dimensionless)."""
    l2 = axial_stretch(tube, l1)
    return dict(l1=l1, l2=l2, p=pressure(tube, l1), v=l1**2 * l2)


def _i1_residual(l1, args):
    tube, target = args
    l2 = axial_stretch(tube, l1)
    i1 = l1**2 + l2**2 + 1.0 / (l1 * l2) ** 2
    return i1 / target - 1.0


def stretch_limit(tube: Tube, lambda_max=20.0, *, rtol=None, atol=None):
    """Largest admissible hoop stretch: Gent locking ``I1(l1) = 3 + Jm``, else ``lambda_max``.

    For a locking material ``l1_lock`` is the root of ``I1(l1, l2(l1)) = 3 + Jm`` (``I1 >= l1^2``
    brackets it by ``sqrt(3 + Jm)``); ``lambda_max`` only caps materials that never lock
    (neo-Hookean, Mooney-Rivlin, Ogden), where it bounds the search for extrema.
    """
    limit = tube.material.i1_limit
    dtype = jnp.result_type(tube.radius)
    if isinstance(limit, float) and limit == float("inf"):
        return jnp.asarray(lambda_max, dtype)
    limit = jnp.asarray(limit, dtype)
    rtol, atol = default_tolerances(limit.dtype, rtol, atol)
    l1_lock, _ = bracketed_root(
        _i1_residual, (tube, limit), 1.0 + 1e-9, jnp.sqrt(limit), rtol=rtol, atol=atol
    )
    return l1_lock


class Extrema(eqx.Module):
    """Pressure extrema of the uniform path (dimensionless).

    ``has_peak``: ``p(l1)`` has a local maximum (the bulging instability exists);
    ``has_valley``: it also has a later local minimum (a stiffening branch: a propagating bulge).
    Missing extrema carry ``lambda = l1_max`` and ``p = p(l1_max)``. ``result``
    (:class:`jaxdeploy.results.RESULTS`) is ``bracket_failed`` if a root polish failed, and
    ``converged`` is derived from it; ``l1_max`` is the stretch limit used.
    """

    lambda_peak: jax.Array
    p_peak: jax.Array
    lambda_valley: jax.Array
    p_valley: jax.Array
    has_peak: jax.Array
    has_valley: jax.Array
    l1_max: jax.Array
    result: RESULTS

    @property
    def converged(self) -> jax.Array:
        """Every root polish converged (derived from ``result``)."""
        return is_successful(self.result)


def _slope_root(l1, args):
    tube, scale = args
    return pressure_slope(tube, l1) / scale


def extrema(tube: Tube, *, n_grid=256, lambda_max=20.0, rtol=None, atol=None) -> Extrema:
    """Locate the pressure peak ``(l1_m, p_m)`` and valley of the uniform path.

    Accuracy knobs: ``n_grid`` points (geometric in ``l1`` on ``(1, l1_max)``) bracket the sign
    changes of ``dp/dl1``; each is then refined by bisection on ``dp/dl1 = 0`` to
    ``rtol``/``atol`` (default: near machine precision), not taken from the grid. Extrema closer
    together than one grid cell are missed (refine ``n_grid``). Cost: ``n_grid`` slope
    evaluations plus ~60 per extremum.
    """
    l1_max = stretch_limit(tube, lambda_max)
    dtype = l1_max.dtype
    rtol, atol = default_tolerances(dtype, rtol, atol)
    top = l1_max * shrink(dtype, 1e-6)
    t = jnp.linspace(0.0, 1.0, n_grid + 1, dtype=dtype)[1:]
    grid = top ** t
    slopes = jax.vmap(lambda x: pressure_slope(tube, x))(grid)
    down = (slopes[:-1] > 0) & (slopes[1:] <= 0)
    has_peak = jnp.any(down)
    i_peak = jnp.argmax(down)
    up = (slopes[:-1] < 0) & (slopes[1:] >= 0) & (jnp.arange(n_grid - 1) > i_peak)
    has_valley = has_peak & jnp.any(up)
    i_valley = jnp.argmax(up)
    scale = jnp.maximum(jnp.max(jnp.abs(slopes)), 1.0)

    def refine(i, found):
        lo = jnp.where(found, grid[i], grid[0])
        hi = jnp.where(found, grid[i + 1], grid[1])
        # A safe bracket when not found keeps the discarded branch finite (gradients included).
        root, ok = bracketed_root(_slope_root, (tube, scale), lo, hi, rtol=rtol, atol=atol)
        return jnp.where(found, root, top), ok | ~found

    l_peak, ok_p = refine(i_peak, has_peak)
    l_valley, ok_v = refine(i_valley, has_valley)
    return Extrema(
        lambda_peak=l_peak,
        p_peak=pressure(tube, l_peak),
        lambda_valley=l_valley,
        p_valley=pressure(tube, l_valley),
        has_peak=has_peak,
        has_valley=has_valley,
        l1_max=l1_max,
        result=where(ok_p & ok_v, RESULTS.successful, RESULTS.bracket_failed),
    )


#: Branch labels of :func:`uniform_path`.
RISING, FALLING, STIFFENING = 0, 1, 2


def uniform_path(tube: Tube, l1_end, n=400, *, ext: Extrema | None = None):
    """Sample the uniform path on ``l1 in [1, l1_end]``: dict of arrays ``l1, l2, p, v, branch``.

    ``branch`` labels each sample: :data:`RISING` up to the peak, :data:`FALLING` between the
    peak and the valley (unstable under pressure control), :data:`STIFFENING` beyond the
    valley. Pass ``ext`` (from :func:`extrema`) to reuse a computed set of extrema.
    """
    ext = extrema(tube) if ext is None else ext
    l1 = jnp.linspace(1.0, l1_end, n)
    l2 = jax.vmap(lambda x: axial_stretch(tube, x))(l1)
    p = jax.vmap(lambda x: pressure(tube, x))(l1)
    after_peak = ext.has_peak & (l1 > ext.lambda_peak)
    after_valley = ext.has_valley & (l1 > ext.lambda_valley)
    branch = jnp.where(after_valley, STIFFENING, jnp.where(after_peak, FALLING, RISING))
    return dict(l1=l1, l2=l2, p=p, v=l1**2 * l2, branch=branch)
