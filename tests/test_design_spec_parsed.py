"""The spec parsed once into objects, and the one strict JSON reader of every input.

* ``load_spec`` returns objects (objectives, evaluator, optimiser and checkpoint settings) from
  which the problem and the report are built: changing the dict that was parsed afterwards
  changes nothing; the inline wing spec is the shipped file's problem.
* Repeated keys in a spec, a scene (planar or 3D) or checkpoint metadata are refused naming
  the key and the object holding it; a folder where a spec names a file is refused naming the
  spec field; on the command line both are exit 2 with one line.
"""

import copy
import json
import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.dirname(__file__))
from test_design_spec import WING, _base  # noqa: E402

from jaxdeploy.apps.cli import main  # noqa: E402
from jaxdeploy.design import spec_model as M  # noqa: E402
from jaxdeploy.design.spec import SPEC_KEYS, load_spec, parse_spec  # noqa: E402
from jaxdeploy.jsonio import loads_strict, read_json  # noqa: E402


# -- parsed once ---------------------------------------------------------------------------
def test_wing_spec_parses_into_objects():
    from jaxdeploy.design.wing import OUTLINE

    spec = load_spec(WING)
    (o,) = spec.objectives
    assert isinstance(o, M.OutlineObjective) and o.elements == OUTLINE and o.name == "outline" and o.weight == 1.0
    assert o.target.shape == (len(OUTLINE) * 9, 2) and o.source["file"].endswith("wing_target.csv")
    assert spec.evaluator == M.EvaluatorSpec(n_segments=8, outline=OUTLINE)
    assert spec.optimizer == M.OptimizerSettings(method="lbfgs", steps=200, target_loss=6.25e-6)
    assert spec.optimizer.stop_options() == {"target_loss": 6.25e-6}
    assert spec.checkpoint is None and spec.name == "wing" and spec.named
    assert spec.scene_path.endswith("wing_scene.json") and len(spec.parameter_keys) == 16
    assert spec.outline is o and spec.outline_term_index() == 0
    assert set(spec.data) <= set(SPEC_KEYS)


def test_every_objective_kind_has_its_class_and_term():
    from jaxdeploy.design import objectives as O

    d = _base()
    d["tube"] = {"radius": 3.7e-3, "thickness": 1e-3, "length": 0.1, "mu": 1e5}
    d["parameters"].append({"key": "shell_ratio/*", "initial": 2.2, "lower": 1.8, "upper": 4.0})
    d["objectives"] += [
        {"kind": "point", "label": "tip", "element": "a", "target": [0.08, -0.05]},
        {"kind": "amplitude", "element": "a", "target": "1 cm", "scale": 0.1},
        {"kind": "range", "family": "length", "lower": 0.05, "upper": 0.2},
        {"kind": "smoothness", "keys": ["length/a", "pressure/pa"]},
        {"kind": "deploy", "margin": 0.05},
        {"kind": "synchrony", "fluctuation": 0.15, "margin": 0.05},
    ]
    spec = parse_spec(d, ".")
    kinds = [type(o) for o in spec.objectives]
    assert kinds == [M.OBJECTIVE_CLASSES[k] for k in ("outline", "point", "amplitude", "range", "smoothness",
                                                      "deploy", "synchrony")]
    terms = [t for _, t in spec.terms().values()]
    assert [type(t) for t in terms] == [O.OutlineTerm, O.PointTargets, O.TargetValue, O.RangePenalty, O.Smoothness,
                                        O.Margin, O.Margin]
    assert spec.objectives[2].target == pytest.approx(0.01)  # "1 cm" in m, parsed once
    assert spec.evaluator.points == (("tip", "a", 1.0),) and spec.evaluator.amplitudes == ("a",)
    assert spec.objectives[1].scale is None and "scale" not in spec.data["objectives"][1]  # left out stays out
    # the problem has the chain (shell ratios) and a point target term of scale 1 (the default)
    prob = spec.problem()
    assert type(prob.evaluator).__name__ == "ChainEvaluator" and terms[1].scale == 1.0


def test_the_problem_never_reads_the_parsed_dict_again():
    d = _base()
    d["optimizer"] = {"method": "lbfgs", "steps": 7}
    spec = parse_spec(d, ".")
    fp, data = spec.problem().fingerprint(), copy.deepcopy(spec.data)
    d["objectives"][0]["target"]["points"][1] = [9.0, 9.0]  # the caller's dict changes afterwards
    d["parameters"][0]["lower"] = 0.3
    d["n_segments"] = 4
    d["optimizer"]["steps"] = 1
    assert spec.problem().fingerprint() == fp and spec.data == data and spec.optimizer.steps == 7


