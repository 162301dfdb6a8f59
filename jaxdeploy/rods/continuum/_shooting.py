"""Multiple shooting of planar Kirchhoff rod networks: diffrax along arc length, optimistix Newton.

Equations (inextensible, unshearable planar Kirchhoff rod; ``' = d/ds``)::

    x' = cos(theta),   y' = sin(theta)                  (inextensibility, no shear)
    theta' = m / B + kappa0                             (constitutive law m = B (theta' - kappa0))
    n' = -q                                             (force balance, q = distributed load [N/m])
    m' = n_x sin(theta) - n_y cos(theta)                (moment balance m' + e_z . (r' x n) = 0)

Check of the signs: for a rod along ``x`` under end compression ``n = (-F, 0)`` they give the
pendulum equation of the Euler elastica ``B theta'' = -F sin(theta)``.

Each element is integrated on ``sigma = s / L`` in ``[0, 1]`` in dimensionless variables
(lengths / L_c, forces / (B_c / L_c^2), moments / (B_c / L_c) with ``L_c, B_c`` the network's mean
length and stiffness), all elements at once under ``vmap``. The unknowns are the six start states of
every element (multiple shooting with one shot per element); the ``6 E`` residuals are the start
conditions, the joint conditions and the end conditions of :mod:`._network`. They are solved by
``optimistix.root_find`` with ``Newton`` (implicit adjoint: gradients by the implicit function
theorem, not by unrolling). The ODE solves use ``diffrax.DirectAdjoint`` so that Newton's Jacobian
(forward mode), ``jax.jacfwd`` and ``jax.grad`` all work, with ``throw=False``: a failed integration
becomes a non-finite residual, which the root find reports as not converged.
"""

from __future__ import annotations

from collections.abc import Sequence

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx
from jaxtyping import Array, Bool, Float, Int

from jaxdeploy import _validate
from jaxdeploy.results import RESULTS, from_optimistix, is_successful, where
from jaxdeploy.rods.continuum._guess import straight_guess
from jaxdeploy.rods.continuum._network import ShootingElement, Stacked, Topology, as_arrays, stack, topology

__all__ = ["SOLVERS", "ShootingConfig", "ContinuumResult", "solve_network"]

_DEFAULT_FRACTIONS = np.linspace(0.0, 1.0, 65)
SOLVERS = {"tsit5": diffrax.Tsit5, "dopri5": diffrax.Dopri5, "dopri8": diffrax.Dopri8}


_DEFAULTS = {  # (rtol, atol, newton_rtol, newton_atol) per floating-point precision
    "float64": (1e-10, 1e-12, 1e-10, 1e-10),
    "float32": (1e-5, 1e-7, 1e-4, 1e-4),
}


class ShootingConfig(eqx.Module):
    """Accuracy knobs of the continuum solver (all static). ``None`` picks the precision's default.

    - ``rtol``, ``atol`` (default ``1e-10``, ``1e-12`` in float64; ``1e-5``, ``1e-7`` in float32): diffrax
      PID step control on the dimensionless state. Shape errors scale like ``rtol`` (about ``1e-10`` m
      per m of rod at the float64 default; ``benchmarks/RESULTS_rods.md`` shows the cost of each rtol).
    - ``solver`` (default ``"dopri8"``): explicit Runge-Kutta scheme, one of ``"tsit5"``, ``"dopri5"``,
      ``"dopri8"``. Dopri8 needs the fewest steps at tight tolerances (about 40 steps per element at
      ``rtol = 1e-12`` for a first-mode elastica, against about 300 for Tsit5).
    - ``max_steps`` (default 256): ODE step cap per element; DirectAdjoint's cost grows with it.
      Exceeding it is reported as non-convergence.
    - ``newton_rtol``, ``newton_atol`` (default ``1e-10`` in float64, ``1e-4`` in float32): Newton's
      Cauchy termination on the dimensionless unknowns and residual.
    - ``newton_max_steps`` (default 50).
    """

    rtol: float | None = eqx.field(static=True, default=None)
    atol: float | None = eqx.field(static=True, default=None)
    solver: str = eqx.field(static=True, default="dopri8")
    max_steps: int = eqx.field(static=True, default=256)
    newton_rtol: float | None = eqx.field(static=True, default=None)
    newton_atol: float | None = eqx.field(static=True, default=None)
    newton_max_steps: int = eqx.field(static=True, default=50)

    def __check_init__(self):
        for name in ("rtol", "atol", "newton_rtol", "newton_atol"):
            v = getattr(self, name)
            if v is not None:
                _validate.in_range(f"ShootingConfig.{name}", v, 0.0, 1.0, lower_open=True, upper_open=True)
        _validate.one_of("ShootingConfig.solver", self.solver, SOLVERS)
        for name in ("max_steps", "newton_max_steps"):
            v = getattr(self, name)
            if not isinstance(v, int) or v < 1:
                raise ValueError(f"ShootingConfig.{name} must be an integer >= 1, got {v!r}")

    def resolved(self) -> "ShootingConfig":
        """This configuration with ``None`` tolerances replaced by the current precision's defaults."""
        prec = "float64" if jax.config.jax_enable_x64 else "float32"
        d = _DEFAULTS[prec]
        pick = [v if v is not None else dv for v, dv in zip((self.rtol, self.atol, self.newton_rtol, self.newton_atol), d)]
        return ShootingConfig(pick[0], pick[1], self.solver, self.max_steps, pick[2], pick[3], self.newton_max_steps)


