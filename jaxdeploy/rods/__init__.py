"""Rods layer: bending-stiffness laws, scenes (elements, joints, supports, loads; JSON), the
discrete Kirchhoff-rod model, equilibrium solves with stability and implicit gradients, the
continuum shooting reference solver and the paper's beam scenes.

``stiffness`` -> ``scene`` -> ``discrete`` -> ``solve``; ``continuum`` (reference) and
``scenes`` (worked scenes) on top of them. Imports only the physics layer and the base
modules (``jaxdeploy.results``, ``jaxdeploy.jsonio``). Theory: ``docs/theory/rods.md``.
"""
