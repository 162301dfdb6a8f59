"""Continuum reference solver: planar Kirchhoff rods (inextensible, unshearable) integrated along arc
length with diffrax and shot to their boundary and joint conditions with optimistix Newton.

Supported: single elements with any combination of fixed/loaded end components (pinned, clamped,
free, roller), natural curvature and uniform distributed loads, and tree-like networks (children start
at their parent's end through rigid or pinned joints; loops only through the ground). Differentiable
in every numeric input by the implicit function theorem.

Accuracy: float64 defaults (ODE rtol 1e-10) reproduce the elliptic-integral elastica to about
1e-10 relative; float32 defaults (rtol 1e-5) to about 1e-6. Cost: 5-15 s compilation per topology and
configuration, then a few ms per solve (``benchmarks/RESULTS_rods.md``).
"""

from jaxdeploy.rods.continuum._closed_form import PinnedElastica, elastica_closed_form
from jaxdeploy.rods.continuum._conditions import EndCondition, clamped, free, pinned, roller
from jaxdeploy.rods.continuum._guess import straight_guess
from jaxdeploy.rods.continuum._network import ShootingElement, Topology, topology
from jaxdeploy.rods.continuum._scenes import (
    elastica_chord_guess,
    elastica_force_angle_guess,
    midspan_amplitude,
    solve_cantilever,
    solve_elastica_chord,
    solve_elastica_force,
)
from jaxdeploy.rods.continuum._shooting import ContinuumResult, ShootingConfig, solve_network

__all__ = [
    "ContinuumResult", "ShootingElement", "EndCondition", "PinnedElastica", "ShootingConfig", "Topology",
    "clamped", "elastica_chord_guess", "elastica_force_angle_guess", "free", "midspan_amplitude", "pinned", "elastica_closed_form", "roller",
    "solve_cantilever", "solve_elastica_chord", "solve_elastica_force", "solve_network", "straight_guess", "topology",
]
