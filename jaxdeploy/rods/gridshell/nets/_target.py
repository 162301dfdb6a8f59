"""The compass net on any target surface from a chosen apex and two generator directions, and
the report of where it comes closest to degenerating (``docs/theory/gridshells.md#nets-on-any-target``).

:func:`target_net` checks the step against the surface before it builds the net: the step must
be shorter than the generators' arc from the apex to the boundary (else the "net" has no cell),
and, for a surface fitted to samples, no shorter than their spacing (a net finer than its data
resolves shape the file does not hold). The compass construction itself
(:func:`~jaxdeploy.rods.gridshell.nets.chebyshev_net`) refuses a net whose corner angle leaves
``[min_angle, 180 deg - min_angle]``: that floor (default 2 degrees) is where the net is declared
degenerate (Hazzidakis: a cell cannot enclose a total curvature of 2 pi, so a large domain drives
the crossing angle to 0 or 180 degrees).

:func:`degeneracy_report` says how far a net is from that floor: the smallest and largest
crossing angle (between the two grid lines' central chords at a joint), the smallest corner
angle (between consecutive edges at a joint, the quantity the floor applies to), and where each
occurs (joint id, lattice index, position).
"""

from __future__ import annotations

import math

import numpy as np

from jaxdeploy.rods.gridshell.nets._compass import chebyshev_net, step_for_cells
from jaxdeploy.rods.gridshell.nets._fitted import FittedHeightSurface
from jaxdeploy.rods.gridshell.nets._net import ChebyshevNet
from jaxdeploy.rods.gridshell.nets._surfaces import AbstractSurface, ParametricSurface

__all__ = ["target_net", "degeneracy_report", "DEFAULT_MIN_ANGLE"]

#: The degeneracy floor (rad): the smallest admissible corner angle of a net (2 degrees).
DEFAULT_MIN_ANGLE = math.radians(2.0)


def _reframe(surface, apex, generators):
    if apex is None and generators is None:
        return surface
    if isinstance(surface, FittedHeightSurface):
        return surface.reframed(apex, generators)
    ap = surface.apex if apex is None else apex
    gen = surface.generators if generators is None else generators
    return ParametricSurface(lambda u, v: surface.point(_stack(u, v)), lambda u, v: surface.level(_stack(u, v)), ap, gen)


def _stack(u, v):
    import jax.numpy as jnp

    return jnp.stack([u, v])


def target_net(surface: AbstractSurface, *, step=None, cells=None, apex=None, generators=None,
               min_angle: float = DEFAULT_MIN_ANGLE):
    """``(net, surface)``: the compass net of ``surface`` from ``apex`` (parameter point; default
    the surface's own, for a file target its highest point) along ``generators`` (two parameter
    directions; default the surface's own, for a file target its footprint's principal axes), of
    edge ``step`` (m) or ``cells`` steps along the first generator (exactly one of them), and the
    surface carrying that apex and those generators. Raises ``ValueError`` naming the field for a
    step larger than the surface, a file surface too coarse for the step, or a degenerate net."""
    if not isinstance(surface, AbstractSurface):
        raise ValueError(f"surface must be a jaxdeploy.rods.gridshell.nets surface, got {surface!r}")
    if (step is None) == (cells is None):
        raise ValueError(f"give exactly one of step (m) or cells, got step={step!r}, cells={cells!r}")
    s = _reframe(surface, apex, generators)
    reach = min(2 * step_for_cells(s, 2, g) for g in (0, 1))
    if cells is not None:
        step = step_for_cells(s, cells)
    if not (isinstance(step, (int, float, np.floating)) and math.isfinite(step) and step > 0):
        raise ValueError(f"step must be a number > 0 (m), got {step!r}")
    if step >= reach:
        raise ValueError(f"step = {float(step):.4g} m is larger than the surface: the generators reach the boundary "
                         f"after {reach:.4g} m (step must be shorter)")
    if isinstance(s, FittedHeightSurface) and s.sample_spacing > step:
        raise ValueError(f"step = {float(step):.4g} m is finer than the surface file's sample spacing "
                         f"{s.sample_spacing:.4g} m: the file is too coarse for this step (refine the mesh or "
                         "take a larger step)")
    return chebyshev_net(s, float(step), min_angle=min_angle), s


def degeneracy_report(net: ChebyshevNet, min_angle: float = DEFAULT_MIN_ANGLE) -> dict:
    """Where ``net`` comes closest to degenerating (module docstring); angles in degrees,
    positions in m."""
    if not isinstance(net, ChebyshevNet):
        raise ValueError(f"net must be a ChebyshevNet, got {type(net).__name__}")
    grid = {tuple(int(c) for c in ij): k for k, ij in enumerate(net.index)}
    P = net.points
    corner = np.full(net.n_joints, math.pi / 2)
    for k, (i, j) in enumerate(net.index):
        nb = [grid.get((int(i) + di, int(j) + dj)) for di, dj in ((1, 0), (0, 1), (-1, 0), (0, -1))]
        for a in range(4):
            e1, e2 = nb[a], nb[(a + 1) % 4]
            if e1 is None or e2 is None:
                continue
            u, v = P[e1] - P[k], P[e2] - P[k]
            ang = math.atan2(np.linalg.norm(np.cross(u, v)), float(u @ v))
            corner[k] = min(corner[k], ang, math.pi - ang)
    w = net.crossing_angle
    kmin, kmax, kc = int(np.argmin(w)), int(np.argmax(w)), int(np.argmin(corner))

    def where(k):
        return {"joint": k, "index": [int(c) for c in net.index[k]], "point": [float(c) for c in P[k]]}

    return {
        "min_crossing_angle_deg": math.degrees(float(w[kmin])), "min_crossing_at": where(kmin),
        "max_crossing_angle_deg": math.degrees(float(w[kmax])), "max_crossing_at": where(kmax),
        "min_corner_angle_deg": math.degrees(float(corner[kc])), "min_corner_at": where(kc),
        "floor_deg": math.degrees(min_angle),
        "margin_deg": math.degrees(float(corner[kc]) - min_angle),
    }
