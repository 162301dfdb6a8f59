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
import math
import os
import pkgutil
import sys

__all__ = ["CACHE_ENV", "cache_dir", "build_parser", "EXIT_BROKEN_PIPE", "main"]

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


class _StoreOnce(argparse._StoreAction):
    """A scalar option given twice is an error (argparse would keep the last value silently)."""

    def __call__(self, parser, namespace, values, option_string=None):
        seen = namespace.__dict__.setdefault("_given", set())
        if self.dest in seen:
            parser.error(f"{option_string} given more than once (give it once)")
        seen.add(self.dest)
        super().__call__(parser, namespace, values, option_string)


class _ExtendFresh(argparse._StoreAction):
    """A list option given several times accumulates (``--x 1 2 --x 3`` is ``[1, 2, 3]``); the
    first use replaces the default instead of extending it."""

    def __call__(self, parser, namespace, values, option_string=None):
        seen = namespace.__dict__.setdefault("_given", set())
        current = list(getattr(namespace, self.dest) or []) if self.dest in seen else []
        seen.add(self.dest)
        setattr(namespace, self.dest, current + list(values))


def _finite_float(text: str) -> float:
    """``float`` for the command line: ``nan``, ``inf`` and numbers beyond the float range are
    refused at parsing (exit 2), so no command sees a non-finite option."""
    value = float(text)
    if not math.isfinite(value):
        raise ValueError(text)
    return value


_finite_float.__name__ = "finite float"  # argparse names the type in its message


def _no_silent_overrides(parser: argparse.ArgumentParser) -> None:
    """Give every plain ``store`` option of ``parser`` the once-only or accumulating behaviour,
    and every ``float`` option (or argument) the finite-only parser."""
    for action in parser._actions:
        if action.type is float:
            action.type = _finite_float
        if type(action) is argparse._StoreAction and action.option_strings:
            action.__class__ = _ExtendFresh if action.nargs in ("+", "*") else _StoreOnce


class _Parser(argparse.ArgumentParser):
    """An argument error is one line on standard error (exit 2), like every other refused
    input of the command line; ``--help`` still prints the usage.

    A literal ``--`` given as an option's value (``--jm=--``, ``--out=--``) is refused: argparse
    would strip it as the end-of-options marker and hand the command an empty list in place of
    the value. (``--jm -- 5`` is argparse's own "expected one argument"; ``--jm=--5`` is a
    malformed number; a string option keeps ``--x`` as given.)"""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")

    def _get_values(self, action, arg_strings):
        if action.option_strings and "--" in arg_strings and action.nargs not in (argparse.PARSER,
                                                                                 argparse.REMAINDER):
            self.error(f"argument {'/'.join(action.option_strings)}: '--' is not a value (give the value itself, "
                       f"e.g. {action.option_strings[0]}=VALUE)")
        return super()._get_values(action, arg_strings)


def _check_output(path) -> None:
    """Refuse, before any work, an output path that cannot be written: a file where a folder
    must be, or a folder that is not writable (``--out`` names a folder or a file)."""
    where = os.path.abspath(os.path.expanduser(str(path)))
    parent = where
    while not os.path.exists(parent):
        parent = os.path.dirname(parent)
    if parent != where and not os.path.isdir(parent):
        raise ValueError(f"--out {str(path)!r} cannot be written: {parent!r} is a file, not a folder")
    folder = parent if os.path.isdir(parent) else os.path.dirname(parent)
    if not os.access(folder, os.W_OK | os.X_OK):
        raise ValueError(f"--out {str(path)!r} cannot be written: folder {folder!r} is not writable")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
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
    for child in sub.choices.values():
        _no_silent_overrides(child)
    return parser


#: Exit code when standard output is closed early (``jaxdeploy ... --json | head -c 10``):
#: 128 + SIGPIPE, what a shell reports for a tool ended by a closed pipe.
EXIT_BROKEN_PIPE = 141


def _quiet_broken_pipe() -> int:
    """Standard output's reader has gone: point stdout at ``os.devnull`` (so the interpreter's
    final flush cannot raise again) and exit quietly (:data:`EXIT_BROKEN_PIPE`, nothing printed)."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError):  # stdout without a file descriptor (captured): nothing to redirect
        pass
    return EXIT_BROKEN_PIPE


def main(argv: list[str] | None = None) -> int:
    """Run ``jaxdeploy argv``; returns the exit code (0 done, 1 not converged, 2 refused input,
    :data:`EXIT_BROKEN_PIPE` when standard output was closed early)."""
    try:
        code = _main(argv)
        sys.stdout.flush()  # a closed pipe shows here, inside the guard, not at interpreter exit
        return code
    except BrokenPipeError:
        return _quiet_broken_pipe()


def _main(argv):
    os.environ.setdefault("MPLBACKEND", "Agg")
    _configure_jax()
    parser = build_parser()
    args = parser.parse_args(argv)
    args.__dict__.pop("_given", None)
    if getattr(args, "func", None) is None:
        parser.print_help()
        return 2
    try:
        if getattr(args, "out", None):
            _check_output(args.out)
        return int(args.func(args) or 0)
    except BrokenPipeError:
        raise
    except ValueError as err:
        print(f"jaxdeploy {args.command}: error: {err}", file=sys.stderr)
        return 2
    except OSError as err:  # a file-system fault while writing: one line, not a traceback
        print(f"jaxdeploy {args.command}: error: {err.strerror or err}: {err.filename or ''}".rstrip(": "),
              file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
