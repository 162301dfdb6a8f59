"""Apps layer: the paper's worked design examples, plotting and the ``jaxdeploy`` command line.

Composes the physics, rods and design layers; nothing below imports from here.
"""

__all__ = []
