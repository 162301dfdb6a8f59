"""Gridshells: Chebyshev nets on target surfaces (``nets``) and the spatial rod networks built on them
(``shell``: one rod per grid line, scissor joints, boundary attachments; the deployed equilibrium and
its distance to the target). Theory: ``docs/theory/gridshells.md``.
"""

from jaxdeploy.rods.gridshell.shell import (Gridshell, check_net_on, check_shell, compare_with_target, deploy,
                                           distance_to_surface, gridshell, solve_gridshell, with_lengths)

__all__ = ["Gridshell", "gridshell", "with_lengths", "solve_gridshell", "compare_with_target", "distance_to_surface",
           "check_shell", "check_net_on", "deploy"]
