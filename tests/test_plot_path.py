"""The deployment path's animation: a GIF always, an MP4 exactly when ffmpeg is on the PATH."""

from __future__ import annotations

import json
import shutil
import subprocess
import types

import numpy as np
import pytest

from jaxdeploy.apps.plot import path as plot_path


def _path_result(n_frames=5):
    """A stand-in for ``DeploymentPath`` with the fields the animation reads: two elements
    that straighten as the frames go (m, Pa, m^3)."""
    s = np.linspace(0.0, 0.1, 9)
    nodes = []
    for k in range(n_frames):
        bend = 0.02 * (1 - k / (n_frames - 1))
        a = np.stack([s, bend * np.sin(np.pi * s / 0.1)], axis=-1)
        b = np.stack([0.1 + s, -bend * np.sin(np.pi * s / 0.1)], axis=-1)
        nodes.append([a, b])
    return types.SimpleNamespace(
        nodes=np.asarray(nodes), element_names=("a", "b"), volume=np.linspace(0.0, 2e-5, n_frames),
        pressure=np.linspace(0.0, 1e5, n_frames)[:, None], converged=np.ones(n_frames, bool),
        stable=np.array([True] * (n_frames - 1) + [False]))


def test_animation_writes_a_gif_and_no_mp4_without_ffmpeg(tmp_path, monkeypatch):
    monkeypatch.setattr(shutil, "which", lambda name: None)  # the shared writer (apps.plot.style) asks shutil
    written = plot_path.path_animation(_path_result(), tmp_path / "anim.gif")
    assert [p.name for p in written] == ["anim.gif"]
    assert (tmp_path / "anim.gif").read_bytes()[:6] in (b"GIF89a", b"GIF87a")
    assert not (tmp_path / "anim.mp4").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["anim.gif"]  # no temporary left behind


@pytest.mark.skipif(shutil.which("ffmpeg") is None or shutil.which("ffprobe") is None,
                    reason="ffmpeg is not installed (the MP4 is optional)")
def test_animation_writes_an_mp4_with_one_picture_per_frame_when_ffmpeg_exists(tmp_path):
    n = 5
    written = plot_path.path_animation(_path_result(n), tmp_path / "anim.gif")
    assert [p.name for p in written] == ["anim.gif", "anim.mp4"]
    mp4 = tmp_path / "anim.mp4"
    assert mp4.read_bytes()[4:8] == b"ftyp"  # an ISO media file
    probe = subprocess.run(["ffprobe", "-v", "error", "-select_streams", "v:0", "-count_frames", "-show_entries",
                            "stream=nb_read_frames,width,height", "-of", "json", str(mp4)],
                           capture_output=True, text=True, check=True)
    stream = json.loads(probe.stdout)["streams"][0]
    assert int(stream["nb_read_frames"]) == n
    assert stream["width"] % 2 == 0 and stream["height"] % 2 == 0  # what H.264 needs
    assert sorted(p.name for p in tmp_path.iterdir()) == ["anim.gif", "anim.mp4"]
