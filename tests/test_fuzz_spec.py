"""Property-based checks of design specs (``design.spec``), beside the hand-written table of
``tests/test_design_spec.py`` (``BAD``): random valid specs parse, and ``save`` then ``load``
is a fixed point with the same problem fingerprint; wrong types, out-of-range numbers and
file-system faults are ``ValueError`` s naming the field or the file. Quick hypothesis
profile in the default run; ``JAXDEPLOY_FUZZ=thorough`` for more examples."""

import copy
import json
import os
import sys

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

sys.path.insert(0, os.path.dirname(__file__))
from _invalid_inputs import assert_named_value_error  # noqa: E402
from test_design_spec import BAD, _base  # noqa: E402

from jaxdeploy.design.spec import load_spec, parse_spec  # noqa: E402

THOROUGH = os.environ.get("JAXDEPLOY_FUZZ") == "thorough"
PROFILE = settings(max_examples=100 if THOROUGH else 8, deadline=None, derandomize=not THOROUGH,
                   suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])


@PROFILE
@given(lo=st.floats(0.01, 0.1), span=st.floats(0.02, 1.0), frac=st.floats(0.05, 0.95),
       p_unit=st.sampled_from(["Pa", "kPa", "MPa"]), weight=st.floats(0.0, 100.0),
       method=st.sampled_from(["lbfgs", "adam"]), steps=st.integers(0, 1000), frozen=st.booleans())
def test_valid_specs_parse_and_save_load_is_a_fixed_point(lo, span, frac, p_unit, weight, method, steps, frozen,
                                                          tmp_path_factory):
    d = _base()
    hi = lo + span
    d["parameters"][0].update(lower=lo, upper=hi, initial=lo + frac * span, frozen=frozen)
    scale = {"Pa": 1.0, "kPa": 1e3, "MPa": 1e6}[p_unit]
    d["parameters"][1].update(lower=f"{1e3 / scale:.6g} {p_unit}", upper=f"{1e6 / scale:.6g} {p_unit}")
    d["objectives"][0]["weight"] = weight
    d["optimizer"] = {"method": method, "steps": steps}
    folder = tmp_path_factory.mktemp("specfuzz")
    a = parse_spec(copy.deepcopy(d), str(folder))
    assert a.space["length/a"].value == pytest.approx(lo + frac * span, rel=1e-12)
    assert a.space["pressure/pa"].lower == pytest.approx(1e3, rel=1e-5)
    a.save(folder / "s.json")
    text = (folder / "s.json").read_text()
    assert "NaN" not in text and "Infinity" not in text
    b = load_spec(folder / "s.json")
    assert b.data == a.data and b.space == a.space
    assert b.problem().fingerprint() == a.problem().fingerprint()


def _mut(path, value):
    def make():
        d = _base()
        node = d
        for k in path[:-1]:
            node = node[k]
        node[path[-1]] = value
        return parse_spec(d, ".")
    return make