class ContinuumResult(eqx.Module):
    """Equilibrium of a rod network from :func:`solve_network` (SI units, arrays ``(E, n_save)``).

    - ``result``: a :class:`jaxdeploy.results.RESULTS` member: ``successful`` when Newton
      terminated successfully *and* every ODE solve succeeded *and* the final residual is
      finite (``nonfinite`` when it is not); ``converged`` is derived from it. Never trust the
      other fields when it is False.
    - ``residual``: max-norm of the dimensionless residual at the returned state.
    - ``newton_steps``: Newton iterations taken.
    - ``fractions``: the sampled arc-length fractions ``s / L``, ``(n,)``.
    - ``s`` [m], ``x`` [m], ``y`` [m], ``theta`` [rad], ``n_x`` [N], ``n_y`` [N], ``m`` [N m]:
      the states sampled at ``s = fraction * L`` for the requested fractions.
    - ``start_state``, ``end_state``: ``(E, 6)`` states ``(x, y, theta, n_x, n_y, m)`` at ``s = 0`` and ``s = L``.
    """

    result: RESULTS
    residual: Float[Array, ""]
    newton_steps: Int[Array, ""]
    fractions: Float[Array, " n"]
    s: Float[Array, "E n"]
    x: Float[Array, "E n"]
    y: Float[Array, "E n"]
    theta: Float[Array, "E n"]
    n_x: Float[Array, "E n"]
    n_y: Float[Array, "E n"]
    m: Float[Array, "E n"]
    start_state: Float[Array, "E 6"]
    end_state: Float[Array, "E 6"]

    @property
    def converged(self) -> Bool[Array, ""]:
        """The solve succeeded (derived from ``result``)."""
        return is_successful(self.result)


def _rhs(sigma, z, args):
    """Dimensionless right-hand side d z / d sigma, ``z = (x, y, theta, n_x, n_y, m)`` (see module doc)."""
    ell, b, k0, qx, qy = args
    x, y, th, nx, ny, m = z
    c, s = jnp.cos(th), jnp.sin(th)
    return ell * jnp.stack([c, s, m / b + k0, -qx, -qy, nx * s - ny * c])


_TERM = diffrax.ODETerm(_rhs)


def _integrate(z0, elem_args, ts, cfg: ShootingConfig):
    """Integrate one element from ``sigma = 0`` to 1; states at ``ts`` (or at 1 when ``ts`` is None).

    Failure (step cap, non-finite step) yields NaN states so callers see it as non-convergence.
    """
    saveat = diffrax.SaveAt(t1=True) if ts is None else diffrax.SaveAt(ts=ts)
    sol = diffrax.diffeqsolve(
        _TERM,
        SOLVERS[cfg.solver](),
        0.0,
        1.0,
        None,
        z0,
        args=elem_args,
        saveat=saveat,
        stepsize_controller=diffrax.PIDController(rtol=cfg.rtol, atol=cfg.atol),
        max_steps=cfg.max_steps,
        adjoint=diffrax.DirectAdjoint(),
        throw=False,
    )
    ok = sol.result == diffrax.RESULTS.successful
    ys = jnp.where(ok, sol.ys, jnp.nan)
    return ys[-1] if ts is None else ys


