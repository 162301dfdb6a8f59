"""Shared figure set-up: default sizes and saving with parent folders.

No backend is chosen here (importing the library never switches matplotlib's backend): the
command line selects the non-interactive Agg backend through ``MPLBACKEND`` before matplotlib
is imported, and in a notebook or script the user's backend stands.
"""

from __future__ import annotations

import pathlib

import matplotlib.pyplot as plt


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
