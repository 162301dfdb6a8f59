"""Design spec files: round trip, every bad-spec case, the CLI path, honest outcomes, and a design
whose target came from an independent (SciPy) solver of the same physics."""

import copy
import json
import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.dirname(__file__))
from _design_reference import cantilever_outline, cantilever_scene  # noqa: E402

from jaxdeploy.apps.cli import main  # noqa: E402
from jaxdeploy.design import objectives as O  # noqa: E402
from jaxdeploy.design.spec import load_spec, parse_spec  # noqa: E402
from jaxdeploy.design.spec_run import run_spec  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
WING = os.path.join(ROOT, "design_examples", "wing.json")
TRUE = {"L": 0.1, "P": 5e4, "F": 0.12}


def _true_target():
    return cantilever_outline(TRUE["L"], 1e-4 + 1e-8 * TRUE["P"], TRUE["F"])


def _spec(target, **extra):
    d = {"name": "cantilever", "scene": cantilever_scene(0.12, 8e4, TRUE["F"]), "n_segments": 16,
         "parameters": [{"key": "length/a", "lower": 0.02, "upper": 0.5},
                        {"key": "pressure/pa", "lower": "1 kPa", "upper": "1 MPa"}],
         "objectives": [{"kind": "outline", "target": target}],
         "optimizer": {"method": "lbfgs", "steps": 100}}
    d.update(extra)
    return d


@pytest.fixture(scope="module")
def target_csv(tmp_path_factory):
    folder = tmp_path_factory.mktemp("spec")
    path = folder / "target.csv"
    np.savetxt(path, _true_target(), delimiter=",", header="x,y", comments="", fmt="%.17g")
    return path


@pytest.fixture(scope="module")
def recovered(target_csv):
    spec_path = target_csv.parent / "cantilever.json"
    spec_path.write_text(json.dumps(_spec({"file": "target.csv"})))
    spec = load_spec(spec_path)
    return spec, run_spec(spec, progress=False)


# -- round trip ----------------------------------------------------------------------------
def _same_problem(a, b):
    pa, pb = a.problem(), b.problem()
    assert pa.fingerprint() == pb.fingerprint()
    assert a.space == b.space
    assert pa.objective.names == pb.objective.names and pa.objective.weights == pb.objective.weights


def test_wing_spec_round_trips(tmp_path):
    a = load_spec(WING)
    out = tmp_path / "sub" / "copy.json"
    a.save(out)
    b = load_spec(out)
    _same_problem(a, b)
    assert b.data == a.data  # normalised form is a fixed point (absolute paths once loaded)
    saved = json.loads(out.read_text())
    assert not os.path.isabs(saved["scene"]) and saved["parameters"][0]["key"] == "length/s1"  # globs expanded


def test_inline_spec_with_every_kind_round_trips(tmp_path):
    d = _spec({"points": [[0, 0], [0.05, -0.01], [0.09, -0.04]], "scale": 1.0, "offset": [0.0, 0.0]},
              tube={"radius": 3.7e-3, "thickness": 1e-3, "length": 0.1, "mu": 1e5},
              checkpoint={"path": "run.npz", "every": 5})
    d["parameters"].append({"key": "shell_ratio/*", "initial": 2.2, "lower": 1.8, "upper": 4.0})
    d["objectives"] += [
        {"kind": "point", "label": "tip", "element": "a", "fraction": 1.0, "target": [0.08, -0.05], "scale": 0.1},
        {"kind": "amplitude", "element": "a", "target": "1 cm", "scale": 0.1},
        {"kind": "range", "family": "length", "lower": 0.05, "upper": 0.2, "scale": 0.1},
        {"kind": "deploy", "weight": 10.0, "margin": 0.05},
        {"kind": "synchrony", "fluctuation": 0.15, "margin": 0.05},
    ]
    a = parse_spec(d, str(tmp_path))
    a.save(tmp_path / "s.json")
    b = load_spec(tmp_path / "s.json")
    _same_problem(a, b)
    assert b.data == a.data
    assert a.data["objectives"][2]["target"] == pytest.approx(0.01)  # "1 cm" in m
    assert a.space["pressure/pa"].lower == 1e3


# -- every bad spec names its field ----------------------------------------------------------
def _base():
    return _spec({"points": [[0, 0], [0.05, -0.01], [0.09, -0.04]]})


def _set(path, value):
    def f(d):
        node = d
        for k in path[:-1]:
            node = node[k]
        if value is KeyError:
            del node[path[-1]]
        else:
            node[path[-1]] = value
    return f


