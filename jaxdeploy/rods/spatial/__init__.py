"""Spatial (3D) Kirchhoff rods: inextensible, unshearable, isotropic bending ``B``, twist ``C``
(``docs/theory/gridshells.md#spatial-rods``), in reduced coordinates (edge frames as Cayley vectors, nodes
reconstructed: exactly inextensible), networks with ball / scissor / rigid joints, clamped /
pinned / roller supports, dead point loads, optional gravity and natural curvature.

``_frames``: quaternions and the discrete Darboux vector; ``_model``: unknowns, energies and
constraints over index arrays; ``_assemble``: index-based specifications -> model;
``_solve``: KKT Newton (optimistix, lineax), stability, implicit gradients; ``_contact``: declared
frictionless contact (candidates, node-segment / segment-segment / node-plane gaps, report);
``scene``: the JSON scene (:class:`~jaxdeploy.rods.spatial.scene.Scene3D`, assembled by
:func:`jaxdeploy.rods.assemble`).

The verbs and the result are the planar ones (``docs/architecture.md#one-vocabulary``):
``solve(model, guess, ...)`` returns an :class:`Equilibrium` with the fields of
:class:`jaxdeploy.rods.core.equilibrium.Equilibrium`; ``energy(model, x)``,
``constraints(model, x)``, ``lagrangian(model, x, lam, mu)``. Former names (``solve3``,
``Equilibrium3``, ``Equilibrium.steps``, ``assemble(..., segments=)``) warn once.
The modules with a leading underscore are this package's own: import from
``jaxdeploy.rods.spatial`` (its public names below), never from them.
"""

from jaxdeploy.rods.spatial._contact import (ContactItem3, ContactSet3, SegmentCandidate, contact_gaps3, contact_scales,
                                             contact_report3, refresh_contact3, with_contact)
from jaxdeploy.rods.spatial._assemble import TWIST_RATIO, Joint3, Load3, Rod3, Support3, Torque3, assemble, initial_guess
from jaxdeploy.rods.spatial._frames import cayley, darboux, directors, frame_from_tangent, qmul, qrotate
from jaxdeploy.rods.spatial._model import (SpatialModel, axial_strain, constraints, constraints_of, energy, energy_of,
                                           frames, nodes, torque_energy)
from jaxdeploy.rods.spatial._solve import (DENSE_STABILITY_MAX, Equilibrium, kkt_residual, lagrangian, solve, solve3,
                                           sparse_stability3, stability3)
from jaxdeploy._deprecate import module_getattr
from jaxdeploy.rods.spatial._model import stretches
from jaxdeploy.rods.spatial._stretch import (CORE_RATIO, DEPLOYED_RATIO, bare_tube_axial_stiffness,
                                             element_axial_stiffness, with_stretch)

__all__ = [
    "TWIST_RATIO", "Joint3", "Load3", "Rod3", "Support3", "Torque3", "assemble", "initial_guess",
    "cayley", "darboux", "directors", "frame_from_tangent", "qmul", "qrotate",
    "SpatialModel", "axial_strain", "constraints", "constraints_of", "energy", "energy_of", "frames", "nodes",
    "torque_energy",
    "DENSE_STABILITY_MAX", "Equilibrium", "kkt_residual", "lagrangian", "solve", "stability3", "sparse_stability3",
    "ContactItem3", "ContactSet3", "SegmentCandidate", "contact_gaps3", "contact_scales", "contact_report3", "refresh_contact3",
    "with_contact", "stretches", "with_stretch",
    "CORE_RATIO", "DEPLOYED_RATIO", "bare_tube_axial_stiffness", "element_axial_stiffness",
]

__getattr__ = module_getattr(__name__, {"Equilibrium3": (f"{__name__}.Equilibrium", lambda: Equilibrium)})
