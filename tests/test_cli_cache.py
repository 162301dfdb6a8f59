"""The command line's caches: the exported-kernel cache gives the same answer as a plain jitted
call, survives a corrupt file, and is keyed by the package's source; the cache folder follows
JAXDEPLOY_CACHE_DIR (and 'off' turns it off)."""

import json

import jax.numpy as jnp
import numpy as np
import pytest

from jaxdeploy.apps import cli
from jaxdeploy.apps.cli import _aot


def _kernel(x, y):
    return {"s": jnp.sum(jnp.sin(x) * y), "v": x * 2.0}


def test_cache_dir_follows_the_environment(monkeypatch, tmp_path):
    monkeypatch.setenv("JAXDEPLOY_CACHE_DIR", str(tmp_path))
    assert cli.cache_dir() == str(tmp_path)
    for off in ("off", "", "0", "none"):
        monkeypatch.setenv("JAXDEPLOY_CACHE_DIR", off)
        assert cli.cache_dir() is None
    monkeypatch.delenv("JAXDEPLOY_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cli.cache_dir() == str(tmp_path / "xdg" / "jaxdeploy" / "jax")


def test_exported_kernel_matches_and_is_reused(monkeypatch, tmp_path):
    monkeypatch.setenv("JAXDEPLOY_CACHE_DIR", str(tmp_path))
    x, y = np.linspace(0.0, 1.0, 5), np.float64(3.0)
    first = _aot.run("probe", _kernel, x, y)
    files = list((tmp_path / "exported").glob("probe-*.exe"))
    assert len(files) == 1
    again = _aot.run("probe", _kernel, x, y)
    direct = _kernel(jnp.asarray(x), jnp.asarray(y))
    for k in direct:
        np.testing.assert_allclose(first[k], direct[k], rtol=1e-15)
        np.testing.assert_allclose(again[k], direct[k], rtol=1e-15)
    # another shape is another kernel
    _aot.run("probe", _kernel, np.linspace(0.0, 1.0, 7), y)
    assert len(list((tmp_path / "exported").glob("probe-*.exe"))) == 2


def test_corrupt_cache_file_is_replaced(monkeypatch, tmp_path):
    monkeypatch.setenv("JAXDEPLOY_CACHE_DIR", str(tmp_path))
    x, y = np.ones(3), np.float64(2.0)
    _aot.run("probe", _kernel, x, y)
    (path,) = (tmp_path / "exported").glob("probe-*.exe")
    path.write_bytes(b"truncated")
    out = _aot.run("probe", _kernel, x, y)
    np.testing.assert_allclose(out["s"], 2.0 * 3.0 * np.sin(1.0), rtol=1e-15)
    assert path.read_bytes() != b"truncated"


def test_key_depends_on_the_source(monkeypatch):
    args = (jnp.ones(3),)
    key = _aot._key("probe", args)
    monkeypatch.setattr(_aot, "source_digest", lambda: "edited")
    assert _aot._key("probe", args) != key


@pytest.mark.slow
def test_bulge_command_from_the_exported_cache(monkeypatch, tmp_path, capsys):
    """Two runs (export, then from the cache) print the same JSON with the known free bulge
    stretch. JAX's own persistent cache is left off here (it is process-global)."""
    import jax

    monkeypatch.setattr(cli, "_configure_jax", lambda: jax.config.update("jax_enable_x64", True))
    monkeypatch.setenv("JAXDEPLOY_CACHE_DIR", str(tmp_path))
    runs = []
    for _ in range(2):
        assert cli.main(["bulge", "--jm", "97.2", "--shell-ratio", "2.46", "--json"]) == 0
        runs.append(json.loads(capsys.readouterr().out))
    assert runs[0] == runs[1]
    assert abs(runs[0]["unconstrained"]["lambda_bulge_hoop"] - 5.795) < 1e-3
    assert runs[0]["shells"][0]["regime"] == "SHELL_ACTIVE" and runs[0]["shells"][0]["converged"]


_PROBE = """
import sys
import jax.numpy as jnp
import numpy as np
from jaxdeploy.apps.cli import _aot, _configure_jax
_configure_jax()

def kernel(x):
    return {"s": jnp.sum(jnp.sin(x) * jnp.cos(x)), "v": jnp.cumsum(x * x)}

x = np.linspace(0.0, 1.0, 9)
out = _aot.run("probe", kernel, x)
print(float(out["s"]), float(out["v"][-1]))
"""


def test_stored_kernel_loads_in_a_new_process_after_the_jax_cache_served_it(tmp_path):
    """A kernel whose stored file was lost while JAX's own persistent cache kept its program is
    stored again from a fresh compilation, and that file runs in a new process (an executable
    JAX loaded from its cache serialises without its object code and would fail there)."""
    import os
    import subprocess
    import sys

    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env = {**os.environ, "JAXDEPLOY_CACHE_DIR": str(tmp_path), "PYTHONPATH": root, "JAX_PLATFORMS": "cpu"}
    x = np.linspace(0.0, 1.0, 9)
    want = [float(np.sum(np.sin(x) * np.cos(x))), float(np.sum(x * x))]

    def probe():
        p = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True, text=True, timeout=300)
        assert p.returncode == 0, p.stderr[-2000:]
        np.testing.assert_allclose([float(v) for v in p.stdout.split()], want, rtol=1e-14)

    probe()  # compiles, stores the executable, and JAX's cache keeps the program too
    (stored,) = (tmp_path / "exported").glob("probe-*.exe")
    stored.unlink()
    probe()  # JAX's cache serves the program: compiled once more, stored again
    assert len(list((tmp_path / "exported").glob("probe-*.exe"))) == 1
    probe()  # runs from the stored file
