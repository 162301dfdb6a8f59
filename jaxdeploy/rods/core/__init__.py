"""The rods layer's shared core, used by the planar and the spatial models alike: bending-stiffness
laws ``B(P)`` (``stiffness``), sparse KKT linear algebra inside jit (``sparse``, ``kkt_pattern``),
distances and the broad phase of contact (``proximity``, ``contact_candidates``) and Richardson
extrapolation over the segment count (``richardson``). Imports only the physics layer and the base
modules. Theory: ``docs/theory/rods.md``.
"""

__all__ = []
