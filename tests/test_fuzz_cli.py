"""Every subcommand refuses bad input with exit code 2 and exactly one line on standard error,
no traceback, before any long computation: malformed and non-finite numbers (drawn by
hypothesis over every numeric option walked from the parser), out-of-range values, unknown
choices, inconsistent options and file-system faults (a missing file, a folder instead of a
file, an unreadable or non-text file, an output folder that cannot be written). Run
in-process through ``main(argv)``; each table entry is one class of bad input."""

import argparse
import json
import os
import sys

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from jaxdeploy.apps.cli import build_parser, main

sys.path.insert(0, os.path.dirname(__file__))
from _invalid_inputs import assert_cli_refused  # noqa: E402

THOROUGH = os.environ.get("JAXDEPLOY_FUZZ") == "thorough"
PROFILE = settings(max_examples=300 if THOROUGH else 25, deadline=None, derandomize=not THOROUGH,
                   suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])

PARSER = build_parser()
SUBCOMMANDS = next(a for a in PARSER._actions if isinstance(a, argparse._SubParsersAction)).choices


def _refused(argv, capsys, words=None):
    return assert_cli_refused(argv, capsys, words)


@pytest.fixture
def files(tmp_path):
    """The file-system faults: a folder, a non-text file, a NaN literal, a truncated scene, a
    file where a folder must be, a good scene."""
    from jaxdeploy.rods.scenes import cantilever_scene

    (tmp_path / "folder.json").mkdir()
    (tmp_path / "binary.json").write_bytes(b"\xff\xfe\x00")
    (tmp_path / "nan.json").write_text('{"elements": [], "supplies": [{"name": "p", "pressure": NaN}]}')
    good = tmp_path / "good.json"
    cantilever_scene((0.0, -1e-6), 0.5, 2e-3).save(good)
    (tmp_path / "cut.json").write_text(good.read_text()[:50])
    (tmp_path / "plain").write_text("x")
    return tmp_path


#: (class, argv, words the one line must contain); ``{t}`` is the fixture's folder.
WING_SPEC = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "design_examples", "wing.json")

