"""Three-point bending of one element (Fig. 3a-b analogue).

Scene: a beam of length ``length`` (m) resting on two frictionless supports a ``span``
apart (``slider`` supports: the beam slides over them, the contact points move along the
beam), a dead central force ``F`` (N) downward, the midpoint held on the symmetry axis.
Small deflection: ``F = 48 B delta / span^3`` (Euler-Bernoulli). At large deflection the
elastica softens: the beam slides in over the supports, the reactions tilt with the beam,
and ``F(delta)`` falls below the line, by 1 % near ``delta/span ~ 0.036``; beyond a maximum
force (``delta/span ~ 0.2`` here) no equilibrium exists: the beam slips through (flagged unconverged).
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from jaxdeploy import _validate as V
from jaxdeploy.rods.planar.discrete import assemble
from jaxdeploy.rods.planar.scene import Element, PointLoad, Scene, Supply, Support
from jaxdeploy.rods.planar.solve import continuation, stack_models
from jaxdeploy.rods.core.stiffness import AbstractStiffnessLaw, LinearStiffness

__all__ = ["three_point_bending_scene", "three_point_curve", "midspan_deflection"]

#: Default law, of the order of the paper's elements (B ~ 1e-3 N m^2 at ~100 kPa).
DEFAULT_LAW = LinearStiffness(offset=1e-4, slope=1e-8)


def three_point_bending_scene(force, pressure, span=0.14, law: AbstractStiffnessLaw | None = None,
                              length=0.175) -> Scene:
    """Beam of ``length`` (m) on supply ``pressure`` (Pa) over supports ``span`` (m) apart,
    central force ``force`` (N). The beam's arc-length origin is at x = -length/2."""
    V.positive("span", span)
    V.positive("length", length)
    V.greater_than("length", length, span, "span")
    law = DEFAULT_LAW if law is None else law
    f = 0.5 * span / length
    return Scene(
        elements=[Element("beam", length, "supply", law, start=(-0.5 * length, 0.0))],
        supplies=[Supply("supply", pressure)],
        supports=[Support("left", "slider", "beam", 0.5 - f, (-0.5 * span, 0.0), 0.0),
                  Support("right", "slider", "beam", 0.5 + f, (0.5 * span, 0.0), 0.0),
                  Support("axis", "roller", "beam", 0.5, (0.0, 0.0), np.pi / 2)],
        loads=[PointLoad("press", "beam", 0.5, jnp.stack([jnp.zeros(()), -jnp.asarray(force, float)]))],
    )


def midspan_deflection(eq):
    """Downward deflection (m) of the beam's midspan node (even segment counts)."""
    nodes = eq.nodes[..., 0, :, :]
    n = nodes.shape[-2] - 1
    return -nodes[..., n // 2, 1]


def three_point_curve(pressure, forces, span=0.14, law=None, n_segments=32, length=0.175):
    """Force-deflection curve at one pressure by continuation in force.

    Returns ``(deflection (m), converged)`` arrays matching ``forces``."""
    forces = np.asarray(forces, float)
    V.nonnegative("forces", forces)
    models = stack_models([assemble(three_point_bending_scene(f, pressure, span, law, length), n_segments) for f in forces])
    eqs = continuation(models, stability=False)
    return midspan_deflection(eqs), eqs.converged
