r"""The quasi-static, volume-controlled inflation sequence: one ``jax.lax.scan`` over volume steps.

State of tube ``i`` (reference volume ``S_i = pi R_i^2 L_i``, pressure scale ``c_i = mu H / R``,
dimensionless pressure ``p_i = P / c_i`` where ``P`` is its supply's pressure):

* **unnucleated**: uniform, on the rising branch, ``V_i = S_i v_r(p_i)`` (``v_r`` tabulated up
  to the peak, constant ``v_peak`` beyond);
* **nucleated** with bulged fraction ``s_i`` of its reference length:
  ``V_i = S_i [(1 - s_i) v_r(p_i) + s_i v_b]`` (the unbulged part stays on the rising branch, the
  bulged part is held at ``v_b`` by the shell, or by the steep Gent stiffening branch near
  locking for a bare tube: the bulged phase's own compliance is neglected); the front
  advances (``s_i`` grows) only while ``P`` equals the front pressure ``c_i P_p,i`` (times the
  declared fluctuation factor), and never recedes;
* **capped**: ``s_i = s_cap``, the deployed length ``L [(1 - s) l2 + s l2b]`` has reached ``L_s``
  (or the whole tube has bulged); the pressure must rise:
  ``V_i = S_i [(1 - s_cap) v_r(p_i) + s_cap v_b + kappa (p_i - P_p)_+]`` (the unbulged
  remainder inflates along its own rising branch; ``kappa`` is a documented steep stiffness,
  :data:`~jaxdeploy.physics.inflation.model.STIFF_COMPLIANCE`).

Each step, per supply, with ``f(P) = sum_i dV_i(P) + dV_supply(P) - V_inj`` (monotone in ``P``):
``P_f`` is the lowest front pressure of the uncapped nucleated tubes, ``P_n`` the lowest peak
pressure of the unnucleated ones, ``P_c = min(P_f, P_n)``. If ``f(P_c) <= 0`` the pressure is
``P_c``: either the fronts at ``P_f`` absorb the remaining volume (tied fronts advance by the
same ``ds``, the quasi-static limit of a front velocity proportional to the overpressure) or,
if ``P_n < P_f``, the unnucleated tube with the lowest ``P_m`` (first index on ties) nucleates
and takes it: one nucleation per supply per step (hysteresis: after a nucleation at ``P_m`` the
pressure falls to the plateau and the other tubes stay uniform unless fluctuations lift the
plateau above their ``P_m``). With the ``"fluctuations"`` effect the front pressure carries
the factor ``1 + F xi(V)`` and an excursion of the plateau above an unnucleated tube's ``P_m`` nucleates it at once (at
``s = 0``, so without a volume jump): the excursions are read as transient pressure spikes
(stick-slip of the front in the wrinkled shell, fast compared with the injection) that every
tube on the supply sees, and a tube pushed past its peak needs no extra injected volume to
become unstable (Jones et al. 2023, Fig. 2d text). Otherwise no front moves and ``P`` solves ``f(P) = 0`` by a
bracketed (``[0, P_c]``), safeguarded Newton iteration warm-started from the previous step
(``n_newton`` iterations; the accuracy of ``P``). Whatever volume is left (Newton's residual,
or a front overshooting its cap within a step) is then given to the tubes in proportion to
their compliance ``dV_i/dP``: the injected volume is conserved to rounding at every step
(``volume_error``), and the constitutive mismatch is reported separately (``solve_residual``:
at rounding level except at the few steps where a front caps, up to ~2e-3 of ``V_inj`` there
for the paper's network at 10^4 steps; the next step re-solves from scratch, so nothing
accumulates).

A scan step, not an event solver (see ``benchmarks/bench_deploy.py``): the state changes of an
event (nucleation, capping) take effect at the end of the step that contains it, so the pressure
path is resolved to one volume step (the accuracy knob), while the recorded event volumes are
located inside the step. Several events in one step are handled in order of the branches above
(at most one quasi-static nucleation per supply per step). The cost is linear in the number of
tubes and in the number of steps.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from jaxdeploy.results import RESULTS, is_successful, raise_if_failed, where
from jaxdeploy.physics.inflation import fluctuations as _fl
from jaxdeploy.physics.inflation import gas as _gas
from jaxdeploy.physics.inflation.model import DeploymentModel
from jaxdeploy.physics.inflation.network import check_injection

__all__ = ["TIE_RTOL", "Sequence", "simulate", "linear_injection"]

#: Relative tolerance for two fronts to count as tied.
TIE_RTOL = 1e-12


class Sequence(eqx.Module):
    """Result of :func:`simulate` (SI units).

    ``injected`` (steps, supplies), m^3; ``pressure`` (steps, supplies), Pa (gauge);
    ``lengths``/``volumes``/``fraction`` (steps, tubes): deployed length (m), volume change
    ``V_i - S_i`` (m^3) and bulged fraction, or ``None`` when not recorded; ``volume_error``
    (steps,): ``|sum_i dV_i + dV_supply - V_inj| / V_inj`` (relative; ``V_inj`` floored at
    ``1e-9 S``); ``solve_residual`` (steps,): the same before the compliance-weighted correction
    (the pressure solve's accuracy); ``nucleation_volume``/``cap_volume`` (tubes,): injected
    volume of the tube's supply when it nucleated / reached its cap (``inf``: never), located
    inside the step (exact up to the table's accuracy when one event falls in a step and the
    supply is incompressible or stroke-driven; on the step grid for nucleations triggered by
    fluctuations);
    ``final_*``: the last state; ``result`` (:class:`jaxdeploy.results.RESULTS`):
    ``successful``, or ``bracket_failed`` if a pressure-solve bracket held no root at some
    step; ``ok`` is derived from it.
    """

    injected: jax.Array
    pressure: jax.Array
    lengths: jax.Array | None
    volumes: jax.Array | None
    fraction: jax.Array | None
    volume_error: jax.Array
    solve_residual: jax.Array
    nucleation_volume: jax.Array
    cap_volume: jax.Array
    final_lengths: jax.Array
    final_fraction: jax.Array
    final_nucleated: jax.Array
    result: RESULTS
    cap_length: jax.Array
    supply_index: jax.Array
    effects: tuple = eqx.field(static=True)

    @property
    def ok(self) -> jax.Array:
        """Every step's pressure solve was bracketed (derived from ``result``)."""
        return is_successful(self.result)


def _interp(p, tp, tv, tl):
    """Rising branch at dimensionless ``p`` (per tube): ``v, dv/dp, l2`` (clamped outside the table)."""
    m = tp.shape[-1]
    idx = jax.vmap(jnp.searchsorted)(tp, p)
    idx = jnp.clip(idx, 1, m - 1)[:, None]
    p0 = jnp.take_along_axis(tp, idx - 1, axis=1)[:, 0]
    p1 = jnp.take_along_axis(tp, idx, axis=1)[:, 0]
    v0 = jnp.take_along_axis(tv, idx - 1, axis=1)[:, 0]
    v1 = jnp.take_along_axis(tv, idx, axis=1)[:, 0]
    l0 = jnp.take_along_axis(tl, idx - 1, axis=1)[:, 0]
    l1 = jnp.take_along_axis(tl, idx, axis=1)[:, 0]
    t = jnp.clip((p - p0) / (p1 - p0), 0.0, 1.0)
    inside = (p >= tp[:, 0]) & (p < tp[:, -1])
    slope = jnp.where(inside, (v1 - v0) / (p1 - p0), 0.0)
    return v0 + t * (v1 - v0), slope, l0 + t * (l1 - l0)


class _Tubes(eqx.Module):
    """Normalised per-tube constants (volumes in ``volume_ref``, pressures in ``pressure_ref``)."""

    S: jax.Array
    c: jax.Array
    pm: jax.Array
    pp: jax.Array
    vb: jax.Array
    vpk: jax.Array
    s_cap: jax.Array
    tp: jax.Array
    tv: jax.Array
    tl: jax.Array
    sup: jax.Array
    kappa: jax.Array
    n_sup: int = eqx.field(static=True)

    def segsum(self, x):
        if self.n_sup == 1:
            return jnp.sum(x, keepdims=True)
        return jax.ops.segment_sum(x, self.sup, num_segments=self.n_sup)

    def segmin(self, x):
        if self.n_sup == 1:
            return jnp.min(x, keepdims=True)
        return jax.ops.segment_min(x, self.sup, num_segments=self.n_sup)

    def segmax(self, x):
        if self.n_sup == 1:
            return jnp.max(x, keepdims=True)
        return jax.ops.segment_max(x, self.sup, num_segments=self.n_sup)

    def spread(self, x):
        return x[self.sup]

    def state(self, P, nuc, s):
        """Per tube: ``dV`` (volume change), compliance ``dV/dP``, ``v_r``, ``l2_r`` at supply pressure ``P``."""
        p = self.spread(P) / self.c
        vr, dvr, l2r = _interp(p, self.tp, self.tv, self.tl)
        sv = jnp.where(nuc, s, 0.0)
        capped = nuc & (s >= self.s_cap)
        over = jnp.maximum(p - self.pp, 0.0)
        v = (1.0 - sv) * vr + sv * self.vb + jnp.where(capped, self.kappa * over, 0.0)
        dv = (1.0 - sv) * dvr + jnp.where(capped & (p > self.pp), self.kappa, 0.0)
        return self.S * (v - 1.0), self.S * dv / self.c, vr, l2r


def _residual(tubes: _Tubes, gas, P, nuc, s, vinj):
    dV, C, _, _ = tubes.state(P, nuc, s)
    f, df = tubes.segsum(dV) - vinj, tubes.segsum(C)
    if gas is not None:
        g, dg = _gas.supply_volume_change(gas, P, vinj)
        f, df = f + g, df + dg
    return f, df


def _newton(fun, x0, lo, hi, n):
    x = jnp.clip(x0, lo, hi)
    for _ in range(n):
        fx, dfx = fun(x)
        lo = jnp.where(fx <= 0, x, lo)
        hi = jnp.where(fx >= 0, x, hi)
        xn = x - fx / jnp.where(dfx > 0, dfx, 1.0)
        ok = (dfx > 0) & (xn >= lo) & (xn <= hi)
        x = jnp.where(ok, xn, 0.5 * (lo + hi))
    return x


def _normalised(model: DeploymentModel) -> _Tubes:
    return _Tubes(
        S=model.volume_scale / model.volume_ref,
        c=model.pressure_scale / model.pressure_ref,
        pm=model.pm,
        pp=model.pp,
        vb=model.vb,
        vpk=model.v_peak,
        s_cap=model.s_cap,
        tp=model.tab_p,
        tv=model.tab_v,
        tl=model.tab_l2,
        sup=model.supply_index,
        kappa=model.stiff,
        n_sup=model.n_supplies,
    )


def _step_fn(tubes: _Tubes, model: DeploymentModel, n_newton: int, record: bool):
    gas, noise = model.gas, model.noise
    n = tubes.S.shape[0]
    index = jnp.arange(n)
    inf = jnp.inf

    def step(carry, xs):
        P_prev, nuc, s, v_nuc, v_cap = carry
        vinj = xs["v"]
        front = tubes.c * tubes.pp
        if noise is not None:
            front = front * tubes.spread(_fl.front_factor(noise, xs["xi"]))
        movable = nuc & (s < tubes.s_cap)
        Pf = tubes.segmin(jnp.where(movable, front, inf))
        triggered = jnp.zeros_like(nuc)
        if noise is not None:
            # A plateau excursion above a tube's P_m nucleates it (at s = 0: no volume jump).
            triggered = ~nuc & (tubes.c * tubes.pm <= tubes.spread(Pf)) & tubes.spread(jnp.isfinite(Pf))
            nuc = nuc | triggered
            movable = nuc & (s < tubes.s_cap)
            Pf = tubes.segmin(jnp.where(movable, front, inf))
        Pn = tubes.segmin(jnp.where(~nuc, tubes.c * tubes.pm, inf))
        Pc = jnp.minimum(Pf, Pn)
        finite = jnp.isfinite(Pc)
        # Upper bound when every tube is capped: the kappa term alone then holds V_inj.
        big = 2.0 * tubes.segmax(tubes.c * tubes.pm) + vinj / tubes.segsum(tubes.S * tubes.kappa / tubes.c)
        Pc_safe = jnp.where(finite, Pc, big)
        f_cap, _ = _residual(tubes, gas, Pc_safe, nuc, s, vinj)
        hit = finite & (f_cap <= 0)
        plateau = hit & (Pf <= Pn)
        nucleate = hit & (Pn < Pf)
        bracket_ok = hit | (f_cap >= 0)

        P_newton = _newton(lambda x: _residual(tubes, gas, x, nuc, s, vinj), P_prev, 0.0 * P_prev, Pc_safe, n_newton)
        P = jnp.where(hit, Pc_safe, P_newton)

        dV, _, vr, _ = tubes.state(P, nuc, s)
        g = 0.0
        if gas is not None:
            g, _ = _gas.supply_volume_change(gas, P, vinj)
        rest = vinj - g - tubes.segsum(dV)
        cost = tubes.S * (tubes.vb - vr)  # volume per unit ds at P
        # Tied fronts advance together.
        tied = movable & (front <= tubes.spread(Pf) * (1.0 + TIE_RTOL)) & tubes.spread(plateau)
        denom = tubes.segsum(jnp.where(tied, cost, 0.0))
        ds = jnp.where(tied, tubes.spread(rest / jnp.where(denom > 0, denom, 1.0)), 0.0)
        s_new = jnp.where(tied, jnp.minimum(s + ds, tubes.s_cap), s)
        # One nucleation per supply: the lowest P_m, first index on ties.
        cand = ~nuc & (tubes.c * tubes.pm <= tubes.spread(Pn)) & tubes.spread(nucleate)
        first = tubes.segmin(jnp.where(cand, index, n))
        newly = cand & (index == tubes.spread(first))
        s0 = tubes.spread(rest) / jnp.where(cost > 0, cost, 1.0)
        s_new = jnp.where(newly, jnp.clip(s0, 0.0, tubes.s_cap), s_new)
        nuc_new = nuc | newly

        dV2, C2, vr2, l2r = tubes.state(P, nuc_new, s_new)
        rest2 = vinj - g - tubes.segsum(dV2)
        Csum = tubes.segsum(C2)
        count = tubes.segsum(jnp.ones_like(C2))
        w = jnp.where(tubes.spread(Csum) > 0, C2 / tubes.spread(jnp.where(Csum > 0, Csum, 1.0)), 1.0 / tubes.spread(count))
        dV_final = dV2 + w * tubes.spread(rest2)
        scale = jnp.maximum(jnp.abs(vinj), 1e-9)
        err = jnp.max(jnp.abs(tubes.segsum(dV_final) + g - vinj) / scale)
        res = jnp.max(jnp.abs(rest2) / scale)

        vinj_si = xs["v_si"]
        # Events located inside the step (exact for an incompressible or stroke-driven supply):
        # a quasi-static nucleation happened when the supply held sum dV(P_n) + dV_supply(P_n),
        # i.e. at V_inj + f(P_n); a front capped when its overshoot (times the volume per unit
        # ds of the tied fronts) was still to come. Triggered nucleations sit on the step grid.
        to_si = model.volume_ref
        v_event = tubes.spread(vinj + jnp.where(nucleate, f_cap, 0.0)) * to_si
        v_nuc = jnp.where(newly, v_event, jnp.where(triggered, tubes.spread(vinj_si), v_nuc))
        capped_now = nuc_new & (s_new >= tubes.s_cap) & ~jnp.isfinite(v_cap)
        overshoot = jnp.where(tied, jnp.maximum(s + ds - tubes.s_cap, 0.0) * tubes.spread(denom), 0.0)
        v_capped = jnp.where(newly, v_event, tubes.spread(vinj_si) - overshoot * to_si)
        v_cap = jnp.where(capped_now, v_capped, v_cap)
        sv = jnp.where(nuc_new, s_new, 0.0)
        lengths = jnp.minimum(model.length * ((1.0 - sv) * l2r + sv * model.l2b), model.cap_length)
        out = dict(P=P * model.pressure_ref, err=err, res=res, ok=jnp.all(bracket_ok))
        if record:
            out.update(lengths=lengths, volumes=dV_final * model.volume_ref, fraction=sv)
        return (P, nuc_new, s_new, v_nuc, v_cap), out

    return step


@eqx.filter_jit
def _run(model: DeploymentModel, injected, n_newton: int, record: bool):
    tubes = _normalised(model)
    v = injected / model.volume_ref
    xs = dict(v=v, v_si=injected)
    if model.noise is not None:
        xs["xi"] = _fl.path(model.noise, v)
    n, k = tubes.S.shape[0], tubes.n_sup
    dt = injected.dtype
    init = (
        jnp.zeros((k,), dt),
        jnp.zeros((n,), bool),
        jnp.zeros((n,), dt),
        jnp.full((n,), jnp.inf, dt),
        jnp.full((n,), jnp.inf, dt),
    )
    (P, nuc, s, v_nuc, v_cap), out = jax.lax.scan(_step_fn(tubes, model, n_newton, record), init, xs)
    return out, nuc, s, v_nuc, v_cap


def simulate(model: DeploymentModel, injected, *, n_newton: int = 4, record: bool = True,
             throw: bool = False) -> Sequence:
    """Run the sequence for the cumulative injection schedule ``injected`` (m^3).

    ``injected``: shape ``(steps,)`` (the same schedule on every supply) or ``(steps,
    supplies)``; finite and ``>= 0``; for a ``Gas(control="moles")`` supply, the injected gas
    volume at ambient pressure. The first entry is usually 0 (the reference state). The volume
    step is the accuracy knob (events are resolved to one step). ``n_newton``: Newton
    iterations per step for the pressure (default 4). ``record``: keep per-step lengths,
    volumes and fractions (``N x steps`` arrays) or only the per-supply pressure.
    Compiled once per (network structure, number of steps, knobs). ``throw``: raise
    (``eqx.error_if``, also under ``jit``) when a step's pressure solve failed, instead of
    returning ``result = bracket_failed``.
    """
    if not isinstance(model, DeploymentModel):
        raise ValueError(f"model must be a DeploymentModel (see deployment_model), got {type(model).__name__}")
    arr = check_injection("injected", injected)
    k = model.n_supplies
    if arr.ndim == 1:
        arr = np.repeat(arr[:, None], k, axis=1)
    if arr.shape[1] != k:
        raise ValueError(f"injected must have {k} columns (one per supply {model.supply_names}), got shape {arr.shape}")
    if not (isinstance(n_newton, int) and 1 <= n_newton <= 64):
        raise ValueError(f"n_newton must be an integer in [1, 64], got {n_newton!r}")
    if not isinstance(throw, bool):
        raise ValueError(f"throw must be a bool, got {throw!r}")
    dt = model.pm.dtype
    out, nuc, s, v_nuc, v_cap = _run(model, jnp.asarray(arr, dt), n_newton, bool(record))
    sv = jnp.where(nuc, s, 0.0)
    final_lengths = None
    if record:
        final_lengths = out["lengths"][-1]
    else:
        # Lengths at the last pressure (one extra evaluation outside the scan).
        tubes = _normalised(model)
        P = out["P"][-1] / model.pressure_ref
        _, _, _, l2r = tubes.state(P, nuc, s)
        final_lengths = jnp.minimum(model.length * ((1.0 - sv) * l2r + sv * model.l2b), model.cap_length)
    seq = Sequence(
        injected=jnp.asarray(arr, dt),
        pressure=out["P"],
        lengths=out.get("lengths"),
        volumes=out.get("volumes"),
        fraction=out.get("fraction"),
        volume_error=out["err"],
        solve_residual=out["res"],
        nucleation_volume=v_nuc,
        cap_volume=v_cap,
        final_lengths=final_lengths,
        final_fraction=sv,
        final_nucleated=nuc,
        result=where(jnp.all(out["ok"]), RESULTS.successful, RESULTS.bracket_failed),
        cap_length=model.cap_length,
        supply_index=model.supply_index,
        effects=model.effects,
    )
    return raise_if_failed(seq, seq.result, throw, "jaxdeploy.physics.inflation.simulate")


def linear_injection(v_end, n_steps: int, n_supplies: int | None = None):
    """``n_steps + 1`` equally spaced cumulative volumes from 0 to ``v_end`` (m^3; scalar or per supply)."""
    if not (isinstance(n_steps, int) and n_steps >= 1):
        raise ValueError(f"n_steps must be an integer >= 1, got {n_steps!r}")
    v_end = np.asarray(v_end, dtype=float)
    check_injection("v_end", np.atleast_1d(v_end)[None, :])
    t = np.linspace(0.0, 1.0, n_steps + 1)
    if v_end.ndim == 0 and n_supplies is None:
        return t * float(v_end)
    v_end = np.broadcast_to(v_end, (n_supplies or v_end.size,))
    return t[:, None] * v_end[None, :]
