"""Chebyshev nets on smooth surfaces by the compass method (``docs/theory/gridshells.md#chebyshev-nets``).

``_surfaces``: target surfaces (built-ins and user height functions / parametrisations),
Gauss curvature; ``_fitted``: a smooth height surface fitted to samples (meshes, height grids);
``_target``: the net from a chosen apex and generators, and its degeneracy report; ``_compass``: the construction (:func:`chebyshev_net`); ``_net``: the
assembled net (joints, elements, grid lines, boundary attachments, flat pattern) and the
per-cell Hazzidakis check.
"""

from jaxdeploy.rods.gridshell.nets._compass import chebyshev_net, step_for_cells
from jaxdeploy.rods.gridshell.nets._fitted import FittedHeightSurface, fit_height_surface, polygon_level, principal_axes
from jaxdeploy.rods.gridshell.nets._net import ChebyshevNet, GridLine, cell_angle_defects, cell_curvature
from jaxdeploy.rods.gridshell.nets._surfaces import (
    AbstractSurface,
    Cylinder,
    HeightSurface,
    Paraboloid,
    ParametricSurface,
    StereographicCap,
    area_element,
    cylinder,
    ellipsoid_cap,
    gaussian_curvature,
    hemisphere,
    levels,
    paraboloid,
    points,
    spherical_cap,
    tangents,
)
from jaxdeploy.rods.gridshell.nets._target import DEFAULT_MIN_ANGLE, degeneracy_report, target_net

__all__ = [
    "FittedHeightSurface", "fit_height_surface", "polygon_level", "principal_axes",
    "DEFAULT_MIN_ANGLE", "degeneracy_report", "target_net",
    "chebyshev_net", "step_for_cells", "ChebyshevNet", "GridLine", "cell_angle_defects", "cell_curvature",
    "AbstractSurface", "Cylinder", "HeightSurface", "Paraboloid", "ParametricSurface", "StereographicCap",
    "area_element", "cylinder", "ellipsoid_cap", "gaussian_curvature", "hemisphere", "paraboloid", "spherical_cap",
    "levels", "points", "tangents",
]
