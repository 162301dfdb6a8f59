"""Field validators of design specs (:mod:`jaxdeploy.design.spec`): each checks one JSON value
and raises ``ValueError`` naming the field (``where``), its value and what is allowed.

Shared by every section of a spec (parameters, objectives, optimiser, and any section a later
module adds), so that one kind of field reads and fails the same way everywhere."""

from __future__ import annotations

import math
import os
import re

__all__ = ["UNITS", "check_keys", "number", "boolean", "string", "pair", "existing_path"]

#: Units accepted in ``"<number> <unit>"`` strings, by parameter family (factor to SI).
UNITS = {
    "length": {"m": 1.0, "cm": 1e-2, "mm": 1e-3},
    "pressure": {"Pa": 1.0, "kPa": 1e3, "MPa": 1e6, "bar": 1e5},
    "shell_ratio": {"": 1.0},
}


def check_keys(where, d, allowed, required=()):
    """``d`` is an object with keys among ``allowed`` and every key of ``required``."""
    if not isinstance(d, dict):
        raise ValueError(f"{where} must be an object, got {d!r}")
    unknown = sorted(set(d) - set(allowed))
    if unknown:
        raise ValueError(f"{where} has unknown fields {unknown}; allowed {list(allowed)}")
    missing = [k for k in required if k not in d]
    if missing:
        raise ValueError(f"{where} is missing fields {missing}")


def number(where, x, *, lo=-math.inf, hi=math.inf, lo_open=False, family=None, integer=False):
    """A finite number (optionally ``"<value> <unit>"`` of ``family``) in the given range."""
    if isinstance(x, str) and family is not None:
        m = re.fullmatch(r"\s*([-+0-9.eE]+)\s*([A-Za-z]*)\s*", x)
        units = UNITS[family]
        if m is None or m.group(2) not in units:
            raise ValueError(f"{where} must be a number (SI) or a string '<number> <unit>' with unit in "
                             f"{[u for u in units if u]}, got {x!r}")
        try:
            x = float(m.group(1)) * units[m.group(2)]
        except ValueError:
            raise ValueError(f"{where} must be a number, got {x!r}") from None
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        raise ValueError(f"{where} must be a number, got {x!r}")
    if integer and not isinstance(x, int):
        raise ValueError(f"{where} must be an integer, got {x!r}")
    try:
        x = int(x) if integer else float(x)
    except OverflowError:  # an integer literal beyond the float range (JSON allows 10**400)
        raise ValueError(f"{where} must be finite, got an integer of {len(str(x))} digits") from None
    if not math.isfinite(x):
        raise ValueError(f"{where} must be finite, got {x!r}")
    if (x <= lo if lo_open else x < lo) or x > hi:
        left = "(" if lo_open else "["
        raise ValueError(f"{where} must lie in {left}{lo}, {hi}], got {x!r}")
    return x


def boolean(where, x):
    """``true`` or ``false``."""
    if not isinstance(x, bool):
        raise ValueError(f"{where} must be true or false, got {x!r}")
    return x


def string(where, x, choices=None):
    """A non-empty string (one of ``choices`` when given)."""
    if not isinstance(x, str) or not x:
        raise ValueError(f"{where} must be a non-empty string, got {x!r}")
    if choices is not None and x not in choices:
        raise ValueError(f"{where} must be one of {list(choices)}, got {x!r}")
    return x


def pair(where, x):
    """A point ``[x, y]`` in m."""
    if not (isinstance(x, list) and len(x) == 2):
        raise ValueError(f"{where} must be a pair [x, y] in m, got {x!r}")
    return [number(f"{where}[{i}]", v) for i, v in enumerate(x)]


def existing_path(where, x, base):
    """The absolute path of an existing *file* ``x`` (relative to ``base``); a folder is refused
    naming the field (``spec.scene: 'x/' is a directory, expected a JSON file``)."""
    p = string(where, x)
    full = p if os.path.isabs(p) else os.path.normpath(os.path.join(base, p))
    if not os.path.exists(full):
        raise ValueError(f"{where} names the file {p!r}, which does not exist (looked for {full!r})")
    if os.path.isdir(full):
        kind = "a JSON file" if where.endswith("scene") else "a file"
        raise ValueError(f"{where}: {p!r} is a directory, expected {kind}")
    return full
