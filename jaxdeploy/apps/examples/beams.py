"""Runners of the paper's beam examples (Fig. 3a-b three-point bending, the Fig. 1 wing), shared
by the command line (``jaxdeploy three-point``, ``jaxdeploy wing``), the reproduction report and
the ``design_examples/`` scripts."""

from __future__ import annotations

__all__ = ["run_three_point", "run_wing"]


def run_three_point(pressures, span=0.14, max_deflection_ratio=0.12, n_forces=24, n_segments=32):
    """Force-deflection curves at each pressure and the B_eq(P) fit (small-deflection range)."""
    import numpy as np

    from jaxdeploy.rods.scenes.three_point import DEFAULT_LAW, three_point_curve
    from jaxdeploy.rods.core.stiffness import fit_three_point_bending

    curves = []
    for P in pressures:
        B = float(DEFAULT_LAW(P))
        F = 48 * B * max_deflection_ratio / span**2 * np.linspace(0.0, 1.0, n_forces + 1) ** 2
        d, ok = three_point_curve(P, F, span, n_segments=n_segments)
        curves.append((float(P), F, np.asarray(d), np.asarray(ok)))
    fit = fit_three_point_bending(span, [c[0] for c in curves], [c[2][c[3]] for c in curves],
                                  [c[1][c[3]] for c in curves], max_deflection_ratio=0.02)
    return curves, fit


def run_wing(pressures, n_segments=16, membrane=False):
    """The wing network deployed at each supply pressure (Pa): ``(nodes (m), converged, stable)``
    per pressure (:func:`jaxdeploy.rods.scenes.wing.wing_shapes`)."""
    from jaxdeploy.rods.scenes.wing import wing_shapes

    return wing_shapes(pressures, n_segments=n_segments, membrane=membrane)
