"""The suite's own invalid-input tables, counted in one place: every family of every fuzzing
module holds at least thirty distinct classes (the numbers of ``docs/reliability.md``), and the
spec's classes with the hand-written table of ``test_design_spec.py`` and the file faults reach
eighty."""

import importlib

import pytest

from _invalid_inputs import _MODULES, assert_thirty_per_family


def _tables():
    out = {}
    for mod, attr in _MODULES.items():
        table = getattr(importlib.import_module(mod), attr)
        out.update(table if isinstance(table, dict) else {mod.removeprefix("test_fuzz_"): table})
    return out


def test_every_invalid_input_table_has_thirty_distinct_classes():
    tables = _tables()
    assert len(tables) >= len(_MODULES)
    assert_thirty_per_family(tables)


def test_the_spec_classes_with_the_hand_written_table_reach_eighty():
    spec = importlib.import_module("test_fuzz_spec")
    # 7 file faults, 1 unreadable, 1 unwritable, less the NaN one shared with the table
    assert len(spec.BAD) + len(spec.SPEC_INVALID) + 8 >= 80


def test_the_counter_can_fail():
    with pytest.raises(AssertionError):
        assert_thirty_per_family({"small": [("a",)] * 29})
    with pytest.raises(AssertionError):
        assert_thirty_per_family({"twice": [("a",)] * 30})
