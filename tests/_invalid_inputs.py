"""Shared check of the invalid-input tables of the fuzzing tests: each entry ``(name, make,
field)`` is one class of bad input; ``make()`` must raise ``ValueError`` naming ``field``."""

import pytest


def assert_named_value_error(name, make, field):
    with pytest.raises(ValueError) as err:
        make()
    assert field in str(err.value), f"{name}: message {str(err.value)!r} does not name {field!r}"
