"""Gridshells: Chebyshev nets on target surfaces (``nets``) and the spatial rod networks built on them
(``shell``: one rod per grid line, scissor joints, boundary attachments; the deployed equilibrium and
its distance to the target). Theory: ``docs/theory/gridshells.md``.
"""

from jaxdeploy.rods.gridshell.shell import Gridshell, compare_with_target, deploy, distance_to_surface, gridshell, with_lengths

__all__ = ["Gridshell", "gridshell", "with_lengths", "deploy", "compare_with_target", "distance_to_surface"]
