"""Test configuration: every test runs in float64 (the library itself never flips x64), with
matplotlib's Agg backend, without the CLI's persistent compilation cache (``JAXDEPLOY_CACHE_DIR``
off), with one fresh JAX compilation cache shared by this run's workers, and with XLA's cheap CPU
compilation paths (see below)."""

import os

os.environ["JAXDEPLOY_CACHE_DIR"] = "off"
os.environ.setdefault("MPLBACKEND", "Agg")
# The suite is compile-bound (three quarters of its time was XLA compiling small programs), and
# what it checks does not depend on which of XLA's CPU code generators emits the code: compile with
# the older, cheaper paths (no fusion emitters, no thunk runtime). Measured on
# tests/test_spatial_local.py + tests/test_stretch.py, one process: 87.5 s with XLA's defaults,
# 64.4 s with these two flags; the default suite on 2 cores: 537 s -> 412 s.
# Lowering the LLVM optimisation level as well (--xla_backend_optimization_level=0) saves more
# but changes results: tests/test_bulging_gradients.py's jacfwd then meets a NaN in the bulge
# Newton's linear solve, so it is not used. Benchmarks and users' runs keep XLA's defaults;
# JAXDEPLOY_TEST_XLA=default runs the suite with them too. Flags already in XLA_FLAGS come last
# and win.
_FAST_COMPILE = "--xla_cpu_use_fusion_emitters=false --xla_cpu_use_thunk_runtime=false"
if os.environ.get("JAXDEPLOY_TEST_XLA", "fast") != "default" and _FAST_COMPILE not in os.environ.get("XLA_FLAGS", ""):
    os.environ["XLA_FLAGS"] = f"{_FAST_COMPILE} {os.environ.get('XLA_FLAGS', '')}".strip()

import jax  # noqa: E402

jax.config.update("jax_enable_x64", True)
# One persistent compilation cache per test session, shared by the xdist workers (the controller
# makes the folder before the workers start; they inherit the variable): a program that several
# test files compile alike (the wing scene, the shared nets) is compiled once per run, not once per
# worker and file. Fresh per run, so CI measures nothing stale; XLA still reports every
# compilation to ``count_compiles`` (measured: five test files gave the same 481 backend_compile
# events with and without the cache, 46 of them served from it).
_OWN_CACHE = not os.environ.get("JAXDEPLOY_TEST_JAX_CACHE")  # True in the process that makes it
if _OWN_CACHE:
    import tempfile

    os.environ["JAXDEPLOY_TEST_JAX_CACHE"] = tempfile.mkdtemp(prefix="jaxdeploy-test-jax-")
jax.config.update("jax_compilation_cache_dir", os.environ["JAXDEPLOY_TEST_JAX_CACHE"])
jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
# Strict dtype promotion, as optimistix's tests run: an implicit int/float or float32/float64
# promotion inside the library is an error here, not a silent upcast. (optax is not strict-safe:
# the design layer traces its updates under the standard rules.)
jax.config.update("jax_numpy_dtype_promotion", "strict")

import contextlib

import jax.monitoring
import pytest

_COMPILES = [0]


def _on_event(event, duration, **kwargs):
    if event.endswith("backend_compile_duration"):
        _COMPILES[0] += 1


jax.monitoring.register_event_duration_secs_listener(_on_event)


@contextlib.contextmanager
def _count():
    box = {}
    start = _COMPILES[0]
    yield box
    box["n"] = _COMPILES[0] - start


@pytest.fixture
def count_compiles():
    """Context manager factory: ``with count_compiles() as c: ...; c["n"]`` = XLA compilations."""
    return _count


def pytest_unconfigure(config):
    """The process that made this run's compilation cache (tens of MB) removes it at the end."""
    if _OWN_CACHE:
        import shutil

        shutil.rmtree(os.environ["JAXDEPLOY_TEST_JAX_CACHE"], ignore_errors=True)
