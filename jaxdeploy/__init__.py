"""jaxdeploy: differentiable inverse design of soft deployable core-shell inflatables (JAX).

The public API is re-exported here; each layer lives in its own module or subpackage:
``materials`` -> ``tube`` -> ``bulging`` -> ``inflation`` (deployment sequences);
``stiffness`` -> ``scene`` -> ``rods`` -> ``solve`` (rod networks), ``continuum`` (shooting
reference), ``scenes`` (the paper's beam scenes), ``design`` (inverse design, sensitivity,
sweeps), ``plot`` and ``cli``. Importing jaxdeploy never changes JAX's global configuration:
turn on float64 yourself (``jax.config.update("jax_enable_x64", True)``) for the accuracies
quoted in the docstrings.
"""

from jaxdeploy import design
from jaxdeploy.physics import inflation
from jaxdeploy.rods import continuum
from jaxdeploy.physics.bulging import REGIMES, BulgeResult, bulge, master_curve, maxwell
from jaxdeploy.physics.materials import Gent, Material, MooneyRivlin, NeoHookean, Ogden, latex
from jaxdeploy.rods.scene import Element, Joint, PointLoad, Scene, Supply, Support, Tie, Torque
from jaxdeploy.physics.tube import Tube, axial_stretch, extrema, pressure, pressure_scale, volume, volume_scale

__version__ = "0.1.0"
