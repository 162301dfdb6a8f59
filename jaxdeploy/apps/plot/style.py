"""Shared figure set-up: default sizes and saving with parent folders.

No backend is chosen here (importing the library never switches matplotlib's backend): the
command line selects the non-interactive Agg backend through ``MPLBACKEND`` before matplotlib
is imported, and in a notebook or script the user's backend stands.
"""

from __future__ import annotations

import pathlib

import matplotlib.pyplot as plt

from jaxdeploy.jsonio import atomic_path

__all__ = ["new_figure", "savefig_atomic", "save"]


def new_figure(width=6.0, height=4.2, **kwargs):
    """A figure and axes with the library's default size (inches)."""
    return plt.subplots(figsize=(width, height), **kwargs)


def savefig_atomic(fig, path, **kwargs) -> pathlib.Path:
    """``fig.savefig(path, **kwargs)`` written atomically: to a temporary file in the same folder
    (folders created), then renamed onto ``path`` (:func:`jaxdeploy.jsonio.atomic_path`), so a
    kill leaves the old figure or the new one, never half of one. The format is read from the
    suffix of ``path``. Returns the path; the figure stays open."""
    path = pathlib.Path(path)
    fmt = kwargs.pop("format", None) or path.suffix.lstrip(".").lower() or "png"
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format=fmt, **kwargs)
    return path


def save(fig, path, **kwargs) -> pathlib.Path:
    """Save ``fig`` to ``path`` atomically (creating folders; :func:`savefig_atomic`), close it
    and return the path. Keyword arguments go to ``savefig`` (default ``dpi=150``); without
    ``bbox_inches`` the figure gets ``tight_layout`` first."""
    kwargs.setdefault("dpi", 150)
    if "bbox_inches" not in kwargs:
        fig.tight_layout()
    try:
        return savefig_atomic(fig, path, **kwargs)
    finally:
        plt.close(fig)
