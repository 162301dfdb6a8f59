"""Outputs are written atomically: JSON through ``jsonio.write_atomic``, figures through
``apps.plot.style.savefig_atomic`` (a temporary file in the same folder, then ``os.replace``).
A writer that fails half-way leaves the old file as it was and no temporary behind."""

import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pytest  # noqa: E402

from jaxdeploy.apps.plot.style import save, savefig_atomic  # noqa: E402
from jaxdeploy.jsonio import atomic_path, write_atomic  # noqa: E402


def _figure():
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    return fig


def test_figure_format_follows_the_suffix_and_folders_are_made(tmp_path):
    png = save(_figure(), tmp_path / "a" / "f.png")
    svg = save(_figure(), tmp_path / "a" / "f.svg")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert b"<svg" in svg.read_bytes()[:400]
    assert sorted(os.listdir(tmp_path / "a")) == ["f.png", "f.svg"]  # no temporaries


def test_a_failing_figure_write_leaves_the_old_file(tmp_path, monkeypatch):
    path = tmp_path / "f.png"
    path.write_bytes(b"old")
    fig = _figure()

    def broken(self, fname, **kwargs):
        with open(fname, "wb") as fh:
            fh.write(b"half a png")
        raise OSError("disk full")

    monkeypatch.setattr(type(fig), "savefig", broken)
    with pytest.raises(OSError, match="disk full"):
        savefig_atomic(fig, path)
    assert path.read_bytes() == b"old" and os.listdir(tmp_path) == ["f.png"]
    plt.close(fig)


def test_a_failing_rename_leaves_the_old_json(tmp_path, monkeypatch):
    path = tmp_path / "r.json"
    write_atomic(path, '{"a": 1}')

    def no_rename(src, dst):
        raise OSError("killed before the rename")

    monkeypatch.setattr(os, "replace", no_rename)
    with pytest.raises(OSError, match="rename"):  # a fault while writing is not an input error
        write_atomic(path, '{"a": 2}')
    assert path.read_text() == '{"a": 1}' and os.listdir(tmp_path) == ["r.json"]


def test_stale_temporaries_of_a_dead_writer_are_removed(tmp_path):
    path = tmp_path / "f.png"
    stale = tmp_path / ".f.png.999999999.tmp"  # no such process
    stale.write_bytes(b"left by a killed writer")
    with atomic_path(path) as tmp:
        tmp.write_bytes(b"new")
    assert path.read_bytes() == b"new" and not stale.exists()


def test_reproduce_vector_twin_goes_through_the_atomic_writer(tmp_path):
    from jaxdeploy.apps.plot.rods import plot_shapes
    from jaxdeploy.apps.reproduce._common import Context, SectionOutput, save_with

    import numpy as np

    out = SectionOutput()
    save_with(plot_shapes, Context(tmp_path), "shape", out, "a caption",
              [np.array([[[0.0, 0.0], [1.0, 0.5]]])], ["line"], title="t")
    assert out.files == ["shape.png", "shape.svg"]
    assert sorted(os.listdir(tmp_path)) == ["shape.png", "shape.svg"]
