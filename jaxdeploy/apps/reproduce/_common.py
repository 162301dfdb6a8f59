"""Shared pieces of the reproduction: the run context, validation rows, figure and CSV output.

Every section writes its figures as ``DIR/<name>.png`` (raster, embedded in the HTML report)
and ``DIR/<name>.svg`` (vector, for print), and the plotted numbers as ``DIR/<name>.csv``
beside them (one column per array; shorter columns padded with empty cells).
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import io
import itertools
import pathlib

import numpy as np

from jaxdeploy.jsonio import write_atomic

__all__ = ["VERDICTS", "Context", "Row", "check", "SectionOutput", "save_figure", "save_with", "write_csv"]

#: Verdicts a validation row may carry.
VERDICTS = ("pass", "fail", "explained")


@dataclasses.dataclass(frozen=True)
class Context:
    """``out``: output folder; ``quick``: reduced resolution (CI), else the full run."""

    out: pathlib.Path
    quick: bool = False

    def pick(self, quick, full):
        """``quick`` in a quick run, else ``full``."""
        return quick if self.quick else full


@dataclasses.dataclass(frozen=True)
class Row:
    """One line of the validation table.

    ``claim``: what is checked; ``source``: where the claim comes from (paper section or figure,
    or a reference); ``value``: the model's value (text, computed); ``tolerance``: what counts as
    agreement; ``verdict``: one of :data:`VERDICTS`; ``explanation``: why an ``explained`` row
    differs (required for that verdict) or a note.
    """

    claim: str
    source: str
    value: str
    tolerance: str
    verdict: str
    explanation: str = ""

    def __post_init__(self):
        if self.verdict not in VERDICTS:
            raise ValueError(f"Row.verdict must be one of {VERDICTS}, got {self.verdict!r}")
        if self.verdict == "explained" and not self.explanation.strip():
            raise ValueError(f"Row {self.claim!r}: verdict 'explained' needs an explanation")


def check(claim, source, value, ok, tolerance, *, explanation="", fmt="{:.4g}") -> Row:
    """A row whose verdict is ``pass`` if ``ok`` else ``fail``; ``value`` formatted with ``fmt``
    unless it is already text."""
    text = value if isinstance(value, str) else fmt.format(value)
    return Row(claim, source, text, tolerance, "pass" if bool(ok) else "fail", explanation)


@dataclasses.dataclass
class SectionOutput:
    """What a section produced: files written (relative to the output folder), validation rows,
    figures to show in the report (``(png name, caption)``) and free text (markdown)."""

    files: list = dataclasses.field(default_factory=list)
    rows: list = dataclasses.field(default_factory=list)
    figures: list = dataclasses.field(default_factory=list)
    text: str = ""


def save_figure(fig, ctx: Context, name: str, out: SectionOutput, caption: str) -> None:
    """Save ``fig`` as ``name.png`` (150 dpi) and ``name.svg``, close it and record both files."""
    import matplotlib.pyplot as plt

    from jaxdeploy.apps.plot.style import savefig_atomic

    ctx.out.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    for ext in ("png", "svg"):
        savefig_atomic(fig, ctx.out / f"{name}.{ext}", dpi=150)
        out.files.append(f"{name}.{ext}")
    plt.close(fig)
    out.figures.append((f"{name}.png", caption))


@contextlib.contextmanager
def _vector_twin():
    """While active, every figure the plotting layer saves as ``path.png`` (through
    :func:`jaxdeploy.apps.plot.style.savefig_atomic`, atomically) also goes to ``path.svg``.

    Lets a library plotting function, which saves one file and closes its figure, be run once
    for both formats. Patches ``savefig_atomic`` in the plotting layer for the duration of the
    block only (the reproduction is single-threaded) and restores it on exit, error or not."""
    from jaxdeploy.apps.plot import style as _style

    original = _style.savefig_atomic

    def savefig_atomic(fig, fname, **kwargs):
        result = original(fig, fname, **kwargs)
        path = pathlib.Path(fname)
        if path.suffix.lower() == ".png":
            original(fig, path.with_suffix(".svg"), **{k: v for k, v in kwargs.items() if k != "format"})
        return result

    _style.savefig_atomic = savefig_atomic
    try:
        yield
    finally:
        _style.savefig_atomic = original


def save_with(plot, ctx: Context, name: str, out: SectionOutput, caption: str, *args, **kwargs):
    """Run a library plotting function ``plot(*args, path, **kwargs)`` (which saves to ``path``
    and closes its figure) once, writing ``name.png`` and ``name.svg``; returns its value."""
    ctx.out.mkdir(parents=True, exist_ok=True)
    with _vector_twin():
        first = plot(*args, ctx.out / f"{name}.png", **kwargs)
    out.files += [f"{name}.png", f"{name}.svg"]
    out.figures.append((f"{name}.png", caption))
    return first


def write_csv(ctx: Context, name: str, columns: dict, out: SectionOutput) -> None:
    """Write ``columns`` (``{header: 1-D array}``) to ``name.csv``; ragged columns are padded."""
    ctx.out.mkdir(parents=True, exist_ok=True)
    cols = {k: np.ravel(np.asarray(v)) for k, v in columns.items()}
    buf = io.StringIO(newline="")
    w = csv.writer(buf)
    w.writerow(list(cols))
    for line in itertools.zip_longest(*cols.values(), fillvalue=""):
        w.writerow([x if isinstance(x, str) else repr(float(x)) for x in line])
    write_atomic(ctx.out / f"{name}.csv", buf.getvalue())
    out.files.append(f"{name}.csv")
