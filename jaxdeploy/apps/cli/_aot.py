"""Ahead-of-time cache of the command line's compiled kernels (``jax.export``).

JAX's persistent compilation cache skips XLA compilation on a repeated command but not the
Python-side tracing, which dominates short commands (about 2 s of the ~4.5 s of a repeated
``jaxdeploy bulge``). Here a kernel (a module-level function of arrays returning a dict of
arrays) is exported once to StableHLO, serialised next to the compilation cache, and later
calls deserialise it and run it without tracing the library (then XLA compilation is a cache
hit too). The key covers the kernel's name, the argument shapes and dtypes, the precision,
the JAX version and a digest of the package's source files, so an edited library never runs a
stale kernel. Inputs must be validated *before* :func:`run` (a cached kernel skips the
library's trace-time checks). With the cache turned off (``JAXDEPLOY_CACHE_DIR=off``) the
kernel is simply jitted.
"""

from __future__ import annotations

import functools
import hashlib
import pathlib

from jaxdeploy.jsonio import write_atomic

__all__ = ["run", "source_digest"]

_PACKAGE = pathlib.Path(__file__).resolve().parents[2]


@functools.lru_cache(maxsize=1)
def source_digest() -> str:
    """SHA-256 of every ``.py`` file of the installed package (path and bytes)."""
    h = hashlib.sha256()
    for path in sorted(_PACKAGE.rglob("*.py")):
        h.update(str(path.relative_to(_PACKAGE)).encode())
        h.update(path.read_bytes())
    return h.hexdigest()


def _key(name, args) -> str:
    import jax

    parts = [name, jax.__version__, str(jax.config.jax_enable_x64), source_digest()]
    parts += [f"{tuple(a.shape)}:{a.dtype}" for a in args]
    return hashlib.sha256("|".join(parts).encode()).hexdigest()[:32]


def run(name: str, kernel, *args):
    """``kernel(*args)`` (arrays in, a dict of arrays out), from the exported cache when present."""
    import jax
    import jax.numpy as jnp

    from jaxdeploy.apps.cli import cache_dir

    args = tuple(jnp.asarray(a) for a in args)
    where = cache_dir()
    if where is None:
        return jax.jit(kernel)(*args)
    path = pathlib.Path(where) / "exported" / f"{name}-{_key(name, args)}.bin"
    exported = None
    if path.exists():
        try:
            exported = jax.export.deserialize(bytearray(path.read_bytes()))
        except Exception:  # a truncated or foreign file: export again and replace it
            exported = None
    if exported is None:
        exported = jax.export.export(jax.jit(kernel))(*args)
        try:
            write_atomic(path, bytes(exported.serialize()))
        except OSError:  # an unwritable cache folder costs speed, never the answer
            pass
    return exported.call(*args)