class _Scaled(eqx.Module):
    """Dimensionless per-element data and the scales ``L_c`` [m], ``B_c`` [N m^2]."""

    ode_args: tuple
    data: Stacked
    state_scale: Float[Array, "6"]


def _scale(st: Stacked) -> _Scaled:
    Lc = jnp.mean(st.L)
    Bc = jnp.mean(st.B)
    fs, ms = Bc / Lc**2, Bc / Lc
    state_scale = jnp.stack([Lc, Lc, jnp.ones_like(Lc), fs, fs, ms])
    kin, sta = state_scale[:3], state_scale[3:]
    q = st.load * Lc**3 / Bc
    ode_args = (st.L / Lc, st.B / Bc, st.kappa0 * Lc, q[:, 0], q[:, 1])
    data = Stacked(
        B=st.B, L=st.L, kappa0=st.kappa0, load=st.load, joint_angle=st.joint_angle,
        start_value=st.start_value / kin, start_load=st.start_load / sta,
        end_value=st.end_value / kin, end_load=st.end_load / sta,
    )
    return _Scaled(ode_args, data, state_scale)


class _Residual(eqx.Module):
    """Residual of the multiple-shooting system (a stable object: one compilation per topology)."""

    topo: Topology
    cfg: ShootingConfig

    def __call__(self, z, scaled: _Scaled):
        zend = jax.vmap(lambda z0, a: _integrate(z0, a, None, self.cfg))(z, scaled.ode_args)
        return self.assemble(z, zend, scaled)

    def assemble(self, z, zend, scaled: _Scaled):
        """Residuals ``(E, 6)`` from the start states ``z`` and end states ``zend`` (dimensionless)."""
        t, d = self.topo, scaled.data
        is_root = np.array([p < 0 for p in t.parent])[:, None]
        par = np.array([max(p, 0) for p in t.parent])
        sfix = np.array(t.start_fixed)
        efix = np.array(t.end_fixed)
        rigid = np.array(t.rigid)
        # start of a root: imposed kinematics, or n(0) = -F0, m(0) = -M0
        root_res = jnp.where(sfix, z[:, :3] - d.start_value, z[:, 3:] + d.start_load)
        # start of a child: position continuity, rigid angle or torque-free pin
        pz = zend[par]
        ang = jnp.where(rigid, z[:, 2] - pz[:, 2] - d.joint_angle, z[:, 5])
        child_res = jnp.concatenate([z[:, :2] - pz[:, :2], ang[:, None]], axis=1)
        start_res = jnp.where(is_root, root_res, child_res)
        # end node: imposed kinematics, or balance n_p(L) - sum_c n_c(0) = F, m_p(L) - sum_c m_c(0) = M
        sums = jnp.asarray(t.children_matrix()) @ z[:, 3:]
        end_res = jnp.where(efix, zend[:, :3] - d.end_value, zend[:, 3:] - sums - d.end_load)
        return jnp.concatenate([start_res, end_res], axis=1)