SPEC_INVALID = [
    ("spec not an object", lambda: parse_spec([1, 2], "."), "spec must be an object"),
    ("parameters an object", _mut(["parameters"], {"key": "length/a"}), "spec.parameters"),
    ("objectives a string", _mut(["objectives"], "outline"), "spec.objectives"),
    ("optimizer a list", _mut(["optimizer"], ["lbfgs"]), "spec.optimizer"),
    ("n_segments bool", _mut(["n_segments"], True), "spec.n_segments"),
    ("n_segments string", _mut(["n_segments"], "8"), "spec.n_segments"),
    ("steps float", _mut(["optimizer", "steps"], 10.5), "spec.optimizer.steps"),
    ("steps bool", _mut(["optimizer", "steps"], True), "spec.optimizer.steps"),
    ("learning rate zero", _mut(["optimizer", "learning_rate"], 0.0), "spec.optimizer.learning_rate"),
    ("memory size zero", _mut(["optimizer", "memory_size"], 0), "spec.optimizer.memory_size"),
    ("gtol negative", _mut(["optimizer", "gtol"], -1.0), "spec.optimizer.gtol"),
    ("huge integer where a float goes", _mut(["parameters", 0, "upper"], 10**400), "spec.parameters[0].upper"),
    ("huge exponent in a unit string", _mut(["parameters", 1, "upper"], "1e400 kPa"), "spec.parameters[1].upper"),
    ("unit of another family", _mut(["parameters", 1, "upper"], "3 cm"), "spec.parameters[1].upper"),
    ("unit unknown", _mut(["parameters", 0, "upper"], "3 furlong"), "spec.parameters[0].upper"),
    ("parameter entry not an object", _mut(["parameters", 0], "length/a"), "spec.parameters[0]"),
    ("parameter key number", _mut(["parameters", 0, "key"], 3), "spec.parameters[0].key"),
    ("parameter key empty", _mut(["parameters", 0, "key"], ""), "spec.parameters[0].key"),
    ("parameter frozen null", _mut(["parameters", 0, "frozen"], None), "spec.parameters[0].frozen"),
    ("objective entry not an object", _mut(["objectives", 0], "outline"), "spec.objectives[0]"),
    ("objective weight string", _mut(["objectives", 0, "weight"], "heavy"), "spec.objectives[0].weight"),
    ("objective kind number", _mut(["objectives", 0, "kind"], 1), "spec.objectives[0].kind"),
    ("target points strings", _mut(["objectives", 0, "target", "points"], [["0", "0"], ["1", "1"]]),
     "spec.objectives[0].target.points"),
    ("target points ragged", _mut(["objectives", 0, "target", "points"], [[0, 0], [1]]),
     "spec.objectives[0].target.points"),
    ("scene not a path or object", _mut(["scene"], 3), "spec.scene"),
    ("scene path empty", _mut(["scene"], ""), "spec.scene"),
    ("name empty", _mut(["name"], ""), "spec.name"),
    ("checkpoint a number", _mut(["checkpoint"], 3), "spec.checkpoint"),
    ("checkpoint resume string", _mut(["checkpoint"], {"path": "a.npz", "resume": "yes"}), "spec.checkpoint.resume"),
    ("tube radius string", _mut(["tube"], {"radius": "thin", "thickness": 1e-3, "length": 0.1, "mu": 1e5}),
     "spec.tube.radius"),
]


def _file_faults(tmp_path):
    (tmp_path / "folder.json").mkdir()
    (tmp_path / "bin.json").write_bytes(b"\xff\xfe\x00")
    (tmp_path / "empty.json").write_text("")
    (tmp_path / "cut.json").write_text(json.dumps(_base())[:60])
    (tmp_path / "nan.json").write_text(json.dumps(_base()).replace('"upper": 0.5', '"upper": NaN'))
    (tmp_path / "list.json").write_text("[1, 2]")
    return [("missing", "none.json", "does not exist"), ("folder", "folder.json", "folder"),
            ("not text", "bin.json", "cannot be read"), ("empty", "empty.json", "not valid JSON"),
            ("truncated", "cut.json", "not valid JSON"), ("NaN literal", "nan.json", "NaN"),
            ("not an object", "list.json", "spec must be an object")]


def test_spec_file_faults_are_named_value_errors(tmp_path, monkeypatch):
    faults = _file_faults(tmp_path)
    for name, fname, words in faults:
        with pytest.raises(ValueError) as err:
            load_spec(tmp_path / fname)
        assert words in str(err.value), (name, str(err.value))
    # unreadable (simulated: this suite may run as root, where chmod does not bite)
    real_open = open
    target = tmp_path / "locked.json"
    target.write_text(json.dumps(_base()))

    def denied(p, *a, **k):
        if str(p) == str(target):
            raise PermissionError(13, "Permission denied")
        return real_open(p, *a, **k)

    monkeypatch.setattr("builtins.open", denied)
    with pytest.raises(ValueError, match="cannot be read"):
        load_spec(target)
    monkeypatch.undo()
    blocker = tmp_path / "plain"
    blocker.write_text("x")
    with pytest.raises(ValueError, match="cannot write"):
        parse_spec(_base(), str(tmp_path)).save(blocker / "s.json")


@pytest.mark.parametrize("name,make,field", SPEC_INVALID, ids=[c[0] for c in SPEC_INVALID])
def test_invalid_spec_is_a_named_value_error(name, make, field):
    assert_named_value_error(name, make, field)
