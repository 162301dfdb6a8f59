"""No silent drops on the command line: a repeated list option accumulates, a repeated scalar
option is refused (exit 2, naming the option), in every subcommand (walked from the parser)."""

import argparse

import pytest

from jaxdeploy.apps.cli import build_parser, main

PARSER = build_parser()
SUBCOMMANDS = next(a for a in PARSER._actions if isinstance(a, argparse._SubParsersAction)).choices


def _options(kind):
    for name, sub in SUBCOMMANDS.items():
        for action in sub._actions:
            if not action.option_strings or action.nargs == 0 or isinstance(action, argparse._HelpAction):
                continue
            if (action.nargs in ("+", "*")) == (kind == "list"):
                yield name, sub, action


def _required_args(sub, skip):
    """Minimal valid values for the other required arguments of ``sub``."""
    args = []
    for action in sub._actions:
        if action is skip or not action.required:
            continue
        if action.option_strings:
            args += [action.option_strings[0], "0.5"]
        else:
            args.append(str(list(action.choices)[0]) if action.choices else "scene.json")
    return args


def _value(action):
    if action.choices:
        return str(list(action.choices)[0])
    if action.type is int:
        return "4"
    return "0.5" if action.type is not None and action.type is not str else "x"


LISTS = list(_options("list"))
SCALARS = list(_options("scalar"))


def test_every_subcommand_was_walked():
    assert {"bulge", "loop", "three-point", "wing", "deploy", "rod-scene"} <= set(SUBCOMMANDS)
    assert len(LISTS) >= 4 and len(SCALARS) >= 20


@pytest.mark.parametrize("name,sub,action", LISTS, ids=[f"{n} {a.option_strings[0]}" for n, _, a in LISTS])
def test_repeated_list_option_accumulates(name, sub, action):
    opt = action.option_strings[0]
    v = _value(action)
    args = PARSER.parse_args([name, *_required_args(sub, action), opt, v, opt, v, v])
    assert len(getattr(args, action.dest)) == 3


@pytest.mark.parametrize("name,sub,action", SCALARS, ids=[f"{n} {a.option_strings[0]}" for n, _, a in SCALARS])
def test_repeated_scalar_option_is_refused(name, sub, action, capsys):
    opt = action.option_strings[0]
    v = [_value(action)] * (action.nargs if isinstance(action.nargs, int) else 1)  # e.g. --apex X Y
    with pytest.raises(SystemExit) as err:
        PARSER.parse_args([name, *_required_args(sub, action), opt, *v, opt, *v])
    assert err.value.code == 2
    assert f"{opt} given more than once" in capsys.readouterr().err


def test_loop_with_two_stiffness_ratio_options_keeps_both():
    """The case found by hand: ``--stiffness-ratio 0.1 --stiffness-ratio 10`` used to keep only 10."""
    args = PARSER.parse_args(["loop", "--li-over-lo", "0.55", "--stiffness-ratio", "0.1", "--stiffness-ratio", "10"])
    assert args.stiffness_ratio == [0.1, 10.0]


def test_list_default_is_replaced_not_extended():
    assert PARSER.parse_args(["three-point"]).pressure == [2e4, 5e4, 1e5, 1.5e5]
    assert PARSER.parse_args(["three-point", "--pressure", "3e4"]).pressure == [3e4]


def test_main_exits_2_on_a_repeated_scalar():
    with pytest.raises(SystemExit) as err:
        main(["bulge", "--jm", "97.2", "--jm", "50"])
    assert err.value.code == 2
