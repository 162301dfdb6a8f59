"""Declared stretching of spatial rods (``docs/theory/stretching.md``).

Without it the spatial rods are exactly inextensible (reduced coordinates: every edge keeps its
length ``h_e``). Declared (an axial stiffness per edge, ``SpatialModel.axial_EA``), every edge
gets one more unknown, its axial strain ``eps_e`` (dimensionless), its current length is
``h_e (1 + eps_e)`` (nodes are reconstructed with it; in the sparse maximal coordinates the
closure constraint uses it) and the energy gains

    U_s = sum_e (1/2) EA_e h_e eps_e^2                                  (J),

the linear (Hookean) law ``N_e = EA_e eps_e`` (N) of a rod of rest length ``h_e``: a rod of rest
length ``L`` held at length ``l`` carries ``N = EA (l - L) / L``. Bending and twist keep their
rest dual lengths (a stretched tube does not stiffen in bending here; a documented
simplification, relative error ``O(eps)``).

A partially deployed element (:func:`element_axial_stiffness`) is two springs in series: its
unbulged core of length ``l_u`` with the bare tube's ``EA`` and its deployed part of length
``l_d`` held by the taut shell, much stiffer (``deployed_ratio EA``); the element's uniform
``EA_eff`` reproduces the series compliance ``l / EA_eff = l_u / EA + l_d / (deployed_ratio EA)``.
"""

from __future__ import annotations

import math

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from jaxdeploy import _validate as V

__all__ = ["DEPLOYED_RATIO", "CORE_RATIO", "stretch_energy", "with_stretch", "bare_tube_axial_stiffness",
           "element_axial_stiffness", "check_axial_stiffness", "check_core_length"]

#: ``EA`` of a deployed part over the bare tube's (the shell is taut: 'stiff' rather than exact,
#: so that one compiled model serves every state; the error on a deployed element's length is
#: ``N / (DEPLOYED_RATIO EA)``, about 1e-6 strain at a gridshell's forces; larger ratios leave the
#: strain rows of the Newton residual unresolvable at the solver's tolerance in float64, see
#: ``docs/theory/stretching.md``).
DEPLOYED_RATIO = 1.0e3
#: The paper's shell-to-core length ratio ``L_s / L = 17.5 / 10`` (default ``core_length = L_s / 1.75``).
CORE_RATIO = 1.75


def stretch_energy(h, EA, eps):
    """``sum (1/2) EA h eps^2`` (J): edges of rest length ``h`` (m), axial stiffness ``EA`` (N),
    axial strain ``eps``."""
    return 0.5 * jnp.sum(EA * h * eps**2)


def check_axial_stiffness(name: str, EA) -> np.ndarray:
    """``EA`` (N) as a float array: finite and > 0 (``ValueError`` naming ``name`` otherwise)."""
    V.finite(name, EA)
    V.positive(name, EA)
    return np.asarray(EA, float)


def check_core_length(name: str, core_length, shell_length) -> float:
    """The core length (m): finite, > 0 and below the shell length ``L_s`` (an element grows from it)."""
    V.finite(name, core_length)
    V.positive(name, core_length)
    c, Ls = float(np.asarray(core_length)), float(np.asarray(shell_length))
    if not c < Ls:
        raise ValueError(f"{name} must be below the element's shell length L_s = {Ls!r} m (it grows from the core "
                         f"length to L_s), got {c!r} m")
    return c


def with_stretch(model, EA):
    """``model`` with stretching declared: ``EA`` (N, > 0, finite) one per edge or one for all.
    The unknowns gain one axial strain per edge (``model.n_x`` grows by ``n_edges``); an
    existing guess is extended with zero strains by :func:`jaxdeploy.rods.spatial.initial_guess`."""
    EA = check_axial_stiffness("axial_stiffness", EA)
    if EA.ndim > 1 or EA.size not in (1, model.n_edges):
        raise ValueError(f"axial_stiffness must be one value or one per edge ({model.n_edges}), got shape {EA.shape}")
    EA = jnp.asarray(np.broadcast_to(EA, (model.n_edges,)).copy())
    return eqx.tree_at(lambda m: m.axial_EA, model, EA, is_leaf=lambda x: x is None)


def bare_tube_axial_stiffness(tube) -> float:
    """Axial stiffness (N) of the bare rubber tube: ``EA = E 2 pi R H``, ``E = 3 mu``
    (incompressible, small strain), thin wall of mid radius ``R`` and thickness ``H``
    (``docs/theory/stretching.md``; the exact annulus ``pi ((R + H/2)^2 - (R - H/2)^2)`` is the same)."""
    mu = float(np.asarray(tube.material.mu))
    R, H = float(np.asarray(tube.radius)), float(np.asarray(tube.thickness))
    return 3.0 * mu * 2.0 * math.pi * R * H


def element_axial_stiffness(EA, length, core_length, shell_length, deployed_ratio: float = DEPLOYED_RATIO):
    """Effective uniform ``EA_eff`` (N) of elements of rest length ``length`` (m) grown from
    ``core_length`` to at most ``shell_length``: the deployed share ``f = (l - L) / (L_s - L)`` of
    the *core* is bulged, its unbulged core ``l_u = (1 - f) L`` has ``EA``, the deployed part
    ``l_d = l - l_u`` has ``deployed_ratio EA``; in series ``l / EA_eff = l_u / EA + l_d /
    (deployed_ratio EA)`` (module docstring). Arrays broadcast; NumPy (eager)."""
    EA, l, L, Ls = (np.asarray(a, float) for a in (EA, length, core_length, shell_length))
    f = np.clip((l - L) / (Ls - L), 0.0, 1.0)
    lu = (1.0 - f) * L
    ld = np.maximum(l - lu, 0.0)
    return l / (lu / EA + ld / (deployed_ratio * EA))
