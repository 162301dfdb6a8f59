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
"""
