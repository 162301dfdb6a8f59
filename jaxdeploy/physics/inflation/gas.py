"""Effect ``"gas"``: an isothermal ideal-gas pocket of dead volume ``V_d`` in a supply.

The tubes hold an incompressible fluid; the supply line traps a gas pocket of volume ``V_d``
at ambient pressure ``P_a`` (absolute, Pa) in the reference state. At gauge pressure ``P``
the pocket obeys Boyle's law ``(P_a + P) V_g = n R T`` (isothermal ideal gas), and volume
conservation reads ``sum_i dV_i + dV_supply(P) = V_inj`` with

* ``control="stroke"`` (a syringe stroke of swept volume ``V_inj``; the pocket holds fixed
  moles ``P_a V_d / RT``): ``dV_supply = V_d - V_g = V_d P / (P_a + P)``. As ``V_d -> 0`` this
  is exactly the incompressible case.
* ``control="moles"`` (a gas pump injects moles ``n = P_a V_inj / RT`` into the pocket, i.e.
  ``V_inj`` is the injected gas volume measured at ambient pressure):
  ``dV_supply = (V_d + V_inj) P / (P_a + P)``; the injected gas itself is compressed, so the
  limit ``V_d -> 0`` is a gas-driven (not incompressible) supply.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp

from jaxdeploy import _validate

__all__ = ["CONTROLS", "P_ATM", "Gas", "GasParams", "supply_volume_change"]

CONTROLS = ("stroke", "moles")
#: Standard atmosphere, Pa.
P_ATM = 101325.0


class Gas(eqx.Module):
    """``dead_volume`` ``V_d`` (m^3, >= 0), ``ambient_pressure`` ``P_a`` (Pa absolute, > 0), ``control``."""

    dead_volume: float = 1e-6
    ambient_pressure: float = P_ATM
    control: str = eqx.field(default="stroke", static=True)

    def __check_init__(self):
        _validate.nonnegative("Gas.dead_volume", self.dead_volume)
        _validate.positive("Gas.ambient_pressure", self.ambient_pressure)
        _validate.one_of("Gas.control", self.control, CONTROLS)


class GasParams(eqx.Module):
    """Per supply, normalised: dead volume (reference volumes), ambient (reference pressures), moles flag."""

    dead_volume: jax.Array
    ambient: jax.Array
    moles: jax.Array


def supply_volume_change(gas: GasParams, pressure, injected):
    """``dV_supply`` and ``d dV_supply / dP`` (normalised units), vectorised over supplies."""
    c = gas.dead_volume + jnp.where(gas.moles, injected, 0.0)
    denom = gas.ambient + pressure
    return c * pressure / denom, c * gas.ambient / denom**2