@eqx.filter_jit
def _solve(topo: Topology, cfg: ShootingConfig, throw: bool, elements, guess, fractions):
    """The whole solve in one compiled call: stacking, guess (``guess`` is an ``(E, 6)`` array or a
    static callable ``guess(elements)``), Newton, sampling, and the convergence check."""
    st = stack(elements)
    if callable(guess):
        guess = guess(elements)
    scaled = _scale(st)
    z0 = jax.lax.stop_gradient(guess / scaled.state_scale)
    fn = _Residual(topo, cfg)
    sol = optx.root_find(
        fn,
        optx.Newton(rtol=cfg.newton_rtol, atol=cfg.newton_atol),
        z0,
        args=scaled,
        max_steps=cfg.newton_max_steps,
        adjoint=optx.ImplicitAdjoint(),
        throw=False,
    )
    z = sol.value
    # one integration at the solution gives both the samples and the end states (for the residual)
    ts = jnp.concatenate([fractions, jnp.ones(1, fractions.dtype)])
    ys = jax.vmap(lambda z0, a: _integrate(z0, a, ts, cfg))(z, scaled.ode_args)  # (E, n + 1, 6)
    zend = ys[:, -1]
    res_norm = jnp.max(jnp.abs(fn.assemble(z, zend, scaled)))
    ok = (sol.result == optx.RESULTS.successful) & jnp.isfinite(res_norm)
    samples = ys[:, :-1] * scaled.state_scale
    out = ContinuumResult(
        result=where(jnp.isfinite(res_norm), from_optimistix(sol.result), RESULTS.nonfinite),
        residual=jnp.where(jnp.isfinite(res_norm), res_norm, jnp.inf),
        newton_steps=sol.stats["num_steps"],
        fractions=fractions,
        s=st.L[:, None] * fractions[None, :],
        x=samples[..., 0],
        y=samples[..., 1],
        theta=samples[..., 2],
        n_x=samples[..., 3],
        n_y=samples[..., 4],
        m=samples[..., 5],
        start_state=z * scaled.state_scale,
        end_state=zend * scaled.state_scale,
    )
    if throw:
        out = eqx.error_if(
            out, jnp.invert(ok), "continuum rod solve did not converge (try a better guess or looser tolerances)"
        )
    return out


def _straight(elements):
    return straight_guess(elements)


def solve_network(
    elements: Sequence[ShootingElement],
    guess=None,
    *,
    fractions=None,
    config: ShootingConfig | None = None,
    throw: bool = False,
) -> ContinuumResult:
    """Static equilibrium of a tree-like network of planar Kirchhoff rods by multiple shooting.

    Arguments:
    - ``elements``: the network (see :mod:`jaxdeploy.rods.continuum._network` for the supported topology).
    - ``guess``: ``(E, 6)`` initial guess of each element's start state ``(x, y, theta, n_x, n_y, m)``
      in SI units, or None for :func:`straight_guess` (straight elements, forces and moments from
      statics), or a hashable callable ``guess(elements) -> (E, 6)`` evaluated inside the compiled
      solve (a module-level function or an ``eqx.Module``; a fresh closure per call would recompile).
      It selects the branch (buckling mode, sign); it is not differentiated through.
    - ``fractions``: arc-length fractions ``s / L`` in ``[0, 1]``, non-decreasing, where the shape is
      sampled (default 65 equispaced points). ``fractions[-1]`` should be 1 to include the end.
    - ``config``: :class:`ShootingConfig` accuracy knobs.
    - ``throw``: if True raise (via ``eqx.error_if``, also under ``jit``) when the solve did not
      converge; if False (default, as everywhere in jaxdeploy) return the result with
      ``converged`` False.

    Differentiable (``jax.grad``, ``jax.jacfwd``) in every numeric field of the elements (``B``, ``L``,
    ``kappa0``, loads, imposed positions and angles) by the implicit function theorem.
    """
    topo = topology(elements)
    cfg = ShootingConfig() if config is None else config
    if not isinstance(cfg, ShootingConfig):
        raise ValueError(f"config must be a ShootingConfig, got {type(cfg).__name__}")
    cfg = cfg.resolved()
    E = topo.size
    if guess is None:
        guess = _straight
    elif not callable(guess):
        if _validate.is_concrete(guess):
            _validate.finite("guess", guess)
            if np.shape(guess) != (E, 6):
                raise ValueError(f"guess must have shape ({E}, 6) (start state per element), got {np.shape(guess)}")
            guess = np.asarray(guess, float) if not isinstance(guess, jax.Array) else guess
    if fractions is None:
        fractions = _DEFAULT_FRACTIONS
    if _validate.is_concrete(fractions):
        fr = np.asarray(fractions, float)
        if fr.ndim != 1 or fr.size == 0:
            raise ValueError(f"fractions must be a non-empty 1-D array, got shape {fr.shape}")
        _validate.in_range("fractions", fr, 0.0, 1.0)
        if np.any(np.diff(fr) < 0):
            raise ValueError(f"fractions must be non-decreasing, got {fr.tolist()}")
        fractions = fr
    return _solve(topo, cfg, bool(throw), as_arrays(elements), guess, fractions)
