"""Shared checks of the invalid-input tables of the fuzzing tests: each entry ``(name, make,
field)`` is one class of bad input; ``make()`` must raise ``ValueError`` naming ``field``. On
the command line, each entry ``(name, argv, words)`` must exit 2 with one line naming ``words``."""

import pytest


def assert_named_value_error(name, make, field):
    with pytest.raises(ValueError) as err:
        make()
    assert field in str(err.value), f"{name}: message {str(err.value)!r} does not name {field!r}"


#: In :func:`edited`: remove the field instead of setting it.
DELETE = object()


def edited(d: dict, change: dict) -> dict:
    """A deep copy of the JSON-like ``d`` with ``change`` applied: each key a path of fields and
    list indices joined by ``__`` (``"elements__0__supply"``), each value the new one, or
    :data:`DELETE` to remove that field."""
    import copy

    d = copy.deepcopy(d)
    for path, value in change.items():
        *head, last = path.split("__")
        node = d
        for k in head:
            node = node[int(k)] if k.isdigit() else node[k]
        key = int(last) if last.isdigit() else last
        if value is DELETE:
            del node[key]
        else:
            node[key] = value
    return d


def assert_thirty_per_family(tables: dict):
    """Every family of ``tables`` (family -> list of classes) has at least 30 classes, and no
    class name stands twice in a family."""
    counts = {family: len(table) for family, table in tables.items()}
    assert min(counts.values()) >= 30, counts
    for family, table in tables.items():
        names = [c[0] for c in table]
        assert len(set(names)) == len(names), (family, sorted({n for n in names if names.count(n) > 1}))


def run_cli(argv, capsys):
    """``(exit code, non-empty stderr lines)`` of ``jaxdeploy argv``, run in this process."""
    from jaxdeploy.apps.cli import main

    capsys.readouterr()
    try:
        code = main(argv)
    except SystemExit as stop:  # argparse's own refusal
        code = stop.code
    err = capsys.readouterr().err
    return code, [line for line in err.splitlines() if line.strip()]


def assert_cli_refused(argv, capsys, words=None):
    """``jaxdeploy argv`` exits 2 with exactly one line (no traceback) containing ``words``."""
    code, lines = run_cli(argv, capsys)
    assert code == 2, (argv, code, lines)
    assert len(lines) == 1 and "Traceback" not in lines[0], (argv, lines)
    if words is not None:
        assert words in lines[0], (argv, lines[0])
    return lines[0]


#: The fuzzing modules and the names of their invalid-input tables (``TABLES``: family ->
#: list of classes; ``INVALID``/``SPEC_INVALID``/``CLI_INVALID``: one family each).
_MODULES = {"test_fuzz_physics": "INVALID", "test_fuzz_inflation": "INVALID", "test_fuzz_rods": "TABLES",
            "test_fuzz_spatial": "TABLES", "test_fuzz_spec": "SPEC_INVALID", "test_fuzz_cli": "CLI_INVALID",
            "test_fuzz_contact": "TABLES", "test_fuzz_path": "TABLES", "test_fuzz_gridshell": "TABLES"}


def invalid_class_counts() -> dict:
    """``{family: number of invalid-input classes}`` read from the tables themselves (the
    numbers of ``docs/reliability.md``: ``python tests/_invalid_inputs.py`` prints them)."""
    import importlib

    out = {}
    for mod, attr in _MODULES.items():
        table = getattr(importlib.import_module(mod), attr)
        if isinstance(table, dict):
            out.update({family: len(rows) for family, rows in table.items()})
        else:
            out[mod.removeprefix("test_fuzz_")] = len(table)
    return out


if __name__ == "__main__":  # pragma: no cover
    import os
    import sys

    import jax

    jax.config.update("jax_enable_x64", True)
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    counts = invalid_class_counts()
    for family, n in counts.items():
        print(f"{family}: {n}")
    print(f"total: {sum(counts.values())}")
