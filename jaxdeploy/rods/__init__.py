"""Rods layer: scenes, discrete Kirchhoff rods, equilibria with stability and implicit gradients.

Packages, each one idea (``docs/architecture.md``):

* ``core``: what planar and spatial share (stiffness laws ``B(P)``, sparse KKT linear algebra,
  proximity and contact candidates, Richardson extrapolation);
* ``planar``: planar scenes, the reduced-coordinate model, its solve, stability and contact;
* ``spatial``: 3D rods (model, assembly, solve, contact) and their JSON scenes (``spatial.scene``);
* ``gridshell``: Chebyshev nets on surfaces (``gridshell.nets``) and gridshells built on them;
* ``path``: the deployment path along the inflation sequence;
* ``continuum`` (the shooting reference solver) and ``scenes`` (the paper's worked scenes).

Imports only the physics layer and the base modules (``jaxdeploy.results``, ``jaxdeploy.jsonio``).
Theory: ``docs/theory/rods.md``, ``docs/theory/gridshells.md``.

The verbs (:mod:`jaxdeploy.rods.api`, re-exported here lazily): ``assemble(scene, n_segments=...)``,
``solve(model, ...)``, ``energy(model, q)``, ``constraints(model, q)``, ``lagrangian(model, q, lam, mu)``,
one name each for planar and spatial models.
"""

import importlib

__all__ = ["assemble", "solve", "energy", "constraints", "lagrangian", "DENSE_STABILITY_MAX", "Equilibrium"]

_WHERE = {"assemble": "jaxdeploy.rods.api", "solve": "jaxdeploy.rods.api", "energy": "jaxdeploy.rods.api",
          "constraints": "jaxdeploy.rods.api", "lagrangian": "jaxdeploy.rods.api",
          "DENSE_STABILITY_MAX": "jaxdeploy.rods.core.equilibrium", "Equilibrium": "jaxdeploy.rods.core.equilibrium"}


def __getattr__(name):
    if name in _WHERE:
        value = getattr(importlib.import_module(_WHERE[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'jaxdeploy.rods' has no attribute {name!r}")
