"""Ahead-of-time cache of the command line's compiled kernels (serialised XLA executables).

JAX's persistent compilation cache skips XLA compilation on a repeated command but not the
Python-side tracing and lowering, which dominate short commands. Here a kernel (a module-level
function of arrays returning a dict of arrays) is compiled once, its executable serialised next
to the compilation cache (``jax.experimental.serialize_executable``), and later calls load it
and run it without tracing, lowering or hashing a module: measured on a repeated
``jaxdeploy bulge``, loading costs 0.27 s of CPU where ``jax.export`` (deserialise, lower,
persistent-cache lookup) cost 0.55 s, and the library is not imported to run the kernel.

The key covers the kernel's name, the argument shapes and dtypes, the precision, the JAX and
jaxlib versions, the device kind and a digest of the package's source files, so an edited
library or another machine never runs a stale kernel. Inputs must be validated *before*
:func:`run` (a cached kernel skips the library's trace-time checks). A kernel must hold no
host state: a program with host callbacks is run but never written (its callbacks could not
be restored), and no kernel may bake a host pointer into its program (e.g. a sparse
factoriser's symbolic handle).

Why each compilation for storage is fresh: an XLA CPU executable that JAX itself loaded from
its persistent cache serialises without its object code (jaxlib 0.10: loading it in another
process fails with "Function ... not found"). So the program is named after its key (a new key
is a new module, which JAX's cache has not seen), and when JAX's cache still serves that
name (the stored file was deleted) the kernel is compiled once more under a fresh name. With the cache turned off (``JAXDEPLOY_CACHE_DIR=off``) the
kernel is simply jitted.
"""

from __future__ import annotations

import functools
import hashlib
import pathlib
import pickle
import secrets

from jaxdeploy.jsonio import write_atomic

__all__ = ["run", "source_digest"]

_PACKAGE = pathlib.Path(__file__).resolve().parents[2]
_SUFFIX = ".exe"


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
    import jaxlib

    parts = [name, jax.__version__, jaxlib.__version__, str(jax.config.jax_enable_x64),
             jax.devices()[0].device_kind, source_digest()]
    parts += [f"{tuple(a.shape)}:{a.dtype}" for a in args]
    return hashlib.sha256("|".join(parts).encode()).hexdigest()[:32]


def _load(path):
    """The compiled kernel stored at ``path``, or None (absent, truncated or foreign file)."""
    from jax.experimental import serialize_executable

    if not path.exists():
        return None
    try:
        blob, in_tree, out_tree = pickle.loads(path.read_bytes())
        return serialize_executable.deserialize_and_load(blob, in_tree, out_tree)
    except Exception:  # any unreadable file is compiled again and replaced
        return None


def _store(path, compiled) -> None:
    from jax.experimental import serialize_executable

    unloaded = getattr(compiled._executable, "_unloaded_executable", None)
    if unloaded is None or unloaded.host_callbacks:
        return  # host callbacks cannot be restored in another process: run, never write
    try:
        write_atomic(path, pickle.dumps(serialize_executable.serialize(compiled)))
    except (OSError, ValueError, NotImplementedError, pickle.PicklingError):
        pass  # an unwritable cache folder or an unserialisable program costs speed, never the answer


def _compile_fresh(name, kernel, args):
    """``(compiled, fresh)``: the kernel compiled under a module name of its own, and whether
    XLA compiled it (False when JAX's persistent cache served it)."""
    import jax

    def program(*a):
        return kernel(*a)

    program.__name__ = program.__qualname__ = name
    hits = []

    def listen(event, **kwargs):
        if event == "/jax/compilation_cache/cache_hits":
            hits.append(event)

    jax.monitoring.register_event_listener(listen)
    try:
        compiled = jax.jit(program).lower(*args).compile()
    finally:
        jax.monitoring.unregister_event_listener(listen)
    return compiled, not hits


def run(name: str, kernel, *args):
    """``kernel(*args)`` (arrays in, a dict of arrays out), from the stored executable when present."""
    import jax
    import numpy as np

    from jaxdeploy.apps.cli import cache_dir

    # host arrays: no device-side conversion program to trace and compile before the kernel
    args = tuple(np.asarray(a) for a in args)
    where = cache_dir()
    if where is None:
        return jax.jit(kernel)(*args)
    key = _key(name, args)
    path = pathlib.Path(where) / "exported" / f"{name}-{key}{_SUFFIX}"
    compiled = _load(path)
    if compiled is None:
        module = f"{name.replace('-', '_')}_{key[:12]}"
        compiled, fresh = _compile_fresh(module, kernel, args)
        if not fresh:  # the stored file was lost but JAX's cache kept the program: compile once more
            compiled, fresh = _compile_fresh(f"{module}_{secrets.token_hex(4)}", kernel, args)
        if fresh:
            _store(path, compiled)
    return compiled(*args)