BAD = [
    (_set(["colour"], "red"), "spec has unknown fields ['colour']"),
    (_set(["scene"], KeyError), "spec is missing fields ['scene']"),
    (_set(["format"], "v2"), "spec.format"),
    (_set(["name"], "a/b"), "spec.name"),
    (_set(["scene"], "nowhere.json"), "spec.scene names the file 'nowhere.json'"),
    (_set(["n_segments"], 1), "spec.n_segments"),
    (_set(["n_segments"], 8.5), "spec.n_segments must be an integer"),
    (_set(["parameters"], []), "spec.parameters must be a non-empty list"),
    (_set(["parameters", 0, "upper_bound"], 1.0), "spec.parameters[0] has unknown fields ['upper_bound']"),
    (_set(["parameters", 0, "key"], "width/a"), "spec.parameters[0].key"),
    (_set(["parameters", 0, "key"], "length/zz*"), "spec.parameters[0].key 'length/zz*' matches no element"),
    (_set(["parameters", 1, "key"], "pressure/nope"), "spec.parameters[1].key 'pressure/nope' matches no supply"),
    (_set(["parameters", 0, "lower"], -1.0), "'length/a' lower must be >= 0.0"),
    (_set(["parameters", 0, "lower"], 0.6), "parameter 'length/a' bounds must have lower <= upper"),
    (_set(["parameters", 0, "initial"], 0.7), "parameter 'length/a' value must lie strictly inside"),
    (_set(["parameters", 1, "initial"], "3 cm"), "spec.parameters[1].initial must be a number (SI) or a string"),
    (_set(["parameters", 1, "lower"], "-"), "spec.parameters[1].lower"),
    (_set(["parameters", 0, "frozen"], "yes"), "spec.parameters[0].frozen must be true or false"),
    (lambda d: d["parameters"].append({"key": "shell_ratio/a", "lower": 1.5}),
     "spec.parameters 'shell_ratio/a' initial is required"),
    (lambda d: d["parameters"].append({"key": "shell_ratio/a", "initial": 2.0, "lower": 0.5}),
     "spec.parameters 'shell_ratio/a' lower must be >= 1.0"),
    (_set(["objectives"], []), "spec.objectives must be a non-empty list"),
    (_set(["objectives", 0, "kind"], "beauty"), "spec.objectives[0].kind must be one of"),
    (_set(["objectives", 0, "weight"], -1.0), "spec.objectives[0].weight must lie in [0.0"),
    (_set(["objectives", 0, "elements"], ["a", "q"]), "spec.objectives[0].elements[1] names element 'q'"),
    (_set(["objectives", 0, "mode"], "fuzzy"), "spec.objectives[0].mode"),
    (_set(["objectives", 0, "target"], {"file": "none.csv"}), "spec.objectives[0].target.file names the file"),
    (_set(["objectives", 0, "target"], {"points": [[0, 0]]}), "spec.objectives[0].target.points must hold at least 2"),
    (_set(["objectives", 0, "target"], {"points": [[0, 0], [1, 1]], "id": "x"}), "spec.objectives[0].target.id"),
    (_set(["objectives", 0, "target", "offset"], [0.0]), "spec.objectives[0].target.offset"),
    (_set(["objectives", 0, "target", "scale"], 0.0), "spec.objectives[0].target.scale"),
    (_set(["objectives", 0, "target", "pts"], 1), "spec.objectives[0].target has unknown fields ['pts']"),
    (lambda d: d["objectives"].append({"kind": "point", "element": "q", "target": [0, 0]}),
     "spec.objectives[1].element names element 'q'"),
    (lambda d: d["objectives"].append({"kind": "point", "element": "a", "target": [0, 0], "fraction": 2}),
     "spec.objectives[1].fraction must lie in [0.0, 1.0]"),
    (lambda d: d["objectives"].append({"kind": "smoothness", "keys": ["length/a", "length/b"]}),
     "spec.objectives[1].keys[1] names parameter 'length/b'"),
    (lambda d: d["objectives"].append({"kind": "range", "family": "length", "lower": 1, "upper": 0}),
     "spec.objectives[1] must have lower <= upper"),
    (lambda d: d["objectives"].append({"kind": "deploy", "margin": 0.1}), "spec.objectives[1].kind 'deploy' needs shell_ratio"),
    (lambda d: d["objectives"].append(copy.deepcopy(d["objectives"][0])), "at most one 'outline' objective"),
    (lambda d: d["objectives"].append({"kind": "point", "element": "a"}), "spec.objectives[1] is missing fields ['target']"),
    (lambda d: d["parameters"].append({"key": "shell_ratio/a", "initial": 2.0}), "spec.tube is required"),
    (_set(["tube"], {"radius": 1e-3, "thickness": 1e-3, "length": 0.1, "mu": 1e5}), "spec.tube.thickness"),
    (_set(["tube"], {"radius": 1e-3}), "spec.tube is missing fields"),
    (_set(["optimizer", "method"], "sgd"), "spec.optimizer.method must be one of"),
    (_set(["optimizer", "steps"], -3), "spec.optimizer.steps"),
    (_set(["optimizer", "tolerance"], 1e-3), "spec.optimizer has unknown fields ['tolerance']"),
    (_set(["checkpoint"], "run.pickle"), "spec.checkpoint.path must end in '.npz'"),
    (_set(["scene", "elements", 0, "length"], -0.1), "spec.scene: element 'a' length must be > 0"),
    (_set(["scene", "supports"], []), "spec.scene: "),
    (lambda d: d["objectives"].extend([{"kind": "point", "label": "tip", "element": "a", "target": [0, 0]}] * 2),
     "spec.objectives[2].label 'tip' is already used"),
    (_set(["checkpoint"], {"path": "a.npz", "every": 0}), "spec.checkpoint.every"),
]


