"""Matplotlib figures, one module per layer (bulging, rods, inflation, design).

Figures are drawn with the non-interactive Agg backend and saved to a path; nothing here
is imported by the numerical layers.
"""

__all__ = []
