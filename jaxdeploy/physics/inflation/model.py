"""Assembly: a :class:`~jaxdeploy.physics.inflation.network.Network` -> a compiled-ready :class:`DeploymentModel`.

Per tube ``i`` (all from :mod:`jaxdeploy.physics.bulging` and :mod:`jaxdeploy.physics.tube`, dimensionless
with pressure scale ``mu H / R`` and volume scale ``S_i = pi R^2 L``):

* ``pm`` peak pressure ``P_m``; ``pp`` propagation pressure ``P_p`` with the tube's shell
  (or the free Maxwell value without one); ``vu, vb`` volumes per reference length of the
  coexisting unbulged and bulged phases; ``l2u, l2b`` their axial stretches;
* a table of the rising (pre-bulge) uniform branch ``(p_j, v_j, l2_j)``, ``j = 0..n_table-1``,
  at equally spaced hoop stretches ``l1_j`` in ``[1, l1_m]`` (``p_0 = 0``, ``p_last = P_m``);
  ``v(p)`` and ``l2(p)`` are interpolated linearly in ``p`` (knots crowd near the peak, where
  ``dv/dp`` diverges). Accuracy knob ``n_table`` (default 129): the interpolation error of
  ``v`` is ``O((l1_m - 1)^2 / n_table^2)``; cost is ``log2(n_table)`` per evaluation;
* ``s_cap``: the bulged fraction at which the deployed length
  ``L [(1 - s) l2u + s l2b]`` reaches the shell length ``L_s``, clipped to ``[0, 1]``
  (``1`` without a shell: the whole tube bulges).

The Maxwell constructions are computed once per distinct material (dimensionless results do
not depend on ``mu``, ``H``, ``R``) and shell ratio, in batches of :data:`BATCH` ratios so that
one compiled construction serves every network.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from jaxdeploy.physics.bulging import BULGING, REGIMES, SHELL_BELOW_PEAK, maxwell
from jaxdeploy.physics.inflation import fluctuations as _fl
from jaxdeploy.physics.inflation import gas as _gas
from jaxdeploy.physics.inflation import imperfections as _imp
from jaxdeploy.physics.inflation.network import Network
from jaxdeploy.physics.tube import Tube, axial_stretch, pressure, pressure_scale, volume_scale

__all__ = ["BATCH", "STIFF_COMPLIANCE", "DeploymentModel", "deployment_model", "full_deployment_volume"]

#: Shell ratios per compiled Maxwell call (padded).
BATCH = 8
#: Default dimensionless compliance ``dv/dp`` of a capped tube's stiffening term.
STIFF_COMPLIANCE = 0.05
_PAD_RATIO = 3.0


class DeploymentModel(eqx.Module):
    """Per-tube arrays (shape ``(N,)`` or ``(N, n_table)``) and the declared effects (static).

    SI: ``volume_scale`` ``S_i`` (m^3), ``pressure_scale`` ``mu H / R`` (Pa), ``length`` ``L``
    (m), ``cap_length`` (``L_s``, or ``L l2b`` without a shell, m). Dimensionless: ``pm, pp,
    vu, vb, v_peak, l2u, l2b, s_cap``, tables ``tab_p, tab_v, tab_l2``. ``stiff``: the capped
    tubes' extra compliance ``kappa`` (see :mod:`jaxdeploy.physics.inflation.sequence`).
    ``noise``/``gas`` are ``None`` unless the effect is declared: a model without them carries
    no key, no amplitude and no gas parameter, and compiles none of their terms.
    """

    volume_scale: jax.Array
    pressure_scale: jax.Array
    length: jax.Array
    cap_length: jax.Array
    has_shell: jax.Array
    pm: jax.Array
    pp: jax.Array
    vu: jax.Array
    vb: jax.Array
    v_peak: jax.Array
    l2u: jax.Array
    l2b: jax.Array
    s_cap: jax.Array
    drop: jax.Array
    tab_p: jax.Array
    tab_v: jax.Array
    tab_l2: jax.Array
    supply_index: jax.Array
    volume_ref: jax.Array
    pressure_ref: jax.Array
    stiff: jax.Array
    noise: _fl.NoiseParams | None
    gas: _gas.GasParams | None
    effects: tuple = eqx.field(static=True)
    supply_names: tuple = eqx.field(static=True)

    @property
    def n_tubes(self) -> int:
        return int(self.pm.shape[0])

    @property
    def n_supplies(self) -> int:
        return len(self.supply_names)

    def peak_pressure_pa(self):
        """``P_m`` of each tube, Pa."""
        return self.pm * self.pressure_scale

    def propagation_pressure_pa(self):
        """``P_p`` of each tube (with its shell), Pa."""
        return self.pp * self.pressure_scale


@eqx.filter_jit
def _rising_table(unit: Tube, lambda_peak, n: int):
    l1 = 1.0 + (lambda_peak - 1.0) * jnp.linspace(0.0, 1.0, n)
    p = jax.vmap(lambda x: pressure(unit, x))(l1)
    l2 = jax.vmap(lambda x: axial_stretch(unit, x))(l1)
    return p, l1**2 * l2, l2


def _material_key(material):
    leaves, treedef = jax.tree_util.tree_flatten(material)
    return (str(treedef), tuple(float(np.asarray(x)) for x in leaves))


def _bulge_data(material, ratios, shell_model):
    """Free result and ``{ratio: shelled row}`` for one material (eager, batched)."""
    unit = Tube(1.0, 0.05, 1.0, material)
    uniq = sorted(set(ratios))
    rows = {}
    free = None
    chunks = [uniq[i : i + BATCH] for i in range(0, max(len(uniq), 1), BATCH)] or [[]]
    for chunk in chunks:
        padded = np.full(BATCH, _PAD_RATIO)
        padded[: len(chunk)] = chunk
        free, shells = maxwell(unit, jnp.asarray(padded), shell_model=shell_model)
        for k, r in enumerate(chunk):
            rows[r] = jax.tree_util.tree_map(lambda x: np.asarray(x)[k], shells)
    return unit, free, rows


def _check_bulge(result, where_):
    if not bool(np.asarray(result.converged)):
        raise ValueError(f"{where_}: the Maxwell construction did not converge; refine the bulging knobs")


def deployment_model(
    network: Network,
    *,
    n_table: int = 129,
    shell_model: str = "sliding",
    stiff_compliance: float = STIFF_COMPLIANCE,
) -> DeploymentModel:
    """Build the per-tube data of ``network`` (eager; applies declared imperfections).

    Raises ``ValueError`` for a material without a propagating bulge (neo-Hookean, small
    ``Jm``), a shell that the core fills before its pressure peak (``R_s / R <= l1_m``: no
    bulging sequence), or an unconverged construction.
    """
    if not isinstance(network, Network):
        raise ValueError(f"network must be a jaxdeploy.physics.inflation.Network, got {type(network).__name__}")
    if not (isinstance(n_table, int) and n_table >= 8):
        raise ValueError(f"n_table must be an integer >= 8, got {n_table!r}")
    if not (np.isfinite(stiff_compliance) and stiff_compliance > 0):
        raise ValueError(f"stiff_compliance must be finite and > 0, got {stiff_compliance!r}; allowed range (0, inf)")
    elements = network.elements
    if network.imperfections is not None:
        elements = _imp.apply(network.imperfections, elements)

    groups: dict = {}
    for i, el in enumerate(elements):
        key = _material_key(el.tube.material)
        ratio = None
        if el.has_shell:
            ratio = float(np.asarray(el.shell_radius)) / float(np.asarray(el.tube.radius))
        groups.setdefault(key, (el.tube.material, []))[1].append((i, ratio))

    n = len(elements)
    cols = {k: np.zeros(n) for k in ("pm", "pp", "vu", "vb", "l2u", "l2b", "lam", "drop")}
    tables = [None] * n
    for key, (material, members) in groups.items():
        ratios = [r for _, r in members if r is not None]
        unit, free, rows = _bulge_data(material, ratios, shell_model)
        regime = int(np.asarray(free.regime))
        if regime != BULGING:
            raise ValueError(
                f"Inflatable.tube.material {type(material).__name__} has no propagating bulge "
                f"(regime {REGIMES[regime]}); a deployment sequence needs a peak and a stiffening branch"
            )
        _check_bulge(free, "free core")
        lam = float(np.asarray(free.lambda_peak))
        table = tuple(np.asarray(x) for x in _rising_table(unit, jnp.asarray(lam), n_table))
        for i, r in members:
            res = free if r is None else rows[r]
            if r is not None:
                if int(np.asarray(res.regime)) == SHELL_BELOW_PEAK:
                    raise ValueError(
                        f"Network.elements[{i}].shell_radius / R = {r:.4g} must be > the peak hoop stretch "
                        f"l1_m = {lam:.4g} (below it the core fills the shell before bulging: no sequence); "
                        f"allowed range ({lam:.4g}, inf)"
                    )
                _check_bulge(res, f"Network.elements[{i}]")
            cols["pm"][i] = float(np.asarray(free.p_peak))
            cols["pp"][i] = float(np.asarray(res.p_prop))
            cols["vu"][i] = float(np.asarray(res.v_unbulged))
            cols["vb"][i] = float(np.asarray(res.v_bulge))
            cols["l2u"][i] = float(np.asarray(res.lambda_unbulged_axial))
            cols["l2b"][i] = float(np.asarray(res.lambda_bulge_axial))
            cols["drop"][i] = float(np.asarray(res.drop))
            tables[i] = table

    radius = np.array([float(np.asarray(e.tube.radius)) for e in elements])
    length = np.array([float(np.asarray(e.tube.length)) for e in elements])
    vscale = np.array([float(np.asarray(volume_scale(e.tube))) for e in elements])
    pscale = np.array([float(np.asarray(pressure_scale(e.tube))) for e in elements])
    has_shell = np.array([e.has_shell for e in elements])
    ls = np.array([float(np.asarray(e.shell_length)) if e.has_shell else np.inf for e in elements])
    with np.errstate(divide="ignore", invalid="ignore"):
        s_cap = np.where(has_shell, (ls / length - cols["l2u"]) / (cols["l2b"] - cols["l2u"]), 1.0)
    s_cap = np.clip(s_cap, 0.0, 1.0)
    cap_length = np.where(has_shell, ls, length * cols["l2b"])
    del radius

    names = network.supply_names
    supply_index = np.array([names.index(e.supply) for e in elements], dtype=np.int32)
    v_ref = float(np.mean(vscale))
    p_ref = float(np.mean(pscale))

    effects = network.effects
    noise = None
    if "fluctuations" in effects:
        noise = _fl.params(network.fluctuations, v_ref)
    gas = None
    if "gas" in effects:
        gas = _gas.GasParams(
            dead_volume=jnp.asarray([float(s.gas.dead_volume) / v_ref if s.gas else 0.0 for s in network.supplies]),
            ambient=jnp.asarray([float(s.gas.ambient_pressure) / p_ref if s.gas else 1.0 for s in network.supplies]),
            moles=jnp.asarray([bool(s.gas and s.gas.control == "moles") for s in network.supplies]),
        )
    tab = [np.stack([t[k] for t in tables]) for k in range(3)]
    f = jnp.asarray
    return DeploymentModel(
        volume_scale=f(vscale),
        pressure_scale=f(pscale),
        length=f(length),
        cap_length=f(cap_length),
        has_shell=f(has_shell),
        pm=f(cols["pm"]),
        pp=f(cols["pp"]),
        vu=f(cols["vu"]),
        vb=f(cols["vb"]),
        v_peak=f(tab[1][:, -1]),
        l2u=f(cols["l2u"]),
        l2b=f(cols["l2b"]),
        s_cap=f(s_cap),
        drop=f(cols["drop"]),
        tab_p=f(tab[0]),
        tab_v=f(tab[1]),
        tab_l2=f(tab[2]),
        supply_index=f(supply_index),
        volume_ref=f(v_ref),
        pressure_ref=f(p_ref),
        stiff=f(float(stiff_compliance)),
        noise=noise,
        gas=gas,
        effects=effects,
        supply_names=names,
    )


def full_deployment_volume(model: DeploymentModel):
    """Injected volume (m^3, per supply) at which every tube sits at ``s_cap`` on its plateau.

    ``sum_i S_i [(1 - s_cap) v_u + s_cap v_b - 1]``: for shelled tubes, all at ``L_s``.
    """
    per = model.volume_scale * ((1.0 - model.s_cap) * model.vu + model.s_cap * model.vb - 1.0)
    return np.asarray(jax.ops.segment_sum(per, model.supply_index, num_segments=model.n_supplies))
