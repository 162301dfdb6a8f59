"""The ``jaxdeploy`` command line.

Each subcommand lives in its own module of this package and exposes
``register(subparsers)``, which adds its parser and sets ``func`` to a callable taking the
parsed ``argparse.Namespace`` and returning an exit code. Modules are discovered, so a new
layer adds a command without touching this file.

The CLI turns on float64 before any computation (the library itself never does), draws
figures with matplotlib's Agg backend (``MPLBACKEND``, if set, wins), and keeps JAX's
persistent compilation cache in the user's cache folder, so a repeated command reuses the
compiled code of the last one: ``$XDG_CACHE_HOME/jaxdeploy/jax`` (default
``~/.cache/jaxdeploy/jax``). The environment variable ``JAXDEPLOY_CACHE_DIR`` moves it, and
``JAXDEPLOY_CACHE_DIR=off`` (or an empty value) turns it off. Subcommand modules import the
library lazily, inside their handlers, so a command loads only the layers it needs.
"""

from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import sys

CACHE_ENV = "JAXDEPLOY_CACHE_DIR"
_OFF = ("", "0", "off", "none", "false")


def cache_dir() -> str | None:
    """The persistent compilation cache folder for this process, or None when turned off."""
    where = os.environ.get(CACHE_ENV)
    if where is not None:
        return None if where.strip().lower() in _OFF else os.path.expanduser(where)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "jaxdeploy", "jax")


def _configure_jax():
    import jax

    jax.config.update("jax_enable_x64", True)
    where = cache_dir()
    if where is not None:
        jax.config.update("jax_compilation_cache_dir", where)
        # cache every program: the CLI's solves compile in 0.1-5 s each
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
        jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="jaxdeploy",
        description="Differentiable design of soft deployable core-shell inflatable structures.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue
        module = importlib.import_module(f"{__name__}.{info.name}")
        register = getattr(module, "register", None)
        if register is not None:
            register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    os.environ.setdefault("MPLBACKEND", "Agg")
    _configure_jax()
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "func", None) is None:
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except ValueError as err:
        print(f"jaxdeploy {args.command}: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