def test_inline_wing_spec_is_the_shipped_file():
    from jaxdeploy.design.wing import WING_TARGET, wing_spec

    a, b = wing_spec(), wing_spec(inline=True)
    assert b.scene_path is None and a.space == b.space and a.evaluator == b.evaluator and a.optimizer == b.optimizer
    np.testing.assert_allclose(b.outline.target, a.outline.target, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(b.outline.target, WING_TARGET)
    assert a.problem().describe()["evaluator"] == b.problem().describe()["evaluator"]


# -- one strict reader ---------------------------------------------------------------------
def test_repeated_keys_are_refused_naming_the_key_and_where():
    with pytest.raises(ValueError, match=r"repeats the key 'weight' in the object at objectives\[0\]"):
        loads_strict('{"objectives": [{"kind": "outline", "weight": 1, "weight": 2}]}', "spec")
    with pytest.raises(ValueError, match="repeats the key 'a' in its top-level object"):
        loads_strict('{"a": 1, "b": {"a": 2}, "a": 3}', "x")
    assert loads_strict('{"a": 1, "b": {"a": 2}}') == {"a": 1, "b": {"a": 2}}  # the same key in two objects is fine
    with pytest.raises(ValueError, match="non-finite literal NaN"):
        loads_strict('{"a": NaN}')


def _write_with_duplicate(path, d, key):
    """``d`` as JSON with ``key`` written twice at the top level (the first value a decoy)."""
    text = json.dumps(d)
    path.write_text('{"%s": null, ' % key + text[1:])


def test_repeated_key_in_a_spec_and_in_its_scene_file(tmp_path):
    d = _base()
    _write_with_duplicate(tmp_path / "spec.json", d, "n_segments")
    with pytest.raises(ValueError, match=r"design spec .*spec\.json' repeats the key 'n_segments'"):
        load_spec(tmp_path / "spec.json")
    scene = d.pop("scene")
    _write_with_duplicate(tmp_path / "scene.json", scene, "supplies")
    d["scene"] = "scene.json"
    (tmp_path / "ok.json").write_text(json.dumps(d))
    with pytest.raises(ValueError, match=r"spec\.scene 'scene\.json' repeats the key 'supplies'"):
        load_spec(tmp_path / "ok.json")


def test_repeated_key_in_planar_and_3d_scene_files(tmp_path):
    from jaxdeploy.rods.planar.scene import Scene
    from test_design_spec import cantilever_scene
    from test_rods_scene3d import _scene

    _write_with_duplicate(tmp_path / "p.json", cantilever_scene(0.1, 5e4, 0.1), "elements")
    with pytest.raises(ValueError, match="repeats the key 'elements'"):
        Scene.load(tmp_path / "p.json")
    s3 = _scene()
    s3.save(tmp_path / "s3.json")
    _write_with_duplicate(tmp_path / "d3.json", read_json(tmp_path / "s3.json"), "joints")
    with pytest.raises(ValueError, match="repeats the key 'joints'"):
        type(s3).load(tmp_path / "d3.json")


def test_folder_where_a_spec_names_a_file_names_the_field(tmp_path):
    d = _base()
    (tmp_path / "x").mkdir()
    d["scene"] = "x/"
    with pytest.raises(ValueError, match=r"^spec\.scene: 'x/' is a directory, expected a JSON file$"):
        parse_spec(d, str(tmp_path))
    d = _base()
    d["objectives"][0]["target"] = {"file": "x"}
    with pytest.raises(ValueError, match=r"^spec\.objectives\[0\]\.target\.file: 'x' is a directory, expected a file"):
        parse_spec(d, str(tmp_path))
    with pytest.raises(ValueError, match="is a folder"):
        load_spec(tmp_path / "x")
    (tmp_path / "c.npz").mkdir()
    d = _base()
    d["checkpoint"] = "c.npz"
    with pytest.raises(ValueError, match=r"^spec\.checkpoint\.path: 'c\.npz' is a directory, expected a \.npz file$"):
        parse_spec(d, str(tmp_path))


def test_repeated_key_in_checkpoint_metadata_is_refused(tmp_path):
    from jaxdeploy.design.optimize import load_checkpoint

    spec = parse_spec(_base(), ".")
    path = tmp_path / "c.npz"
    np.savez(path, meta=np.asarray('{"format": "jaxdeploy.design.checkpoint/2", "format": "x"}'))
    with pytest.raises(ValueError, match="metadata repeats the key 'format'"):
        load_checkpoint(path, spec.problem(), None)


def test_cli_refuses_a_repeated_key_and_a_folder_with_one_line(tmp_path, capsys):
    _write_with_duplicate(tmp_path / "spec.json", _base(), "objectives")
    assert main(["design", str(tmp_path / "spec.json"), "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert "repeats the key 'objectives'" in err and len(err.splitlines()) == 1
    d = _base()
    (tmp_path / "x").mkdir()
    d["scene"] = "x/"
    (tmp_path / "folder.json").write_text(json.dumps(d))
    assert main(["design", str(tmp_path / "folder.json"), "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert "spec.scene: 'x/' is a directory, expected a JSON file" in err and len(err.splitlines()) == 1
