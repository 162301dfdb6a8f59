"""Planar rod networks: scenes (elements, joints, supports, loads, ties, contact; JSON) in ``scene``,
the discrete Kirchhoff model in reduced coordinates (``discrete``), Newton equilibria with implicit
gradients (``solve``), stability by inertia and Lanczos (``stability``) and frictionless contact
forces (``contact``). Theory: ``docs/theory/rods.md``, ``docs/theory/contact.md``.
"""

__all__ = []
