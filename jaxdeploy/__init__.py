"""jaxdeploy: differentiable inverse design of soft deployable core-shell inflatables (JAX).

Layers, each importing only the ones before it (``tests/test_layers.py`` checks it;
``docs/architecture.md`` draws them):

* base modules: ``jaxdeploy.results`` (the ``RESULTS`` outcome codes), ``jaxdeploy.jsonio``
  (strict JSON), ``jaxdeploy._roots``, ``jaxdeploy._validate`` and ``jaxdeploy._deprecate`` (private);
* ``jaxdeploy.physics``: ``materials`` -> ``tube`` -> ``bulging`` -> ``inflation``;
* ``jaxdeploy.rods``: ``core`` (shared linear algebra, Newton, stiffness laws), ``planar``,
  ``spatial``, ``gridshell``, ``path``, the ``continuum`` reference solver and the paper's ``scenes``;
* ``jaxdeploy.design``: parameters, objectives, problems, optimisers, specs, sensitivity, sweeps;
* ``jaxdeploy.apps``: worked examples, plotting and the command line.

The names below are the curated surface, re-exported lazily (PEP 562): ``import jaxdeploy`` costs
nothing until a name is used, so the command line imports only what a subcommand needs. The rods
verbs: ``assemble(scene, n_segments=...)``, ``solve(model, ...)``, ``deployment_path(scene, ...)``;
the scenes ``Scene`` (planar) and ``Scene3D`` with their items, the target surfaces of gridshells
(``hemisphere``, ``paraboloid``, ...); the design job: ``load_spec`` -> ``Problem`` ->
``optimize`` (or ``run_spec``); outcomes: ``RESULTS``. Importing jaxdeploy never changes JAX's
global configuration: turn on float64 yourself (``jax.config.update("jax_enable_x64", True)``)
for the accuracies quoted in the docstrings. Documentation: ``docs/`` in the project
(``docs/index.md``).
"""

import importlib

__version__ = "0.1.0"

_EXPORTS = {
    "jaxdeploy.results": ("RESULTS",),
    "jaxdeploy.physics.bulging": ("REGIMES", "BulgeResult", "bulge", "master_curve", "maxwell"),
    "jaxdeploy.physics.materials": ("Gent", "Material", "MooneyRivlin", "NeoHookean", "Ogden", "latex"),
    "jaxdeploy.physics.tube": ("Tube", "axial_stretch", "extrema", "pressure", "pressure_scale", "volume",
                               "volume_scale"),
    "jaxdeploy.rods.planar.scene": ("Element", "Joint", "PointLoad", "Scene", "Supply", "Support", "Tie", "Torque"),
    "jaxdeploy.rods.spatial.scene": ("Scene3D",),
    "jaxdeploy.rods.api": ("assemble", "solve"),
    "jaxdeploy.rods.path": ("deployment_path",),
    "jaxdeploy.rods.gridshell.nets": ("AbstractSurface", "cylinder", "ellipsoid_cap", "hemisphere", "paraboloid",
                                      "spherical_cap"),
    "jaxdeploy.design": ("Problem", "optimize", "load_spec", "run_spec"),
}
_SUBPACKAGES = {"physics", "rods", "design", "apps", "results", "jsonio"}
_WHERE = {name: mod for mod, names in _EXPORTS.items() for name in names}

__all__ = sorted(_WHERE) + sorted(_SUBPACKAGES)


def __getattr__(name):
    if name in _WHERE:
        value = getattr(importlib.import_module(_WHERE[name]), name)
    elif name in _SUBPACKAGES:
        value = importlib.import_module(f"jaxdeploy.{name}")
    else:
        raise AttributeError(f"module 'jaxdeploy' has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__():
    return __all__
