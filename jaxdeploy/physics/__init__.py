"""Physics layer: hyperelastic membranes, thin-walled tubes, bulging (Maxwell construction, shells)
and the deployment sequence of tube networks.

``materials`` -> ``tube`` -> ``bulging`` -> ``inflation``. Nothing here imports the rod, design
or apps layers. Theory: ``docs/theory/bulging.md`` and ``docs/theory/inflation.md``.
"""

__all__ = []