CLI_INVALID = [
    ("unknown subcommand", ["bulgee"], "invalid choice"),
    ("unknown option", ["bulge", "--colour", "red"], "unrecognized arguments"),
    ("bulge jm negative", ["bulge", "--jm", "-1"], "Jm"),
    ("bulge jm not a number", ["bulge", "--jm", "soft"], "--jm"),
    ("bulge jm nan", ["bulge", "--jm", "nan"], "--jm"),
    ("bulge shell ratio below one", ["bulge", "--shell-ratio", "0.5"], "shell_ratio"),
    ("bulge shell ratio inf", ["bulge", "--shell-ratio", "inf"], "--shell-ratio"),
    ("bulge shell model unknown", ["bulge", "--shell-model", "glue"], "shell_model"),
    ("bulge SI values incomplete", ["bulge", "--mu", "6e5"], "--mu, --thickness and --radius"),
    ("bulge radius negative", ["bulge", "--mu", "6e5", "--thickness", "3e-4", "--radius", "-1"], "R"),
    ("master-curve points not an integer", ["master-curve", "--points", "1.5"], "--points"),
    ("master-curve output under a file", ["master-curve", "--out", "{t}/plain/x.png"], "is a file"),
    ("pv shell ratio below one", ["pv", "--shell-ratio", "0.9", "--out", "{t}/pv.png"], "shell_ratio"),
    ("deploy no tubes", ["deploy", "--tubes", "0"], "--tubes"),
    ("deploy fluctuation negative", ["deploy", "--fluctuation", "-0.1"], "--fluctuation"),
    ("deploy too few steps", ["deploy", "--steps", "5"], "--steps"),
    ("deploy seed not an integer", ["deploy", "--seed", "x"], "--seed"),
    ("deploy output under a file", ["deploy", "--out", "{t}/plain/fig.png"], "is a file"),
    ("three-point span negative", ["three-point", "--span", "-0.1", "--no-plot"], "span"),
    ("three-point pressure empty list", ["three-point", "--pressure"], "--pressure"),
    ("loop missing required ratio", ["loop"], "--li-over-lo"),
    ("loop ratio above one", ["loop", "--li-over-lo", "1.5"], "li_over_lo"),
    ("loop stiffness ratio zero", ["loop", "--li-over-lo", "0.5", "--stiffness-ratio", "0"], "--stiffness-ratio"),
    ("loop stiffness ratio inf", ["loop", "--li-over-lo", "0.5", "--stiffness-ratio", "inf"], "--stiffness-ratio"),
    ("loop stiffness ratio given twice as scalar", ["loop", "--li-over-lo", "0.5", "--li-over-lo", "0.6"],
     "more than once"),
    ("wing segments one", ["wing", "--n-segments", "1", "--no-plot"], "n_segments"),
    ("rod-scene missing file", ["rod-scene", "{t}/none.json", "--no-plot"], "does not exist"),
    ("rod-scene folder", ["rod-scene", "{t}/folder.json", "--no-plot"], "folder"),
    ("rod-scene not text", ["rod-scene", "{t}/binary.json", "--no-plot"], "cannot be read"),
    ("rod-scene NaN literal", ["rod-scene", "{t}/nan.json", "--no-plot"], "NaN"),
    ("rod-scene truncated", ["rod-scene", "{t}/cut.json", "--no-plot"], "not valid JSON"),
    ("rod-scene segments one", ["rod-scene", "{t}/good.json", "--n-segments", "1", "--no-plot"], "n_segments"),
    ("rod-scene output under a file", ["rod-scene", "{t}/good.json", "--out", "{t}/plain/o"], "is a file"),
    ("gridshell one cell", ["gridshell", "--cells", "1", "--no-plot"], "cells"),
    ("gridshell surface unknown", ["gridshell", "--surface", "torus"], "--surface"),
    ("tolerance spec missing", ["tolerance", "{t}/no_such_spec.json"], "SPEC"),
    ("tolerance one sample", ["tolerance", WING_SPEC, "--samples", "1"], "--samples"),
    ("tolerance no process", ["tolerance", WING_SPEC, "--processes", "0"], "--processes"),
    ("tolerance half a cluster", ["tolerance", WING_SPEC, "--coordinator", "127.0.0.1:1"], "--coordinator"),
    ("gridshell radius negative", ["gridshell", "--radius", "-1", "--cells", "2", "--no-plot"], "radius"),
    ("design spec missing", ["design", "{t}/none.json"], "does not exist"),
    ("design spec is a folder", ["design", "{t}/folder.json"], "folder"),
    ("design spec not text", ["design", "{t}/binary.json"], "cannot be read"),
    ("design zero starts", ["design", "{t}/good.json", "--starts", "0"], "--starts"),
    ("design screen without starts", ["design", "{t}/good.json", "--screen"], "--screen"),
    ("design checkpoint with starts", ["design", "{t}/good.json", "--starts", "2", "--checkpoint", "{t}/c.npz"],
     "--checkpoint"),
    ("design example with starts", ["design", "loop", "--starts", "2"], "--starts"),
    ("design zero steps", ["design", "loop", "--steps", "0"], "--steps"),
    ("design output under a file", ["design", "loop", "--out", "{t}/plain/d"], "is a file"),
    ("deploy-path one frame", ["deploy-path", "wing", "--frames", "1"], "--frames"),
    ("deploy-path weight negative", ["deploy-path", "wing", "--weight", "-1"], "--weight"),
    ("deploy-path fluctuation too large", ["deploy-path", "wing", "--fluctuation", "11"], "--fluctuation"),
    ("deploy-path scene missing", ["deploy-path", "{t}/none.json"], "no such file"),
    ("deploy-path scene is a folder", ["deploy-path", "{t}/folder.json"], "is a folder"),
    ("deploy-path scene NaN literal", ["deploy-path", "{t}/nan.json"], "NaN"),
    ("deploy-path output under a file", ["deploy-path", "wing", "--out", "{t}/plain/p"], "is a file"),
    ("reproduce section unknown", ["reproduce", "--only", "fig9"], "--only"),
    ("reproduce output under a file", ["reproduce", "--out", "{t}/plain/r"], "is a file"),
]


