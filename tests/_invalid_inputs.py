"""Shared checks of the invalid-input tables of the fuzzing tests: each entry ``(name, make,
field)`` is one class of bad input; ``make()`` must raise ``ValueError`` naming ``field``. On
the command line, each entry ``(name, argv, words)`` must exit 2 with one line naming ``words``."""

import pytest


def assert_named_value_error(name, make, field):
    with pytest.raises(ValueError) as err:
        make()
    assert field in str(err.value), f"{name}: message {str(err.value)!r} does not name {field!r}"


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