@pytest.mark.parametrize("mutate,field", BAD, ids=[f"bad{i:02d}" for i in range(len(BAD))])
def test_bad_spec_raises_naming_the_field(mutate, field, tmp_path):
    d = _base()
    mutate(d)
    with pytest.raises(ValueError) as err:
        parse_spec(d, str(tmp_path))
    assert field in str(err.value)


def test_bad_spec_count():
    assert len(BAD) >= 40


@pytest.mark.parametrize("literal", ["NaN", "Infinity", "-Infinity"])
def test_non_finite_literals_are_refused(literal, tmp_path):
    text = json.dumps(_base()).replace('"upper": 0.5', f'"upper": {literal}')
    assert literal in text
    p = tmp_path / "s.json"
    p.write_text(text)
    with pytest.raises(ValueError, match=f"non-finite literal {literal}"):
        load_spec(p)


def test_non_finite_literal_in_a_scene_file_is_refused(tmp_path):
    from jaxdeploy.rods.planar.scene import Scene

    text = json.dumps(Scene.from_dict(cantilever_scene()).to_dict()).replace("0.0001", "NaN", 1)
    (tmp_path / "scene.json").write_text(text)
    d = _base()
    d["scene"] = "scene.json"
    with pytest.raises(ValueError, match="spec.scene 'scene.json' is not valid JSON: non-finite literal NaN"):
        parse_spec(d, str(tmp_path))


