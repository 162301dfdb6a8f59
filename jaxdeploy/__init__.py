"""jaxdeploy: differentiable inverse design of soft deployable core-shell inflatables (JAX).

The public API is re-exported here; each layer lives in its own module (see DESIGN notes in
the README). Importing jaxdeploy never changes JAX's global configuration: turn on float64
yourself (``jax.config.update("jax_enable_x64", True)``) for the accuracies quoted in the
docstrings.
"""

from jaxdeploy.materials import Gent, Material, MooneyRivlin, NeoHookean, Ogden, latex
from jaxdeploy.tube import Tube, extrema, pressure, volume, axial_stretch, pressure_scale
from jaxdeploy.bulging import BulgeResult, bulge, master_curve, maxwell, REGIMES

__version__ = "0.1.0"
from jaxdeploy import inflation  # noqa: E402,F401  (deployment sequences, issue 4)
from jaxdeploy import continuum  # noqa: E402,F401  (continuum reference rod solver, issue 3)
from jaxdeploy.scene import Element, Joint, PointLoad, Scene, Supply, Support, Tie, Torque  # noqa: E402,F401  (rod networks, issue 3; see also jaxdeploy.rods, .solve, .stiffness, .scenes)
from jaxdeploy import design  # noqa: E402,F401  (inverse design: jaxdeploy.design)
