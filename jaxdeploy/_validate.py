"""Eager input validation shared by every public constructor and function.

Each check runs on concrete (Python or NumPy) values before any tracing and raises a
``ValueError`` that names the field, the offending value and what is allowed. Traced
values (inside ``jit``/``vmap``/``grad``) are passed through unchecked: validation is the
caller's job at the boundary, never a side effect inside compiled code.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import jax
import numpy as np

__all__ = ["is_concrete", "finite", "positive", "nonnegative", "in_range", "greater_than", "one_of"]


def is_concrete(value) -> bool:
    """True when ``value`` holds data we can inspect now (not a JAX tracer)."""
    leaves = jax.tree_util.tree_leaves(value)
    return not any(isinstance(leaf, jax.core.Tracer) for leaf in leaves)


def _as_array(name: str, value) -> np.ndarray | None:
    """``value`` as a float array, or None when traced. Strings, booleans and objects are
    refused even where NumPy would convert them (``"1.5"``, ``True``): a number is a number."""
    if not is_concrete(value):
        return None
    try:
        raw = np.asarray(value)
        if raw.dtype.kind not in "iufV":  # V: bfloat16 and the other ml_dtypes floats
            raise TypeError(f"dtype {raw.dtype}")
        return np.asarray(raw, dtype=float)
    except (TypeError, ValueError) as err:
        raise ValueError(f"{name} must be a real number or array, got {value!r}") from err


def _show(arr: np.ndarray):
    return arr.item() if arr.ndim == 0 else arr.tolist()


def finite(name: str, value) -> None:
    """Raise unless every entry of ``value`` is finite."""
    arr = _as_array(name, value)
    if arr is not None and not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {_show(arr)}")


def positive(name: str, value) -> None:
    """Raise unless every entry of ``value`` is finite and > 0."""
    finite(name, value)
    arr = _as_array(name, value)
    if arr is not None and not np.all(arr > 0):
        raise ValueError(f"{name} must be > 0, got {_show(arr)}")


def nonnegative(name: str, value) -> None:
    """Raise unless every entry of ``value`` is finite and >= 0."""
    finite(name, value)
    arr = _as_array(name, value)
    if arr is not None and not np.all(arr >= 0):
        raise ValueError(f"{name} must be >= 0, got {_show(arr)}")


def in_range(
    name: str,
    value,
    lower: float = -math.inf,
    upper: float = math.inf,
    *,
    lower_open: bool = False,
    upper_open: bool = False,
) -> None:
    """Raise unless every entry lies in the interval (lower, upper) with the given openness."""
    finite(name, value)
    arr = _as_array(name, value)
    if arr is None:
        return
    lo_ok = arr > lower if lower_open else arr >= lower
    hi_ok = arr < upper if upper_open else arr <= upper
    if not np.all(lo_ok & hi_ok):
        lb = "(" if lower_open else "["
        ub = ")" if upper_open else "]"
        raise ValueError(f"{name} must lie in {lb}{lower}, {upper}{ub}, got {_show(arr)}")


def greater_than(name: str, value, bound, bound_name: str) -> None:
    """Raise unless ``value > bound`` entrywise (both concrete)."""
    arr = _as_array(name, value)
    barr = _as_array(bound_name, bound)
    if arr is None or barr is None:
        return
    if not np.all(arr > barr):
        raise ValueError(f"{name} must be > {bound_name} = {_show(barr)}, got {_show(arr)}")


def one_of(name: str, value, allowed: Iterable[str]) -> None:
    """Raise unless ``value`` is one of the allowed names."""
    allowed = tuple(allowed)
    if value not in allowed:
        raise ValueError(f"{name} must be one of {allowed}, got {value!r}")
