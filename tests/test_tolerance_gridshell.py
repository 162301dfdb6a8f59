"""Tolerance analysis of a gridshell design spec (``"kind": "gridshell"``): the sections are
checked naming the field (fast, no solve); on a small net (N = 4) the first-order shares sum to
one, the Jacobian matches central differences, and first order agrees with a Monte Carlo at
small scatter on the apex height and the surface RMS (slow: the 3D equilibrium compiles)."""

import dataclasses
import json
import os

import equinox as eqx
import jax
import numpy as np
import pytest

jax.config.update("jax_enable_x64", True)

from jaxdeploy.design.spec import parse_spec  # noqa: E402
from jaxdeploy.design.tolerance import (build_model, check_sections, first_order, monte_carlo,  # noqa: E402
                                        nominal_values, statistics)

HERE = os.path.join(os.path.dirname(__file__), "..", "design_examples")
TOLS = [{"key": "length/*", "sigma": "0.02 mm"}, {"key": "pressure/*", "relative": 0.05},
        {"key": "shell_ratio/*", "sigma": 0.005},
        {"key": "material/mu", "relative": 0.03, "distribution": "lognormal"}]
OUTS = [{"kind": "apex"}, {"kind": "surface_rms"}, {"kind": "deploy"}, {"kind": "synchrony", "element": "family1"}]


def _doc(cells=4, tolerances=TOLS, outputs=OUTS, **edit):
    with open(os.path.join(HERE, "gridshell_hemisphere.json")) as fh:
        d = json.load(fh)
    d.pop("checkpoint", None)
    d["net"] = {"cells": cells}
    d["pressure"] = {"s0": 5e4, "s1": 6e4}  # two stiffnesses: the pressures move the shape too
    d.update(tolerances=tolerances, outputs=outputs, **edit)
    return d


@pytest.fixture(scope="module")
def small():
    return parse_spec(_doc(cells=3), HERE)


@pytest.mark.parametrize("tolerances,outputs,field", [
    ([], OUTS, r"spec\.tolerances must be a non-empty list"),
    ([{"key": "stiffness/*", "relative": 0.1}], OUTS,
     r"spec\.tolerances\[0\]\.key must read .*\['length', 'pressure', 'shell_ratio', 'material'\] \(a gridshell"),
    ([{"key": "length/rod99", "sigma": 1e-3}], OUTS, r"spec\.tolerances\[0\]\.key 'length/rod99' matches nothing"),
    ([{"key": "pressure/s9", "sigma": 1e3}], OUTS, r"spec\.tolerances\[0\]\.key 'pressure/s9' .* supplies are \['s0', 's1'\]"),
    ([{"key": "length/*", "sigma": -1e-3}], OUTS, r"spec\.tolerances\[0\]\.sigma must be >= 0"),
    ([{"key": "length/*", "sigm": 1e-3}], OUTS, r"spec\.tolerances\[0\]"),
    (TOLS, [{"kind": "point", "element": "e0"}], r"spec\.outputs\[0\] .*\['apex', 'surface_rms', 'deploy', 'synchrony'\]"),
    (TOLS, [{"kind": "deploy", "element": "rod77"}], r"spec\.outputs\[0\]\.element names element 'rod77'"),
])
def test_bad_sections_name_the_field(small, tolerances, outputs, field):
    spec = dataclasses.replace(small, tolerances=tolerances, outputs=outputs)
    with pytest.raises(ValueError, match=field):
        check_sections(spec)


def test_globs_expand_over_elements_then_rods_and_nominals_are_the_designs(small):
    spec = small
    full = nominal_values(spec, spec.space.initial_values())
    L = np.asarray(spec.scene.shell.element_lengths)
    assert full["length/e0"] == pytest.approx(L[0], rel=1e-12) and full["pressure/s1"] == 6e4
    assert full["length/family0"] + full["length/family1"] == pytest.approx(L.sum(), rel=1e-12)
    from jaxdeploy.design.gridshell_design import element_tiers
    from jaxdeploy.design.tolerance_spec import parse_tolerances

    tols, _ = parse_tolerances([{"key": "length/rod*", "sigma": 1e-3}], full, spec.scene, mu=1.0)
    assert [t.key for t in tols] == [f"length/{r}" for r in element_tiers(spec.scene)[1]]
    assert tols[0].nominal == pytest.approx(full["length/rod0"], rel=1e-12)
    # a planar spec refuses the gridshell's surface output by name
    from jaxdeploy.design.tolerance_spec import parse_outputs

    class _Planar:
        element_names = ("a",)
    with pytest.raises(ValueError, match=r"spec\.outputs\[0\] .*\(a planar spec\), got 'surface_rms'"):
        parse_outputs([{"kind": "surface_rms"}], _Planar(), has_shells=False, has_outline_target=False)


@pytest.fixture(scope="module")
def model():
    return build_model(parse_spec(_doc(), HERE))


@pytest.mark.slow
def test_first_order_shares_and_jacobian_against_central_differences(model):
    fo = first_order(model)
    assert model.output_names == ("apex", "surface_rms", "deploy", "synchrony/family1")
    np.testing.assert_allclose(fo.shares.sum(axis=1), 1.0, atol=1e-12)
    assert np.all(np.isfinite(fo.jacobian)) and fo.std[0] > 0 and fo.std[1] > 0
    # the deploy ratio P / P_p: d/dP_supply = 1 / P_p exactly (of the critical shell), the
    # modulus moves P_p = p_p mu H / R (d ln ratio / d ln mu = -1), lengths do not move it
    keys = list(model.keys)
    i_mu = keys.index("material/mu")
    assert fo.jacobian[2, i_mu] * float(model.x0[i_mu]) == pytest.approx(-fo.nominal[2], rel=1e-8)
    assert np.all(fo.jacobian[2, [i for i, k in enumerate(keys) if k.startswith("length/")]] == 0)
    # the apex against central differences in a length and a pressure
    f = eqx.filter_jit(lambda m, x: m.outputs_of(x))
    for k, h in (("length/e0", 1e-6), ("pressure/s0", 10.0)):
        j = keys.index(k)
        dx = np.zeros(len(keys))
        dx[j] = h
        fd = (np.asarray(f(model, model.x0 + dx)) - np.asarray(f(model, model.x0 - dx))) / (2 * h)
        np.testing.assert_allclose(fo.jacobian[:2, j], fd[:2], rtol=1e-4, atol=1e-9)


@pytest.mark.slow
def test_monte_carlo_agrees_with_first_order_at_small_scatter(model):
    fo = first_order(model)
    mc = monte_carlo(model, range(96), seed=1, batch_size=16)
    assert mc.ok.all() and mc.nodes.shape[1:] == fo.nodes.shape
    st = statistics(mc.y, mc.ok)
    for i in range(len(model.output_names)):
        assert abs(st["mean"][i] - fo.nominal[i]) < 3 * st["stderr"][i], model.output_names[i]
        assert abs(st["std"][i] - fo.std[i]) < 3 * st["stderr_std"][i], model.output_names[i]
