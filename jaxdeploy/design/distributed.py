"""Monte Carlo samples spread over processes with ``jax.distributed`` (CPU collectives).

A run of ``K`` samples over ``P`` processes gives process ``p`` the contiguous index block
``[p c, min((p + 1) c, K))`` with ``c = ceil(K / P)`` (:func:`partition`); each process solves
its block on its local devices (:func:`jaxdeploy.design.tolerance.monte_carlo`), the blocks
(padded to ``c`` rows, with a mask) are gathered to every process in index order with
``jax.experimental.multihost_utils.process_allgather`` (gloo collectives on CPU, jax's
default ``jax_cpu_collectives_implementation``), and every process then computes the same
statistics from the same ordered array. Because sample ``i`` depends only on the seed and
``i``, the statistics do not depend on ``P``, on the devices, or on the batch size.

:func:`initialize` joins (or, as process 0, starts) the run: it first checks, with a bounded
wait, that the coordinator's port answers (process ``> 0``) or can be bound (process 0),
because ``jax.distributed.initialize`` aborts the interpreter, rather than raising, when
its coordinator never answers.
"""

from __future__ import annotations

import math
import socket
import time

import numpy as np

__all__ = ["partition", "parse_address", "free_port", "initialize", "gather_rows", "distributed_monte_carlo"]


def partition(samples: int, processes: int, process_id: int) -> range:
    """The index block of ``process_id`` (module docstring); may be empty when ``samples < processes``."""
    c = -(-samples // processes)
    return range(min(process_id * c, samples), min((process_id + 1) * c, samples))


def parse_address(text: str, where: str = "--coordinator") -> tuple:
    """``(host, port)`` from ``"HOST:PORT"``; ``ValueError`` naming ``where`` otherwise."""
    host, sep, port = str(text).rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ValueError(f"{where} must read HOST:PORT with a port in 1..65535, got {text!r}")
    return host, int(port)


def free_port(host: str = "127.0.0.1") -> int:
    """A TCP port free on ``host`` now (the OS picks it)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((host, 0))
        return s.getsockname()[1]


def _wait_reachable(host, port, timeout):
    deadline = time.monotonic() + timeout
    while True:
        try:
            with socket.create_connection((host, port), timeout=min(1.0, timeout)):
                return
        except OSError:
            if time.monotonic() >= deadline:
                raise ValueError(f"--coordinator {host}:{port}: no coordinator answered within {timeout:g} s "
                                 "(start process 0 first, or check the address)") from None
            time.sleep(0.1)


def _check_bindable(host, port):
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
            s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            s.bind((host, port))
    except OSError as err:
        raise ValueError(f"--coordinator {host}:{port}: process 0 cannot serve there ({err.strerror or err}); "
                         "give an address of this machine and a free port") from None


def initialize(coordinator: str, num_processes: int, process_id: int, *, timeout: float = 60.0) -> None:
    """``jax.distributed.initialize`` after the bounded checks of the module docstring; call it
    before any JAX computation. ``timeout`` (s, > 0) bounds every wait."""
    if not (isinstance(num_processes, int) and num_processes >= 1):
        raise ValueError(f"--num-processes must be an integer >= 1, got {num_processes!r}")
    if not (isinstance(process_id, int) and 0 <= process_id < num_processes):
        raise ValueError(f"--process-id must be an integer in [0, {num_processes}), got {process_id!r}")
    if not (isinstance(timeout, (int, float)) and math.isfinite(timeout) and timeout > 0):
        raise ValueError(f"--timeout must be a finite number of seconds > 0, got {timeout!r}")
    host, port = parse_address(coordinator)
    if process_id == 0:
        _check_bindable(host, port)
    else:
        _wait_reachable(host, port, timeout)
    import jax

    jax.distributed.initialize(f"{host}:{port}", num_processes, process_id,
                               initialization_timeout=max(1, int(math.ceil(timeout))))


def gather_rows(tree: dict, rows: int) -> dict:
    """Each process's ``tree`` of arrays (leading axis ``<= rows``) gathered to every process,
    concatenated in process order, padding rows removed."""
    import jax
    from jax.experimental import multihost_utils

    if jax.process_count() == 1:
        return {k: np.asarray(v) for k, v in tree.items()}
    n = next(iter(tree.values())).shape[0]
    padded = {k: np.concatenate([np.asarray(v), np.zeros((rows - n,) + np.shape(v)[1:], np.asarray(v).dtype)])
              for k, v in tree.items()}
    padded["_present"] = (np.arange(rows) < n).astype(np.int8)
    out = multihost_utils.process_allgather(padded, tiled=True)
    keep = np.asarray(out.pop("_present"), bool)
    return {k: np.asarray(v)[keep] for k, v in out.items()}


def distributed_monte_carlo(model, samples: int, *, seed: int = 0, batch_size: int = 64, progress: bool = False,
                            keep_shapes: int = 40):
    """:func:`jaxdeploy.design.tolerance.monte_carlo` of samples ``0..K-1`` spread over the
    processes of the run (one process: all of them) and gathered in index order: returns
    ``{"x", "y", "ok"}`` (K rows each), ``nodes`` (the first ``keep_shapes`` samples', from
    process 0's block), ``seconds`` (this process's wall time), ``warm_rate`` (its samples
    per second after the first batch step, which may hold the compilation; None with one
    step) and ``local`` (its sample count)."""
    import jax

    from jaxdeploy.design.tolerance import monte_carlo

    if not (isinstance(samples, int) and samples >= 2):
        raise ValueError(f"--samples must be an integer >= 2, got {samples!r}")
    P, p = jax.process_count(), jax.process_index()
    if samples < P:
        raise ValueError(f"--samples ({samples}) must be >= the number of processes ({P})")
    block = partition(samples, P, p)
    t0 = time.perf_counter()
    mc = monte_carlo(model, block, seed=seed, batch_size=batch_size, progress=progress and p == 0,
                     keep_shapes=keep_shapes)
    rows = -(-samples // P)
    got = gather_rows({"indices": mc.indices, "x": mc.x, "y": mc.y, "ok": mc.ok.astype(np.int8)}, rows)
    seconds = time.perf_counter() - t0
    if not np.array_equal(got["indices"], np.arange(samples)):  # pragma: no cover - a broken gather
        raise RuntimeError("gathered samples are not in index order")
    step = batch_size * len(jax.local_devices())
    rest = mc.seconds - mc.first_batch_seconds
    warm = (len(block) - step) / rest if len(block) > step and rest > 0 else None
    return {"x": got["x"], "y": got["y"], "ok": got["ok"].astype(bool), "nodes": mc.nodes, "seconds": seconds,
            "warm_rate": warm, "local": len(block)}
