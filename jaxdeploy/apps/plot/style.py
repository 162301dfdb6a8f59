"""Shared figure set-up: default sizes and saving with parent folders.

No backend is chosen here (importing the library never switches matplotlib's backend): the
command line selects the non-interactive Agg backend through ``MPLBACKEND`` before matplotlib
is imported, and in a notebook or script the user's backend stands.
"""

from __future__ import annotations

import pathlib

import matplotlib.pyplot as plt

from jaxdeploy.jsonio import atomic_path

__all__ = ["new_figure", "savefig_atomic", "save", "save_animation"]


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


def save_animation(anim, path, *, fps: int, dpi_gif: int, dpi_mp4: int) -> list:
    """Write a matplotlib animation as ``path.gif`` (always) and ``path.mp4`` (where ffmpeg exists),
    each atomically; returns the paths written. The writers read the format off the file name, so
    the temporary file keeps the suffix."""
    import os
    import shutil

    from matplotlib import animation

    path = pathlib.Path(path)
    writers = [(".gif", animation.PillowWriter(fps=fps), dpi_gif)]
    if shutil.which("ffmpeg"):
        writers.append((".mp4", animation.FFMpegWriter(fps=fps), dpi_mp4))
    written = []
    for suffix, writer, dpi in writers:
        target = path.with_suffix(suffix)
        with atomic_path(target) as tmp:
            named = tmp.with_name(tmp.name + suffix)
            anim.save(str(named), writer=writer, dpi=dpi)
            os.replace(named, tmp)
        written.append(target)
    return written