def test_every_subcommand_has_invalid_classes():
    """(The table's size is counted with the others in test_fuzz_tables.py.)"""
    covered = {argv[0] for _, argv, _ in CLI_INVALID}
    assert set(SUBCOMMANDS) <= covered


@pytest.mark.parametrize("name,argv,words", CLI_INVALID, ids=[c[0] for c in CLI_INVALID])
def test_invalid_cli_input_exits_2_with_one_line(name, argv, words, files, capsys):
    _refused([a.replace("{t}", str(files)) for a in argv], capsys, words)


def test_unreadable_and_unwritable_paths(files, capsys, monkeypatch):
    """Permission faults, simulated (this suite may run as root, where chmod does not bite)."""
    real_open = open
    locked = files / "good.json"

    def denied(p, *a, **k):
        if str(p) == str(locked):
            raise PermissionError(13, "Permission denied", str(p))
        return real_open(p, *a, **k)

    monkeypatch.setattr("builtins.open", denied)
    _refused(["rod-scene", str(locked), "--no-plot"], capsys, "cannot be read")
    monkeypatch.undo()
    ro = files / "ro"
    ro.mkdir()
    real_access = os.access
    monkeypatch.setattr(os, "access", lambda p, m: False if str(p) == str(ro) else real_access(p, m))
    _refused(["rod-scene", str(locked), "--out", str(ro / "o")], capsys, "not writable")


def _numeric_options():
    for name, sub in sorted(SUBCOMMANDS.items()):
        for action in sub._actions:
            if action.option_strings and action.type not in (None, str) and not action.choices:
                yield name, sub, action


NUMERIC = list(_numeric_options())


def _required(sub, skip):
    out = []
    for a in sub._actions:
        if a is skip or not a.required:
            continue
        out += [a.option_strings[0], "0.5"] if a.option_strings else ["scene.json"]
    return out


@PROFILE
@given(case=st.sampled_from(NUMERIC),
       token=st.sampled_from(["nan", "NaN", "inf", "-inf", "1e400", "-1e999", "abc", "", "1,5", "0x10", "1/2",
                              "nan(1)", "1e", ".", "+-1"]) | st.text(alphabet="xyz!@#", min_size=1, max_size=4))
def test_any_malformed_number_is_refused_at_parsing(case, token, capsys):
    """Every numeric option of every subcommand: a malformed or non-finite number is exit 2,
    one line naming the option, before the command runs."""
    name, sub, action = case
    opt = action.option_strings[0]
    capsys.readouterr()
    with pytest.raises(SystemExit) as stop:  # the parser main() uses; the command never runs
        PARSER.parse_args([name, *_required(sub, action), f"{opt}={token}"])
    lines = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert stop.value.code == 2 and len(lines) == 1 and "Traceback" not in lines[0]
    assert opt in lines[0] or "expected" in lines[0], lines[0]


def test_numeric_options_were_walked():
    assert len(NUMERIC) >= 25 and {n for n, _, _ in NUMERIC} >= {"bulge", "deploy", "loop", "three-point", "wing",
                                                                  "rod-scene", "gridshell", "design"}


def test_json_of_a_refused_command_is_not_printed(capsys, files):
    """A refused command prints nothing on standard output (no half document to parse)."""
    capsys.readouterr()
    try:
        main(["loop", "--li-over-lo", "2", "--json"])
    except SystemExit:
        pass
    out = capsys.readouterr().out
    assert out == "" or json.loads(out) is None
