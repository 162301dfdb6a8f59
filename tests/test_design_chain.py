"""One chain: shell ratio -> propagation pressure P_p -> supply pressure >= (1 + margin) P_p ->
stiffness B(P) -> shape, co-optimised in one problem with one gradient."""

import os
import sys

import jax.numpy as jnp
import numpy as np
import pytest

sys.path.insert(0, os.path.dirname(__file__))
from _design_reference import cantilever_scene  # noqa: E402

from jaxdeploy.design.optimize import _value_and_grad, optimize  # noqa: E402
from jaxdeploy.design.spec import parse_spec  # noqa: E402
from jaxdeploy.design.spec_run import run_spec  # noqa: E402
from jaxdeploy.physics.bulging import bulge  # noqa: E402
from jaxdeploy.physics.tube import pressure_scale  # noqa: E402

# A soft core: P_p(2.4) ~ 15 kPa, so the design's supply cannot sit at the 10 kPa that the
# target outline was drawn with (B = 1e-4 + 1e-8 P, tip load 0.04 N) and still deploy.
TUBE = {"radius": 3.7e-3, "thickness": 1.0e-3, "length": 0.1, "mu": 8.0e4}
MARGIN, F, SYNC = 0.05, 0.15, 0.05


def _target():
    from jaxdeploy.design.spec import parse_spec as ps

    s = ps({"scene": cantilever_scene(0.1, 1e4, 0.04), "n_segments": 8,
            "parameters": [{"key": "length/a"}], "objectives": [{"kind": "outline", "target": {"points": [[0, 0], [1, 0]]}}]})
    r = optimize(s.problem(), steps=0, progress=False, keep_outputs=True)
    return np.asarray(r.start_outputs["outline"])


def _spec(start_p=3e4, start_r=3.0):
    return parse_spec({
        "scene": cantilever_scene(0.11, start_p, 0.04), "n_segments": 8, "tube": TUBE,
        "parameters": [{"key": "length/a", "lower": 0.02, "upper": 0.5},
                       {"key": "pressure/pa", "lower": 1e3, "upper": 1e6},
                       {"key": "shell_ratio/a", "initial": start_r, "lower": 1.8, "upper": 4.0}],
        "objectives": [{"kind": "outline", "target": {"points": _target().tolist()}},
                       {"kind": "deploy", "weight": 100.0, "margin": MARGIN},
                       {"kind": "synchrony", "weight": 1.0, "fluctuation": F, "margin": SYNC}],
        "optimizer": {"steps": 150}}, ".")


pytestmark = pytest.mark.slow  # one compilation of rods + bulging: ~50 s on a shared 2-core machine


@pytest.fixture(scope="module")
def chain_run():
    spec = _spec()
    return spec, run_spec(spec, progress=False)


def test_chain_outputs_are_the_bulging_layer_in_pascal():
    spec = _spec(start_p=1.2e4)
    prob = spec.problem()
    J, g, c, rec, out = _value_and_grad(prob, prob.space.initial(), prob.init_carry(), None)
    tube = prob.evaluator.tube
    ref = bulge(tube, jnp.asarray([3.0]))
    np.testing.assert_allclose(out["p_prop_pa"], ref.p_prop * pressure_scale(tube), rtol=1e-12)
    np.testing.assert_allclose(out["deploy_ratio"], 1.2e4 / (ref.p_prop * pressure_scale(tube)), rtol=1e-12)
    assert float(out["deployed"][0]) == 0.0  # 12 kPa is below P_p(3.0) ~ 13 kPa: not deployed
    assert bool(rec["converged"])


def test_chain_gradient_matches_finite_differences():
    """Both margins violated (P below P_p, drop too large): every term and family in play."""
    spec = _spec(start_p=1.2e4)
    prob = spec.problem()
    u0 = prob.space.initial()
    J, g, carry, rec, out = _value_and_grad(prob, u0, prob.init_carry(), None)
    terms = {k: float(v) for k, v in rec["terms"].items()}
    assert terms["deploy"] > 0 and terms["synchrony"] > 0 and terms["outline"] > 0
    h = 1e-5
    for k in u0:
        up = dict(u0, **{k: u0[k] + h})
        dn = dict(u0, **{k: u0[k] - h})
        fd = (float(_value_and_grad(prob, up, carry, None)[0]) - float(_value_and_grad(prob, dn, carry, None)[0])) / (2 * h)
        assert float(g[k]) == pytest.approx(fd, rel=2e-6, abs=1e-12 * abs(float(J))), k
    assert abs(float(g["shell_ratio/a"])) > 0  # the shell acts on the loss through P_p and the drop


def test_chain_constraint_is_active_and_holds(chain_run):
    spec, res = chain_run
    assert res.status in ("ftol", "gtol"), res.status
    rep, out = res.report, res.outputs
    ratio = rep["deploy_ratio"]["a"]
    # active: the outline wants 10 kPa, the shell's P_p forbids it; the pressure sits on the margin
    assert ratio == pytest.approx(1 + MARGIN, abs=2e-3)
    assert res.values["pressure/pa"] > 1.3e4 and rep["deployed"]["a"]
    assert rep["required_fluctuation"]["a"] <= F - SYNC + 2e-3  # synchrony margin holds (to the penalty's slack)
    assert res.final["terms"]["deploy"] > 0
    # stationary although the penalty is on: the deploy term balances the outline term's pull
    # towards 10 kPa (the gradient of the sum vanishes, not each part)
    assert res.final["grad_norm"] < 1e-6 * max(1.0, res.history["grad_norm"][0])


def test_wing_chain_example_deploys_every_element_with_synchrony(tmp_path):
    """design_examples/wing_chain.json: 8 lengths, 8 pressures, 8 shell ratios of the paper's core."""
    from jaxdeploy.apps.examples.design import EXAMPLES_DIR, run_spec_file

    rep, paths = run_spec_file(os.path.join(EXAMPLES_DIR, "wing_chain.json"), str(tmp_path), progress=False)
    assert rep["status"] == "target_loss" and rep["rms_over_span"] < 1e-2
    assert all(rep["deployed"].values())
    assert min(rep["deploy_ratio"].values()) >= 1 + MARGIN - 2e-3  # the deploy margin binds ...
    assert min(rep["deploy_ratio"].values()) < 1 + MARGIN + 1e-2  # ... on at least one supply
    assert max(rep["required_fluctuation"].values()) <= F - SYNC + 1e-3
    data = __import__("json").load(open(paths["json"]))
    assert {e["name"]: e["length"] for e in data["scene"]["elements"]}["s1"] == pytest.approx(rep["parameters"]["length/s1"])
