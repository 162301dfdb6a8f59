"""Worked examples of the paper, as functions the CLI and ``design_examples/`` scripts call:
``design`` (wing, loop, shell and sensitivity runs) and ``wing`` (the wing design problem)."""

__all__ = []
