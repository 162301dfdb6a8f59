"""A winglike vein network (Fig. 1 analogue): eight elements from a clamped root.

Layout (m, rad): a spar of three elements ``s1, s2, s3`` along +x from the root (clamped at
the origin), joined rigidly at ``J1, J2``; three veins ``v1, v2, v3`` leave the spar rigidly
at ``J1``, ``J2`` and the spar tip ``J3`` towards the trailing edge; two trailing-edge
elements ``t1`` (v1 tip to v2 tip) and ``t2`` (v2 tip to v3 tip) are pinned to the vein tips.
Closed loops: ``s2 v2 t1 v1`` and ``s3 v3 t2 v2``; both joint kinds. Every element carries its
weight (N/m, along -y), so the deployed shape depends on the pressures through ``B_eq(P)``:
soft at low pressure (sagging), stiff at high pressure. Optional membrane ties (tension-only,
inextensible, taut in the layout) between the spar and the trailing edge.

Element lengths and pressures are arguments (the inverse-design layer optimises them).
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from jaxdeploy import _validate as V
from jaxdeploy.rods.planar.discrete import assemble
from jaxdeploy.rods.planar.scene import Element, Joint, Scene, Supply, Support, Tie
from jaxdeploy.rods.planar.solve import continuation, stack_models
from jaxdeploy.rods.scenes.three_point import DEFAULT_LAW

__all__ = ["WING_ELEMENTS", "DEFAULT_WING_LENGTHS", "wing_scene", "wing_shapes"]

WING_ELEMENTS = ("s1", "s2", "s3", "v1", "v2", "v3", "t1", "t2")
_VEIN_ANGLES = (-np.pi / 3, -np.pi / 3, -np.pi / 2)


def _default_lengths():
    s = [0.175, 0.175, 0.175]
    v = [0.175, 0.15, 0.12]
    J = np.array([[0.175, 0.0], [0.35, 0.0], [0.525, 0.0]])
    T = [J[i] + v[i] * np.array([np.cos(a), np.sin(a)]) for i, a in enumerate(_VEIN_ANGLES)]
    return s + v + [float(np.linalg.norm(T[1] - T[0])), float(np.linalg.norm(T[2] - T[1]))]


#: Lengths (m) for which the layout closes exactly.
DEFAULT_WING_LENGTHS = tuple(_default_lengths())


def wing_scene(lengths=None, pressures=1e5, weight=0.002, law=None, membrane=False) -> Scene:
    """Wing scene. ``lengths``: 8 lengths (m) in :data:`WING_ELEMENTS` order (default
    :data:`DEFAULT_WING_LENGTHS`); ``pressures``: one pressure (Pa) or 8 (one supply per
    element, named ``P_<element>``); ``weight``: N/m on every element (None: no gravity);
    ``law``: B(P) law (default ``B = 1e-4 + 1e-8 P`` N m^2); ``membrane``: add two ties."""
    lengths = DEFAULT_WING_LENGTHS if lengths is None else lengths
    if len(lengths) != 8:
        raise ValueError(f"lengths must hold 8 values (elements {list(WING_ELEMENTS)}), got {len(lengths)}")
    V.positive("lengths", lengths if V.is_concrete(lengths) else 1.0)
    P = jnp.broadcast_to(jnp.asarray(pressures, float), (8,))
    law = DEFAULT_LAW if law is None else law
    # layout (used as the initial guess and for the rigid offsets): the default geometry
    L = [float(x) if V.is_concrete(x) else d for x, d in zip(lengths, DEFAULT_WING_LENGTHS)]
    J = [np.array([L[0], 0.0]), np.array([L[0] + L[1], 0.0]), np.array([L[0] + L[1] + L[2], 0.0])]
    T = [J[i] + L[3 + i] * np.array([np.cos(a), np.sin(a)]) for i, a in enumerate(_VEIN_ANGLES)]
    ang = lambda a, b: float(np.arctan2(*(b - a)[::-1]))  # noqa: E731
    starts = [(0.0, 0.0), J[0], J[1], J[0], J[1], J[2], T[0], T[1]]
    angles = [0.0, 0.0, 0.0, *_VEIN_ANGLES, ang(T[0], T[1]), ang(T[1], T[2])]
    els = [Element(n, lengths[i], f"P_{n}", law, start=tuple(starts[i]), angle=angles[i], weight=weight)
           for i, n in enumerate(WING_ELEMENTS)]
    joints = [
        Joint("J1", "rigid", [("s1", 1.0), ("s2", 0.0), ("v1", 0.0)]),
        Joint("J2", "rigid", [("s2", 1.0), ("s3", 0.0), ("v2", 0.0)]),
        Joint("J3", "rigid", [("s3", 1.0), ("v3", 0.0)]),
        Joint("T1", "pinned", [("v1", 1.0), ("t1", 0.0)]),
        Joint("T2", "pinned", [("v2", 1.0), ("t1", 1.0), ("t2", 0.0)]),
        Joint("T3", "pinned", [("v3", 1.0), ("t2", 1.0)]),
    ]
    ties = []
    if membrane:
        mid = lambda p, q: float(np.linalg.norm(p - q))  # noqa: E731
        ties = [Tie("m1", ("s2", 0.5), ("t1", 0.5), mid((J[0] + J[1]) / 2, (T[0] + T[1]) / 2)),
                Tie("m2", ("s3", 0.5), ("t2", 0.5), mid((J[1] + J[2]) / 2, (T[1] + T[2]) / 2))]
    return Scene(els, [Supply(f"P_{n}", P[i]) for i, n in enumerate(WING_ELEMENTS)], joints=joints,
                 supports=[Support("root", "clamped", "s1", 0.0, (0.0, 0.0), 0.0)], ties=ties)


def wing_shapes(pressures, n_segments=16, **kw):
    """Deployed shapes at each uniform pressure (Pa), by continuation from the highest.

    Returns ``(nodes (n_pressures, 8, n_segments + 1, 2) in m, converged, stable)`` in the
    order given."""
    pressures = np.asarray(pressures, float).reshape(-1)
    V.positive("pressures", pressures)
    order = np.argsort(-pressures)
    models = stack_models([assemble(wing_scene(pressures=p, **kw), n_segments) for p in pressures[order]])
    eqs = continuation(models)
    inv = np.argsort(order)
    return np.asarray(eqs.nodes)[inv], np.asarray(eqs.converged)[inv], np.asarray(eqs.stable)[inv]
