"""The command line's edges: standard output closed early (``jaxdeploy ... --json | head -c 10``)
ends quietly, without a ``BrokenPipeError`` traceback, for every subcommand; a literal ``--``
given as an option's value (``--jm=--``), which argparse would strip and replace by an empty
list, is refused with exit 2 and one line, for every option of every subcommand."""

import argparse
import io
import os
import subprocess
import sys

import pytest

import jaxdeploy.apps.cli as cli
from jaxdeploy.apps.cli import EXIT_BROKEN_PIPE, build_parser, main

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PARSER = build_parser()
SUBCOMMANDS = next(a for a in PARSER._actions if isinstance(a, argparse._SubParsersAction)).choices


def _required(sub):
    out = []
    for a in sub._actions:
        if a.required:
            out += [a.option_strings[0], "0.5"] if a.option_strings else ["scene.json"]
    return out


def _run_into_a_closed_pipe(argv):
    """Run ``python -m jaxdeploy.apps.cli argv`` with standard output a pipe whose reader has
    already gone (what ``| head -c 10`` leaves behind, without the race): ``(code, stderr)``."""
    r, w = os.pipe()
    os.close(r)
    try:
        env = {**os.environ, "JAXDEPLOY_CACHE_DIR": "off", "PYTHONPATH": ROOT, "JAX_PLATFORMS": "cpu"}
        p = subprocess.run([sys.executable, "-m", "jaxdeploy.apps.cli", *argv], stdout=w, stderr=subprocess.PIPE,
                           text=True, env=env, cwd=ROOT, timeout=300)
    finally:
        os.close(w)
    return p.returncode, p.stderr


def test_closed_stdout_ends_quietly_in_a_subprocess():
    """The real command, the real interpreter exit (its final flush of stdout included)."""
    code, err = _run_into_a_closed_pipe(["bulge", "--json"])
    assert "Traceback" not in err and "BrokenPipe" not in err and "Exception ignored" not in err, err
    assert "error" not in err.lower(), err
    assert code == EXIT_BROKEN_PIPE


class _ClosedPipe(io.TextIOBase):
    def write(self, s):
        raise BrokenPipeError(32, "Broken pipe")

    def flush(self):
        raise BrokenPipeError(32, "Broken pipe")


@pytest.mark.parametrize("name", sorted(SUBCOMMANDS))
def test_every_subcommand_ends_quietly_on_a_closed_stdout(name, monkeypatch, tmp_path, capsys):
    """Every subcommand's handler runs under the one guard of :func:`main`: a handler printing
    into a closed pipe (here a stand-in for the real one, which would run the whole command)
    exits with ``EXIT_BROKEN_PIPE`` and prints nothing on standard error."""
    real = cli.build_parser
    ran = []

    def fake(args):
        ran.append(args.command)
        print("{" + " " * 100000 + "}")
        return 0

    def patched():
        parser = real()
        subs = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices
        subs[name].set_defaults(func=fake)
        return parser

    monkeypatch.setattr(cli, "build_parser", patched)
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys, "stdout", _ClosedPipe())
    code = main([name, *_required(SUBCOMMANDS[name])])
    monkeypatch.undo()
    assert ran == [name] and code == EXIT_BROKEN_PIPE
    assert capsys.readouterr().err == ""


def test_help_into_a_closed_stdout_is_quiet(monkeypatch, capsys):
    monkeypatch.setattr(sys, "stdout", _ClosedPipe())
    with pytest.raises(SystemExit) as stop:
        main(["loop", "--help"])
    monkeypatch.undo()
    assert stop.value.code == 0 and capsys.readouterr().err == ""


def _options():
    for name, sub in sorted(SUBCOMMANDS.items()):
        for a in sub._actions:
            if a.option_strings and not isinstance(a, argparse._HelpAction):
                yield name, sub, a


OPTIONS = list(_options())


@pytest.mark.parametrize("name,sub,action", OPTIONS, ids=[f"{n} {a.option_strings[0]}" for n, _, a in OPTIONS])
def test_double_dash_as_an_option_value_is_refused(name, sub, action, capsys):
    """``--opt=--``: exit 2, one line naming the option, never a silently emptied value."""
    opt = action.option_strings[0]
    capsys.readouterr()
    with pytest.raises(SystemExit) as stop:
        PARSER.parse_args([name, *[t for t in _required(sub) if t != opt], f"{opt}=--"])
    lines = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert stop.value.code == 2 and len(lines) == 1 and "Traceback" not in lines[0], lines
    assert opt in lines[0], lines[0]


def test_regression_jm_double_dash_is_refused_not_passed_as_an_empty_list(capsys):
    """Found by hand (issue 13): ``bulge --jm=--`` reached the bulging solver as ``Jm = []`` and
    failed there with an unrelated message."""
    capsys.readouterr()
    with pytest.raises(SystemExit) as stop:  # parse only: no solve runs
        PARSER.parse_args(["bulge", "--jm=--"])
    assert stop.value.code == 2
    assert "'--' is not a value" in capsys.readouterr().err
    # what stays accepted: a value that merely starts with dashes, for a string option
    args = PARSER.parse_args(["rod-scene", "scene.json", "--out=--x"])
    assert args.out == "--x"
    args = PARSER.parse_args(["rod-scene", "--", "scene.json"])  # '--' as the end-of-options marker
    assert args.file == "scene.json"


def test_options_were_walked():
    assert len(OPTIONS) >= 60 and {n for n, _, _ in OPTIONS} == set(SUBCOMMANDS)
