"""Network description: tubes (elements) with optional shells, joined to declared supplies.

A :class:`Network` is a plain description in SI units, validated eagerly (``ValueError``
naming the field, its value and the allowed range). Effects are declared, never implied:
``imperfections`` and ``fluctuations`` are ``None`` unless given, gas compressibility lives on
a :class:`SupplyLine` only when that supply carries a :class:`~jaxdeploy.physics.inflation.gas.Gas`, and
several supplies are an effect of their own (``"supplies"``). :attr:`Network.effects` lists
the declared effect names; :func:`jaxdeploy.physics.inflation.deployment_model` records them, statically, on
the assembled model, and the compiled sequence contains exactly those terms.
"""

from __future__ import annotations

import math

import equinox as eqx
import numpy as np

from jaxdeploy import _validate
from jaxdeploy.physics.inflation.fluctuations import Fluctuations
from jaxdeploy.physics.inflation.gas import Gas
from jaxdeploy.physics.inflation.imperfections import Imperfections
from jaxdeploy.physics.tube import Tube

__all__ = ["EFFECTS", "SupplyLine", "Inflatable", "Network", "check_injection", "finite_positive"]

#: Every effect name a network can declare.
EFFECTS = ("imperfections", "fluctuations", "gas", "supplies")


class SupplyLine(eqx.Module):
    """A pressure supply (a syringe pump and its line). ``name`` identifies it.

    ``gas``: ``None`` (incompressible fluid, the default control: injected volume) or a
    :class:`~jaxdeploy.physics.inflation.gas.Gas` (a compressible gas pocket in the line).
    """

    name: str = eqx.field(default="main", static=True)
    gas: Gas | None = None

    def __check_init__(self):
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"SupplyLine.name must be a non-empty string, got {self.name!r}")
        if self.gas is not None and not isinstance(self.gas, Gas):
            raise ValueError(f"SupplyLine.gas must be None or a Gas, got {type(self.gas).__name__}")


class Inflatable(eqx.Module):
    """One core-shell inflatable: a core :class:`~jaxdeploy.physics.tube.Tube` and an optional shell.

    ``shell_radius`` ``R_s`` (m, > ``R``) and ``shell_length`` ``L_s`` (m, > ``L``) come
    together or not at all; ``supply`` names the :class:`SupplyLine` the tube is joined to.
    """

    tube: Tube
    shell_radius: float | None = None
    shell_length: float | None = None
    supply: str = eqx.field(default="main", static=True)

    def __check_init__(self):
        if not isinstance(self.tube, Tube):
            raise ValueError(f"Inflatable.tube must be a jaxdeploy Tube, got {type(self.tube).__name__}")
        if (self.shell_radius is None) != (self.shell_length is None):
            raise ValueError(
                "Inflatable.shell_radius and Inflatable.shell_length must be given together, got "
                f"shell_radius={self.shell_radius!r}, shell_length={self.shell_length!r}"
            )
        if self.shell_radius is not None:
            _validate.positive("Inflatable.shell_radius", self.shell_radius)
            _validate.positive("Inflatable.shell_length", self.shell_length)
            r, rs = float(np.asarray(self.tube.radius)), float(np.asarray(self.shell_radius))
            if not rs > r:
                raise ValueError(
                    f"Inflatable.shell_radius must be > the core radius R = {r} m (a shell narrower than "
                    f"its core), got {rs} m; allowed range ({r}, inf)"
                )
            ln, ls = float(np.asarray(self.tube.length)), float(np.asarray(self.shell_length))
            if not ls > ln:
                raise ValueError(
                    f"Inflatable.shell_length must be > the core length L = {ln} m, got {ls} m; "
                    f"allowed range ({ln}, inf)"
                )

    @property
    def has_shell(self) -> bool:
        return self.shell_radius is not None


class Network(eqx.Module):
    """Tubes on supplies, with the declared effects.

    ``elements``: a non-empty tuple of :class:`Inflatable`. ``supplies``: the declared supplies
    (default one, named ``"main"``); each element's ``supply`` must name one of them.
    ``imperfections``/``fluctuations``: ``None`` (not simulated) or the effect's parameters.
    """

    elements: tuple
    supplies: tuple = (SupplyLine(),)
    imperfections: Imperfections | None = None
    fluctuations: Fluctuations | None = None

    def __check_init__(self):
        if not isinstance(self.elements, tuple) or len(self.elements) == 0:
            n = len(self.elements) if isinstance(self.elements, (tuple, list)) else self.elements
            raise ValueError(f"Network.elements must be a non-empty tuple of Inflatable (at least 1 tube), got {n!r}")
        for i, el in enumerate(self.elements):
            if not isinstance(el, Inflatable):
                raise ValueError(f"Network.elements[{i}] must be an Inflatable, got {type(el).__name__}")
        if not isinstance(self.supplies, tuple) or len(self.supplies) == 0:
            raise ValueError(f"Network.supplies must be a non-empty tuple of SupplyLine, got {self.supplies!r}")
        names = [s.name for s in self.supplies]
        if len(set(names)) != len(names):
            raise ValueError(f"Network.supplies names must be unique, got {names}")
        for i, el in enumerate(self.elements):
            if el.supply not in names:
                raise ValueError(
                    f"Network.elements[{i}].supply must be one of the declared supplies {tuple(names)}, "
                    f"got {el.supply!r} (an undeclared supply)"
                )
        if self.imperfections is not None and not isinstance(self.imperfections, Imperfections):
            raise ValueError("Network.imperfections must be None or an Imperfections")
        if self.fluctuations is not None and not isinstance(self.fluctuations, Fluctuations):
            raise ValueError("Network.fluctuations must be None or a Fluctuations")

    @property
    def supply_names(self) -> tuple:
        return tuple(s.name for s in self.supplies)

    @property
    def effects(self) -> tuple:
        """Declared effect names, in the order of :data:`EFFECTS`."""
        declared = {
            "imperfections": self.imperfections is not None,
            "fluctuations": self.fluctuations is not None,
            "gas": any(s.gas is not None for s in self.supplies),
            "supplies": len(self.supplies) > 1,
        }
        return tuple(name for name in EFFECTS if declared[name])


def check_injection(name: str, injected) -> np.ndarray:
    """Eager check of an injection schedule: finite and >= 0 (m^3, or m^3 of gas at ambient)."""
    arr = np.asarray(injected, dtype=float)
    if arr.ndim not in (1, 2) or arr.shape[0] < 1:
        raise ValueError(f"{name} must be a 1-D (steps) or 2-D (steps, supplies) array with >= 1 step, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = arr[~np.isfinite(arr)].ravel()[0]
        raise ValueError(f"{name} must be finite, got {bad}; allowed range [0, inf)")
    if np.any(arr < 0):
        raise ValueError(f"{name} must be >= 0 (volume injected since the reference state), got {arr.min()}; allowed range [0, inf)")
    return arr


def finite_positive(name: str, value) -> float:
    value = float(value)
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be finite and > 0, got {value}; allowed range (0, inf)")
    return value