def test_cli_bad_spec_exits_2_with_one_line(tmp_path, capsys):
    d = _base()
    d["parameters"][0]["key"] = "length/nothing"
    p = tmp_path / "bad.json"
    p.write_text(json.dumps(d))
    assert main(["design", str(p), "--json", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "spec.parameters[0].key" in err and "Traceback" not in err
    assert main(["design", str(tmp_path / "missing.json")]) == 2


# -- honest outcomes -------------------------------------------------------------------------
def test_outline_distance_is_nonnegative_and_zero_only_on_target():
    rng = np.random.default_rng(0)
    t = _true_target()
    assert 0.0 <= float(O.arclength_distance(t, t)) < 1e-30  # round-off of exact zeros
    # the old soft minimum read below zero at a perfect match (the bias the issue saw)
    assert float(O.curve_distance(t, t, 1e-3 * 0.1)) < 0.0
    for _ in range(20):
        pert = t + rng.normal(scale=1e-4, size=t.shape)
        assert float(O.arclength_distance(pert, t)) > 0.0
    line = O.resample_polyline(np.array([[0.0, 0.0], [0.1, 0.0]]), 7)
    shifted = O.resample_polyline(np.array([[0.0, 1e-3], [0.1, 1e-3]]), 31)  # 1 mm off, another sampling
    assert float(O.arclength_distance(shifted, line)) == pytest.approx(1e-6, rel=1e-12)


@pytest.mark.slow
def test_independent_target_recovers_parameters_and_run_ends_converged(recovered):
    """Target: a SciPy shooting solve of the cantilever (not jaxdeploy). 16 segments: the
    discretisation bias is 2e-5 in L and 4e-3 in P (32 segments: 6e-5, 1e-3)."""
    spec, res = recovered
    assert res.status in ("ftol", "gtol", "target_loss"), res.status
    assert res.final["converged"] and res.final["loss"] >= 0.0
    assert abs(res.values["length/a"] / TRUE["L"] - 1) < 2e-4
    assert abs(res.values["pressure/pa"] / TRUE["P"] - 1) < 1e-2
    assert res.report["rms_over_span"] < 1e-3
    assert res.report["start_rms_over_span"] > 10 * res.report["rms_over_span"]


@pytest.mark.slow
def test_cli_runs_a_spec_and_prints_one_json(recovered, tmp_path, capsys):
    spec, res = recovered
    path = tmp_path / "c.json"
    spec.save(path)
    assert main(["design", str(path), "--json", "--out", str(tmp_path / "out"), "--no-progress"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert set(rep["parameters"]) == {"length/a", "pressure/pa"}
    assert rep["parameters"]["length/a"] == pytest.approx(res.values["length/a"], rel=1e-9)
    assert rep["status"] == res.status and rep["iterations"] == res.iterations
    assert rep["rms_over_span"] == pytest.approx(res.report["rms_over_span"], rel=1e-6)
    assert os.path.getsize(rep["files"]["figure"]) > 5_000
    saved = json.load(open(rep["files"]["json"]))
    assert saved["report"]["parameters"] == rep["parameters"]


def test_wing_spec_is_the_wing_example_as_a_template():
    """``jaxdeploy design wing`` reads design_examples/wing.json: its start, bounds and target
    are those of the Python example (jaxdeploy.apps.examples.wing)."""
    from jaxdeploy.apps.examples import design as X
    from jaxdeploy.apps.examples import wing as W

    assert os.path.samefile(X.WING_SPEC, WING)
    spec = load_spec(WING)
    api = W.wing_problem()
    assert spec.space.keys == api.space.keys
    for p, q in zip(spec.space.params, api.space.params):
        assert (p.value, p.lower, p.upper, p.frozen) == pytest.approx((q.value, q.lower, q.upper, q.frozen), rel=1e-15)
    np.testing.assert_allclose(spec.targets[0], W.WING_TARGET, rtol=0, atol=1e-12)
    assert spec.data["objectives"][0]["elements"] == list(W.OUTLINE)


@pytest.mark.slow
def test_cli_starts_and_spec_checkpoint_resume(recovered, tmp_path, capsys):
    spec, res = recovered
    d = spec.to_dict()
    d["checkpoint"] = {"path": str(tmp_path / "run.npz"), "every": 2}
    d["optimizer"]["steps"] = 4
    first = run_spec(parse_spec(d, str(tmp_path)), progress=False)
    assert first.iterations == 4 and os.path.exists(tmp_path / "run.npz")
    d["optimizer"]["steps"] = 100
    resumed = run_spec(parse_spec(d, str(tmp_path)), progress=False)  # continues from iteration 4
    assert resumed.values["length/a"] == pytest.approx(res.values["length/a"], rel=1e-9)
    assert resumed.history["iteration"][:5] == [0, 1, 2, 3, 4]
    path = tmp_path / "s.json"
    spec.save(path)
    assert main(["design", str(path), "--json", "--starts", "3", "--out", str(tmp_path / "o"), "--no-progress"]) == 0
    rep = json.loads(capsys.readouterr().out)
    runs = rep["starts"]["runs"]
    assert rep["starts"]["k"] == 3 and len(runs) == 3
    assert rep["loss"] == min(r["loss"] for r in runs if r["loss"] is not None)
    assert main(["design", str(path), "--starts", "0"]) == 2
    assert main(["design", str(path), "--screen"]) == 2
    assert main(["design", str(path), "--json", "--starts", "3", "--screen", "--out", str(tmp_path / "o2"),
                 "--no-progress"]) == 0
    rep2 = json.loads(capsys.readouterr().out)
    assert rep2["starts"]["screened"] and all("screened_loss" in r for r in rep2["starts"]["runs"])
    d = spec.to_dict()
    d["optimizer"] = {"method": "adam", "learning_rate": 0.02, "steps": 5}
    adam = run_spec(parse_spec(d, str(tmp_path)), progress=False)
    assert adam.optimizer["method"] == "adam" and adam.iterations == 5 and adam.status == "max_steps"
    assert adam.final["loss"] < adam.history["loss"][0]
