"""Shared figure set-up: the Agg backend (no display needed) and saving with parent folders."""

from __future__ import annotations

import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def new_figure(width=6.0, height=4.2, **kwargs):
    """A figure and axes with the library's default size (inches)."""
    return plt.subplots(figsize=(width, height), **kwargs)


def save(fig, path) -> pathlib.Path:
    """Save ``fig`` to ``path`` (creating folders), close it and return the path."""
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=150)
    plt.close(fig)
    return path
