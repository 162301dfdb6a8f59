"""Parameter sweeps: ``vmap`` on one device, and the same sweep sharded across devices.

A sweep evaluates ``fn(values) -> {name: array}`` over a grid of ``G`` designs, where the
swept keys take the grid's columns and every other key keeps its value in ``values``.

* :func:`sweep` is ``jax.jit(jax.vmap(fn))`` over the grid: one compiled call.
* :func:`sharded_sweep` places the grid on a 1-D ``jax.sharding.Mesh`` (axis ``"sweep"``)
  with ``NamedSharding(mesh, PartitionSpec("sweep"))``, pads it to a multiple of the device
  count (repeating the last row; padded rows are dropped from the result), and runs the
  same vmapped function on each device's block (``mode="local"``: per-device dispatch of one
  compiled function, no communication; ``mode="spmd"``: one XLA-partitioned program). The
  per-device results are assembled into global arrays
  (``jax.make_array_from_single_device_arrays``). ``jax.shard_map`` would be the natural
  tool but lineax's structure check rejects its manual-axis avals inside the solver (jax
  0.10.2, lineax 0.1.1). The
  global array is built by ``jax.make_array_from_callback``, which asks each process only
  for the rows of its addressable devices, so the same code runs on JAX's multi-host runtime
  (after ``jax.distributed.initialize()``, ``jax.devices()`` spans all hosts); results are
  gathered with ``multihost_utils.process_allgather`` when there are several processes.

On one CPU, ``XLA_FLAGS=--xla_force_host_platform_device_count=4`` (set before JAX starts)
gives four host devices to try it.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec

__all__ = ["sweep", "sharded_sweep", "grid_of", "output_shards"]


def grid_of(grid: dict) -> tuple:
    """``(keys, G x K array)`` from ``{key: 1-D array}`` (all of one length ``G``)."""
    if not grid:
        raise ValueError("a sweep grid must name at least one parameter, got none")
    keys = tuple(grid)
    cols = [np.asarray(grid[k], float).reshape(-1) for k in keys]
    sizes = {c.size for c in cols}
    if len(sizes) != 1:
        raise ValueError(f"sweep grid columns must have one length, got {dict(zip(keys, [c.size for c in cols]))}")
    if 0 in sizes:
        raise ValueError("sweep grid columns must not be empty")
    arr = np.stack(cols, axis=1)
    if not np.all(np.isfinite(arr)):
        raise ValueError("sweep grid must be finite")
    return keys, arr


def _base(values, keys):
    base = {k: jnp.asarray(v, float) for k, v in values.items()}
    missing = [k for k in keys if k not in base]
    if missing:
        raise ValueError(f"swept keys {missing} are not in the design values {sorted(base)}")
    return base


def _rows(fn, keys, base, arr):
    def one(row):
        v = dict(base)
        v.update({k: row[i] for i, k in enumerate(keys)})
        return fn(v)

    return jax.vmap(one)(arr)


@eqx.filter_jit
def _sweep_impl(fn, keys, base, arr):
    return _rows(fn, keys, base, arr)


@eqx.filter_jit
def _sharded_impl(fn, keys, base, arr, sharding):
    """SPMD variant (``mode="spmd"``): one jitted program partitioned by XLA along the grid."""
    out = _rows(fn, keys, base, jax.lax.with_sharding_constraint(arr, sharding))
    return jax.tree_util.tree_map(lambda a: jax.lax.with_sharding_constraint(a, sharding), out)


def _per_device(fn, keys, base, x, sharding):
    """``mode="local"``: each addressable shard of ``x`` is evaluated on its own device by the
    vmapped function (asynchronous dispatch, so the devices run concurrently, and no
    communication inside the solves' loops); the per-device results are assembled into
    global arrays with the grid's sharding."""
    shards = sorted(x.addressable_shards, key=lambda s: s.index[0].start or 0)
    outs = [_sweep_impl(fn, keys, base, s.data) for s in shards]
    leaves0, treedef = jax.tree_util.tree_flatten(outs[0])
    per_leaf = [jax.tree_util.tree_leaves(o) for o in outs]
    glob = []
    for i, leaf in enumerate(leaves0):
        shape = (x.shape[0],) + tuple(leaf.shape[1:])
        spec = PartitionSpec("sweep", *([None] * (leaf.ndim - 1)))
        sh = NamedSharding(sharding.mesh, spec)
        glob.append(jax.make_array_from_single_device_arrays(shape, sh, [p[i] for p in per_leaf]))
    return jax.tree_util.tree_unflatten(treedef, glob)


def sweep(fn, values: dict, grid: dict) -> dict:
    """``fn`` over the grid by ``vmap`` (one device): ``{name: array with leading axis G}``.

    ``fn``: a stable traceable callable (module-level function or an ``equinox.Module``);
    it keys the compiled code, so repeated sweeps of one ``fn`` compile once per grid size."""
    keys, arr = grid_of(grid)
    return jax.device_get(_sweep_impl(fn, keys, _base(values, keys), jnp.asarray(arr)))


def sharded_sweep(fn, values: dict, grid: dict, devices=None, mode: str = "local") -> dict:
    """``fn`` over the grid, sharded along the grid axis over ``devices`` (default all).

    ``mode="local"`` (default): each device evaluates its block with the vmapped function,
    no communication (right for solves: their while loops stay per device);
    ``mode="spmd"``: one ``jit`` program partitioned by XLA (``with_sharding_constraint``),
    fine for closed-form functions but slow for solves (loop conditions are synchronised
    across devices every iteration). Same result as :func:`sweep` (to round-off); see the
    module docstring for multi-host use.
    """
    if mode not in ("local", "spmd"):
        raise ValueError(f"mode must be 'local' or 'spmd', got {mode!r}")
    keys, arr = grid_of(grid)
    base = _base(values, keys)
    devices = list(jax.devices() if devices is None else devices)
    if not devices:
        raise ValueError("devices must hold at least one device")
    n = len(devices)
    G = arr.shape[0]
    pad = (-G) % n
    if pad:
        arr = np.concatenate([arr, np.repeat(arr[-1:], pad, axis=0)], axis=0)
    mesh = Mesh(np.asarray(devices), ("sweep",))
    sharding = NamedSharding(mesh, PartitionSpec("sweep"))
    x = jax.make_array_from_callback(arr.shape, sharding, lambda idx: arr[idx])
    out = _per_device(fn, keys, base, x, sharding) if mode == "local" else _sharded_impl(fn, keys, base, x, sharding)
    if jax.process_count() > 1:  # pragma: no cover - multi-host only
        from jax.experimental import multihost_utils

        out = multihost_utils.process_allgather(out, tiled=True)
    return jax.tree_util.tree_map(lambda a: np.asarray(a)[:G], jax.device_get(out))


def output_shards(fn, values: dict, grid: dict, devices=None, mode: str = "local") -> list:
    """Device ids holding the shards of the first output of :func:`sharded_sweep` (a check
    that the work was spread: one entry per device)."""
    keys, arr = grid_of(grid)
    devices = list(jax.devices() if devices is None else devices)
    pad = (-arr.shape[0]) % len(devices)
    if pad:
        arr = np.concatenate([arr, np.repeat(arr[-1:], pad, axis=0)], axis=0)
    sharding = NamedSharding(Mesh(np.asarray(devices), ("sweep",)), PartitionSpec("sweep"))
    x = jax.make_array_from_callback(arr.shape, sharding, lambda idx: arr[idx])
    base = _base(values, keys)
    out = _per_device(fn, keys, base, x, sharding) if mode == "local" else _sharded_impl(fn, keys, base, x, sharding)
    first = jax.tree_util.tree_leaves(out)[0]
    return sorted(int(s.device.id) for s in first.addressable_shards)
