"""Deprecated names: one warning per old name and process, then the new name's answer.

The rods layer speaks one vocabulary (``docs/architecture.md#one-vocabulary``); its former names
stay for one release as thin aliases built here: :func:`alias` (a renamed function),
:func:`module_getattr` (renamed classes and constants, served by a module's ``__getattr__``),
:func:`model_first` (a function whose arguments now put the model first) and :func:`keyword`
(a renamed keyword argument). Each warns once with a :class:`DeprecationWarning` naming the new
spelling; none changes a result.
"""

from __future__ import annotations

import functools
import warnings

__all__ = ["warn_once", "alias", "module_getattr", "model_first", "keyword", "reset"]

_WARNED: set = set()


def warn_once(old: str, new: str) -> None:
    """A :class:`DeprecationWarning` "``old`` is deprecated: use ``new``", the first time only."""
    if old in _WARNED:
        return
    _WARNED.add(old)
    warnings.warn(f"{old} is deprecated: use {new}", DeprecationWarning, stacklevel=3)


def reset() -> None:
    """Forget which warnings were given (tests that check a warning appears)."""
    _WARNED.clear()


def alias(fn, old: str, new: str):
    """``fn`` under its former name ``old``: same signature and answer, one warning."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        warn_once(old, new)
        return fn(*args, **kwargs)

    wrapper.__doc__ = f"Deprecated alias of :func:`{new}` (warns once)."
    return wrapper


def module_getattr(module: str, renamed: dict):
    """A module ``__getattr__`` serving ``renamed = {old: (new_dotted_name, getter)}``: the
    object from ``getter()`` with one warning; any other name raises ``AttributeError``."""

    def __getattr__(name):
        if name in renamed:
            new, get = renamed[name]
            warn_once(f"{module}.{name}", new)
            return get()
        raise AttributeError(f"module {module!r} has no attribute {name!r}")

    return __getattr__


def model_first(first, second, model_type, name: str):
    """``(model, unknowns)`` from a call's first two arguments, model first; the former order
    ``(unknowns, model)`` is accepted with one warning."""
    if not isinstance(first, model_type) and isinstance(second, model_type):
        warn_once(f"{name}(x, model)", f"{name}(model, x)")
        return second, first
    return first, second


def keyword(kwargs: dict, old: str, new: str, value, default, where: str):
    """The value of keyword ``new`` when a caller may still pass the former ``old`` (one
    warning); both given is a ``ValueError``."""
    if old not in kwargs:
        return value
    if value is not default:
        raise ValueError(f"{where}: give {new}= only (the former name {old}= is deprecated), got both")
    warn_once(f"{where}({old}=...)", f"{where}({new}=...)")
    return kwargs.pop(old)
