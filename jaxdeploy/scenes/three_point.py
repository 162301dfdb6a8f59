"""Three-point bending of one element (Fig. 3a-b analogue).

Scene: a beam of span ``L`` (m) pinned at ``s = 0``, on a roller sliding along x at
``s = L`` (its end slides over the support line), central dead force ``F`` (N) downward.
Small deflection: ``F = 48 B delta / L^3`` (Euler-Bernoulli). At large deflection the
end-supported elastica departs from the linear law (each half is a cantilever under a
vertical end load, whose deflection saturates: the curve bends *above* the line); the
departure exceeds 1 % near ``delta/L ~ 0.04``.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from .. import _validate as V
from ..rods import assemble
from ..scene import Element, PointLoad, Scene, Supply, Support
from ..solve import continuation, stack_models
from ..stiffness import AbstractStiffnessLaw, LinearStiffness

__all__ = ["three_point_bending_scene", "three_point_curve", "midspan_deflection"]

#: Default law, of the order of the paper's elements (B ~ 1e-3 N m^2 at ~100 kPa).
DEFAULT_LAW = LinearStiffness(offset=1e-4, slope=1e-8)


def three_point_bending_scene(force, pressure, span=0.175, law: AbstractStiffnessLaw | None = None) -> Scene:
    """Beam of span ``span`` (m) on supply pressure ``pressure`` (Pa), central force ``force`` (N)."""
    V.positive("span", span)
    law = DEFAULT_LAW if law is None else law
    return Scene(
        elements=[Element("beam", span, "supply", law)],
        supplies=[Supply("supply", pressure)],
        supports=[Support("left", "pinned", "beam", 0.0, (0.0, 0.0)),
                  Support("right", "roller", "beam", 1.0, (span, 0.0), 0.0)],
        loads=[PointLoad("press", "beam", 0.5, jnp.stack([jnp.zeros(()), -jnp.asarray(force, float)]))],
    )


def midspan_deflection(eq):
    """Downward deflection (m) of the beam's midspan node (even segment counts)."""
    nodes = eq.nodes[..., 0, :, :]
    n = nodes.shape[-2] - 1
    return -nodes[..., n // 2, 1]


def three_point_curve(pressure, forces, span=0.175, law=None, n_segments=32):
    """Force-deflection curve at one pressure by continuation in force.

    Returns ``(deflection (m), converged)`` arrays matching ``forces``."""
    forces = np.asarray(forces, float)
    V.nonnegative("forces", forces)
    models = stack_models([assemble(three_point_bending_scene(f, pressure, span, law), n_segments) for f in forces])
    eqs = continuation(models, stability=False)
    return midspan_deflection(eqs), eqs.converged
