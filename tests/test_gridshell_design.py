"""Gridshell design specs through ``jaxdeploy design`` (``jaxdeploy.design.gridshell_design``,
``jaxdeploy.design.gridshell_eval``): bad input is refused naming the field (fast, no solve); the
surface objective's implicit gradient matches central differences (float64) and a short L-BFGS
design lowers the RMS distance to the target and reports it (one small net, slow)."""

import json
import os

import jax
import numpy as np
import pytest

jax.config.update("jax_enable_x64", True)

from jaxdeploy.design.spec import parse_spec  # noqa: E402

HERE = os.path.join(os.path.dirname(__file__), "..", "design_examples")


def _doc(cells=3, **edit):
    with open(os.path.join(HERE, "gridshell_hemisphere.json")) as fh:
        d = json.load(fh)
    d.pop("checkpoint", None)
    d["net"] = {"cells": cells}
    d.update(edit)
    return d


def test_shipped_spec_parses_into_a_design_spec():
    spec = parse_spec(_doc(), HERE)
    assert spec.kind == "gridshell" and spec.scene.net.n_rods > 0
    n_el = len(spec.scene.shell.element_lengths)
    assert len(spec.space.family("length")) == n_el
    assert spec.space.family("pressure") == ("pressure/s0", "pressure/s1")
    assert [o.kind for o in spec.objectives] == ["surface", "deploy", "synchrony"]
    # the normalised JSON parses back to the same problem
    again = parse_spec(spec.to_dict(os.path.join(HERE, "x.json")), HERE)
    assert again.problem().fingerprint() == spec.problem().fingerprint()


@pytest.mark.slow
@pytest.mark.parametrize("name", ["gridshell_hemisphere.json", "gridshell_paraboloid.json"])
def test_shipped_design_specs_start_deployed_with_their_margin(name):
    """The shipped design specs start where every shell deploys with the deploy objective's margin
    (supply >= (1 + margin) P_p(R_s/R)): a start below it spends the first L-BFGS steps on the
    margin and throws the lengths off the surface (benchmarks/RESULTS_gridshell.md)."""
    import jax.numpy as jnp

    from jaxdeploy.physics.bulging import bulge
    from jaxdeploy.physics.tube import pressure_scale

    with open(os.path.join(HERE, name)) as fh:
        d = json.load(fh)
    d.pop("checkpoint", None)
    d["net"] = {"cells": 3}
    spec = parse_spec(d, HERE)
    margin = next(o.margin for o in spec.objectives if o.kind == "deploy")
    v = spec.space.initial_values()
    tube = spec.evaluator.core_tube()
    keys = spec.space.family("shell_ratio")
    res = bulge(tube, jnp.asarray([v[k] for k in keys]), shell_model=spec.evaluator.shell_model or "sliding")
    p_prop = np.asarray(res.p_prop * pressure_scale(tube))
    ev = spec.problem().evaluator
    assert ev.shell_keys == keys
    supply = [v[f"pressure/{ev.supplies[i]}"] for i in ev.shell_supply]
    assert np.all(np.isfinite(p_prop)) and np.all(np.asarray(supply) / p_prop >= 1.0 + margin), (supply, p_prop)


@pytest.mark.slow
def test_mesh_example_reads_as_a_length_correction():
    with open(os.path.join(HERE, "gridshell_mesh.json")) as fh:
        spec = parse_spec(json.load(fh), HERE)
    assert [o.kind for o in spec.objectives] == ["surface"] and spec.optimizer.steps == 10
    assert set(spec.space.family("length")) == {f"length/e{k}" for k in range(len(spec.scene.shell.element_lengths))}


@pytest.mark.parametrize("edit, field", [
    ({"parameters": [{"key": "length/rod999"}]}, r"spec\.parameters\[0\]\.key"),
    ({"parameters": [{"key": "colour/e1"}]}, r"spec\.parameters\[0\]\.key"),
    ({"parameters": [{"key": "length/*"}, {"key": "length/rod0"}]}, "length/rod0"),
    ({"parameters": [{"key": "shell_ratio/family0", "initial": 0.9}]}, "shell_ratio/family0"),
    ({"parameters": [{"key": "shell_ratio/family0", "initial": 1.0}]}, "initial must be > 1"),
    ({"parameters": [{"key": "pressure/s0", "initial": -5.0}]}, "pressure/s0"),
    ({"pressure": {"s0": 0.0, "s1": 5e4}}, r"spec\.pressure\.s0"),
    ({"pressure": -1.0}, r"spec\.pressure"),
    ({"supplies": "family", "parameters": [{"key": "shell_ratio/e0", "initial": 1.8}], "tube": None},
     r"spec\.tube"),
    ({"supplies": {"a": [0, 1]}}, "supplies"),
    ({"objectives": [{"kind": "outline"}]}, r"spec\.objectives\[0\]\.kind"),
    ({"objectives": [{"kind": "surface", "scale": 0}]}, r"spec\.objectives\[0\]\.scale"),
    ({"parameters": [{"key": "length/*"}], "objectives": [{"kind": "deploy"}]}, r"spec\.objectives\[0\]\.kind"),
    ({"correction": {"iterations": 3}}, r"spec\.correction"),
])
def test_bad_input_names_the_field(edit, field):
    d = _doc(**{"objectives": [{"kind": "surface"}], **edit})
    if d.get("tube", 0) is None:
        d.pop("tube")
    with pytest.raises(ValueError, match=field):
        parse_spec(d, HERE)


@pytest.fixture(scope="module")
def tiny():
    """A small net (3 cells, 2 segments per element): lengths and pressures, surface, apex and
    footprint objectives."""
    d = _doc(cells=3, parameters=[{"key": "length/*"}, {"key": "pressure/*"}],
             objectives=[{"kind": "surface"}, {"kind": "apex", "weight": 0.1}, {"kind": "footprint", "weight": 0.01}],
             optimizer={"steps": 6})
    d.pop("tube")
    return parse_spec(d, HERE)


@pytest.mark.slow
def test_surface_gradient_matches_central_differences(tiny):
    import equinox as eqx

    prob = tiny.problem()
    u = prob.space.initial()
    carry = prob.init_carry()
    loss = eqx.filter_jit(lambda u: prob.loss(u, carry)[0])
    g = eqx.filter_jit(jax.grad(lambda u: prob.loss(u, carry)[0]))(u)
    rng = np.random.default_rng(0)
    keys = list(u)
    for _ in range(2):
        v = {k: float(x) for k, x in zip(keys, rng.standard_normal(len(keys)))}
        h = 1e-6  # each side a cold solve from the net, converged to 1e-10
        up = {k: u[k] + h * v[k] for k in keys}
        um = {k: u[k] - h * v[k] for k in keys}
        fd = (float(loss(up)) - float(loss(um))) / (2 * h)
        an = sum(float(g[k]) * v[k] for k in keys)
        assert abs(an - fd) <= 1e-4 * abs(fd) + 1e-12, (an, fd)


@pytest.mark.slow
def test_short_design_lowers_the_surface_distance_and_reports_it(tiny):
    from jaxdeploy.design.spec_run import run_spec

    res = run_spec(tiny)
    rep = res.report
    s = rep["surface"]
    assert set(s) >= {"rms_before", "rms_after", "max_before", "max_after"}
    assert res.status != "failed" and s["rms_after"] < 0.9 * s["rms_before"]
    assert s["max_before"] >= s["rms_before"] > 0
    assert rep["solves_per_iteration"] is not None and rep["solves_per_iteration"] >= 1
    assert set(rep["apex_height"]) == {"before", "after"} and rep["net"]["n_rods"] == tiny.scene.net.n_rods
