"""Tolerance analysis: the spec sections, first-order propagation against the cantilever's closed
form, Monte Carlo against first order, reproducibility, failure accounting, no recompilation."""

import dataclasses
import math
import os

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxdeploy.design.spec import parse_spec
from jaxdeploy.design.tolerance import (FirstOrder, build_model, first_order, monte_carlo, parameter_covariance,
                                        statistics, summary, variance_shares)
from jaxdeploy.design.tolerance_spec import parse_outputs, parse_tolerances
from jaxdeploy.rods.core.stiffness import LinearStiffness
from jaxdeploy.rods.planar.scene import Element, PointLoad, Scene, Supply, Support

L, B0, B1, P, F = 1.0, 1.0, 1e-5, 1e5, 1e-4  # B = 2 N m^2; tip deflection F L^3 / (3 B) ~ 1.7e-5 m: linear
SIG_L, SIG_P, SIG_S, SIG_MU = 1e-3, 1e3, 0.05, 0.03


def cantilever(force=F):
    return Scene(elements=[Element("rod", L, "p", LinearStiffness(B0, B1))], supplies=[Supply("p", P)],
                 supports=[Support("clamp", "clamped", "rod", 0.0, (0.0, 0.0), 0.0)],
                 loads=[PointLoad("tip", "rod", 1.0, (0.0, -force))])


def spec_dict(tolerances=None, outputs=None, force=F, n=16):
    return {"scene": cantilever(force).to_dict(), "n_segments": n,
            "parameters": [{"key": "length/rod", "lower": 0.1, "upper": 2.0}],
            "objectives": [{"kind": "point", "element": "rod", "target": [1.0, 0.0]},  # an outline objective too:
                           {"kind": "outline", "elements": ["rod"], "weight": 0.1,  # the model reads its elements
                            "target": {"points": [[0.0, 0.0], [0.5, 0.0], [1.0, 0.0]]}}],
            "tolerances": tolerances if tolerances is not None else [
                {"key": "length/*", "sigma": "1 mm"}, {"key": "pressure/p", "sigma": "1 kPa"},
                {"key": "stiffness/rod", "relative": SIG_S, "distribution": "lognormal"},
                {"key": "material/mu", "relative": SIG_MU, "distribution": "lognormal"}],
            "outputs": outputs if outputs is not None else [{"kind": "point", "element": "rod", "name": "tip"}]}


@pytest.fixture(scope="module")
def model():
    return build_model(parse_spec(spec_dict()))


@pytest.fixture(scope="module")
def fo(model):
    return first_order(model)


def test_first_order_std_matches_the_cantilever_closed_form(model, fo):
    # delta = F L^3 / (3 s B), B = m b0 + b1 P (a latex m times stiffer: B(P) -> m B(P / m)):
    # d delta/dL = F L^2 / (s B), d delta/dP = -delta b1 / B, d delta/ds = -delta, d delta/dm = -delta b0 / B
    B = B0 + B1 * P
    delta = F * L**3 / (3 * B)
    parts = np.array([F * L**2 / B * SIG_L, delta * B1 / B * SIG_P, delta * SIG_S, delta * B0 / B * SIG_MU])
    assert model.output_names == ("tip.x", "tip.y")
    assert fo.nominal[1] == pytest.approx(-delta, rel=2e-3)
    assert fo.std[1] == pytest.approx(np.sqrt(np.sum(parts**2)), rel=5e-3)
    np.testing.assert_allclose(fo.shares[1], parts**2 / np.sum(parts**2), atol=5e-3)
    np.testing.assert_allclose(fo.shares.sum(axis=1), 1.0, atol=1e-12)
    assert fo.units == ("length/rod", "pressure/p", "stiffness/rod", "material/mu")
    # the discrete tip deflection is proportional to 1 / B too: its modulus part is exact
    assert abs(fo.jacobian[1, 3]) * SIG_MU / abs(fo.nominal[1]) == pytest.approx(B0 / B * SIG_MU, rel=1e-6)


def test_the_design_reports_table_is_the_first_order_std_and_its_largest_shares(model, fo):
    # tolerance_table builds the same model (its compiled functions are reused) at a design's values
    from jaxdeploy.apps.cli.design import _tolerance_lines
    from jaxdeploy.design.tolerance import tolerance_table

    table = tolerance_table(parse_spec(spec_dict()), {"length/rod": L}, top=2)
    assert table["tolerances"] == list(model.keys) and [o["name"] for o in table["outputs"]] == ["tip.x", "tip.y"]
    tip = table["outputs"][1]
    assert tip["nominal"] == pytest.approx(fo.nominal[1], rel=1e-12)
    assert tip["std_linear"] == pytest.approx(fo.std[1], rel=1e-12)
    order = np.argsort(-fo.shares[1])[:2]
    assert [(c["tolerance"], c["share"]) for c in tip["largest"]] == [
        (fo.units[j], pytest.approx(fo.shares[1, j], rel=1e-12)) for j in order]
    assert tip["largest"][0]["share"] >= tip["largest"][1]["share"] > 0
    text = _tolerance_lines(table)
    assert text.count("\n") == 2
    assert f"tip.y: {tip['nominal']:.6g} +- {tip['std_linear']:.3g} ({fo.units[order[0]]} " in text
    assert _tolerance_lines({"error": "no"}) == "tolerance table: not computed: no"
    with pytest.raises(ValueError, match="top must be an integer >= 1"):
        tolerance_table(parse_spec(spec_dict()), top=0)


def test_monte_carlo_agrees_with_first_order_and_is_reproducible(model, fo):
    mc = monte_carlo(model, range(200), seed=3, batch_size=8)
    assert mc.ok.all() and mc.batches == 25
    st = statistics(mc.y, mc.ok)
    i = 1  # tip.y
    assert abs(st["mean"][i] - fo.nominal[i]) < 3 * st["stderr"][i]
    assert abs(st["std"][i] - fo.std[i]) < 3 * st["stderr_std"][i]
    # sample i depends on (seed, i) alone: another batch size and another subset give the same rows
    sub = monte_carlo(model, [150, 7, 63], seed=3, batch_size=8)
    np.testing.assert_array_equal(sub.x, mc.x[[150, 7, 63]])
    np.testing.assert_allclose(sub.y, mc.y[[150, 7, 63]], rtol=0, atol=1e-15)
    other = monte_carlo(model, [7], seed=4, batch_size=8)
    assert not np.allclose(other.x, mc.x[7])


def test_batches_reuse_one_compiled_function(model, count_compiles):
    monte_carlo(model, range(8), seed=0, batch_size=8)
    with count_compiles() as c:
        mc = monte_carlo(model, range(100, 140), seed=1, batch_size=8)
    assert mc.batches == 5 and c["n"] == 0


def _draws(m, n, seed=0):
    key = jax.random.key(seed)
    return np.asarray(jax.jit(jax.vmap(lambda i: m.draw(key, i)))(np.arange(n)))


def test_distributions_have_the_stated_mean_and_std(model):
    m = dataclasses.replace(model, distributions=("uniform", "lognormal", "normal", "lognormal"),
                            sigma=jnp.asarray([0.02, 0.2 * P, 0.1, 0.3]))
    x = _draws(m, 40000)
    np.testing.assert_allclose(x.mean(axis=0), m.x0, rtol=3e-3)
    np.testing.assert_allclose(x.std(axis=0), m.sigma, rtol=2e-2)
    assert np.all(np.abs(x[:, 0] - L) <= math.sqrt(3) * 0.02 + 1e-15)  # uniform half-width sqrt(3) sigma
    assert x[:, 1].min() > 0  # lognormal stays positive
    np.testing.assert_allclose(parameter_covariance(m), np.diag(np.asarray(m.sigma) ** 2), rtol=1e-12)


def test_a_correlated_entry_has_its_covariance_and_one_share(model, fo):
    # length and pressure in one entry (copula correlation 0.6): the parameter correlation is
    # rho for normal draws and 6/pi asin(rho/2) for uniform ones; the entry gets one share
    base = dict(group_of=(0, 0, 1, 2), correlations=(0.6, 0.0, 0.0), entries=("g", "stiffness/rod", "material/mu"))
    sig = np.asarray(model.sigma)
    for dist, rho_x in (("normal", 0.6), ("uniform", 6 / math.pi * math.asin(0.3))):
        m = dataclasses.replace(model, distributions=(dist, dist, "normal", "normal"), **base)
        S = parameter_covariance(m)
        expect = np.diag(sig**2)
        expect[0, 1] = expect[1, 0] = rho_x * sig[0] * sig[1]
        np.testing.assert_allclose(S, expect, rtol=1e-12)
        x = _draws(m, 20000, seed=1)
        assert np.corrcoef(x[:, :2].T)[0, 1] == pytest.approx(rho_x, abs=0.02)
    m = dataclasses.replace(model, distributions=("normal",) * 4, **base)
    units, shares = variance_shares(m, fo.jacobian)  # the Jacobian does not depend on the grouping
    assert units == ("g", "stiffness/rod", "material/mu")
    J = fo.jacobian[1]
    S = parameter_covariance(m)
    v_g = J[:2] @ S[:2, :2] @ J[:2]
    assert shares[1, 0] == pytest.approx(v_g / (J @ S @ J), rel=1e-10)
    np.testing.assert_allclose(shares.sum(axis=1), 1.0, atol=1e-12)


def test_failed_samples_are_counted_listed_and_excluded():
    # a length scatter of 60 % makes some lengths <= 0 (invalid) and a large load with 2 Newton
    # steps leaves some equilibria unconverged: both are failures, counted and excluded
    d = spec_dict([{"key": "length/rod", "relative": 0.6}], force=3.0, n=6)
    m = build_model(parse_spec(d), max_steps=2)
    mc = monte_carlo(m, range(64), seed=0, batch_size=32)
    assert 0 < (~mc.ok).sum() < 64
    invalid = mc.x[:, 0] <= 0
    assert invalid.any() and not mc.ok[invalid].any()
    assert (~mc.ok & ~invalid).any()  # unconverged though valid
    zero = np.zeros(2)  # the report's first-order part is not what this test checks
    fo = FirstOrder(zero, np.zeros((2, 1)), np.zeros((2, 2)), zero, ("length/rod",), np.zeros((2, 1)), 0.0, None)
    rep = summary(m, fo, mc.y, mc.ok, seconds=mc.seconds)
    assert rep["failed"] == int((~mc.ok).sum()) and rep["used"] + rep["failed"] == rep["samples"] == 64
    assert rep["failed_indices"] == np.flatnonzero(~mc.ok).tolist()
    assert rep["outputs"][1]["mean"] == pytest.approx(float(mc.y[mc.ok, 1].mean()), rel=1e-12)
    assert all(np.isfinite(o["mean"]) for o in rep["outputs"])


def test_split_blocks_gather_to_the_single_run(model):
    # what two processes do: each solves its block; gathered in index order, the statistics are the same
    from jaxdeploy.design.distributed import partition

    whole = monte_carlo(model, range(30), seed=5, batch_size=8)
    blocks = [monte_carlo(model, partition(30, 2, p), seed=5, batch_size=8) for p in (0, 1)]
    y = np.concatenate([b.y for b in blocks])
    a, b = statistics(whole.y, whole.ok), statistics(y, np.ones(30, bool))
    for k in ("mean", "std", "q05", "q95"):
        np.testing.assert_allclose(a[k], b[k], rtol=0, atol=1e-12)
    assert [list(partition(7, 3, p)) for p in range(3)] == [[0, 1, 2], [3, 4, 5], [6]]


@pytest.mark.parametrize("tols, match", [
    ([{"key": "length/*", "sigma": -1.0}], r"tolerances\[0\]\.sigma must be >= 0"),
    ([{"key": "length/*", "sigma": "nan mm"}], r"tolerances\[0\]\.sigma must be a number \(SI\) or a string"),
    ([{"key": "length/*", "sigma": "1e999 mm"}], r"tolerances\[0\]\.sigma must be finite"),
    ([{"key": "length/*", "sigma": 1e400}], r"tolerances\[0\]\.sigma must be finite"),
    ([{"key": "length/*", "sigma": float("nan")}], r"tolerances\[0\]\.sigma must be finite"),
    ([{"key": "pressure/*", "sigma": float("inf")}], r"tolerances\[0\]\.sigma must be finite"),
    ([{"key": "length/*", "relative": -0.1}], r"tolerances\[0\]\.relative must be >= 0"),
    ([{"key": "length/*", "relative": float("nan")}], r"tolerances\[0\]\.relative must be finite"),
    ([{"key": "stiffness/*", "relative": "0.1"}], r"tolerances\[0\]\.relative must be a number"),
    ([{"key": "material/E", "relative": 0.1}], r"key 'material/E' matches nothing; material keys are \['mu'\]"),
    ([{"key": "material/mu", "sigma": "10 kPa"}], r"tolerances\[0\]\.sigma: the spec has no tube.*give 'relative'"),
    ([{"key": "length/nope*", "sigma": 1e-3}], r"tolerances\[0\]\.key 'length/nope\*' matches nothing"),
    ([{"key": "shell_ratio/*", "sigma": 1e-3}], r"matches nothing; shell_ratio parameters"),
    ([{"key": "mass/rod", "sigma": 1e-3}], r"key must read '<family>/"),
    ([{"key": "length/rod", "sigma": 1e-3, "relative": 0.1}], "exactly one of 'sigma'"),
    ([{"key": "length/rod"}], "exactly one of 'sigma'"),
    ([{"key": "length/rod", "sigma": "1 kPa"}], r"unit in \['m', 'cm', 'mm'\]"),
    ([{"key": "length/rod", "sigma": 1e-3, "correlation": 1.5}], r"correlation must lie in \[0, 1\]"),
    ([{"key": "length/rod", "sigma": 1e-3, "distribution": "cauchy"}], "distribution must be one of"),
    ([{"key": "length/rod", "sigma": 1e-3, "spread": 1}], "unknown fields"),
    ([], "non-empty list"),
])
def test_bad_tolerances_are_refused_naming_the_field(tols, match):
    with pytest.raises(ValueError, match=match):
        parse_tolerances(tols, {"length/rod": 1.0}, cantilever())


@pytest.mark.parametrize("outs, match", [
    ([{"kind": "point", "element": "nope"}], r"outputs\[0\]\.element names element 'nope'"),
    ([{"kind": "point"}], "missing fields"),
    ([{"kind": "deploy"}], "needs shell_ratio"),
    ([{"kind": "outline_rms"}], "needs an outline objective"),
    ([{"kind": "apex"}, {"kind": "apex"}], "already used"),
    ([{"kind": "volume"}], "'kind' in"),
    ([{"kind": "point", "element": "rod", "fraction": 2}], r"fraction must lie in \[0, 1\]"),
])
def test_bad_outputs_are_refused_naming_the_field(outs, match):
    with pytest.raises(ValueError, match=match):
        parse_outputs(outs, cantilever(), has_shells=False, has_outline_target=False)


def test_a_spec_without_the_sections_is_refused_and_the_design_ignores_them():
    d = spec_dict()
    spec = parse_spec(d)
    assert spec.tolerances == d["tolerances"] and spec.data["tolerances"] == d["tolerances"]  # kept as given
    bare = {k: v for k, v in d.items() if k not in ("tolerances", "outputs")}
    assert parse_spec(bare).problem().fingerprint() == spec.problem().fingerprint()
    with pytest.raises(ValueError, match="spec.tolerances is required"):
        build_model(parse_spec(bare))


WING = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "design_examples", "wing.json")


def test_the_wing_design_ignores_its_tolerance_section():
    from jaxdeploy.design.spec import load_spec

    spec = load_spec(WING)
    assert spec.data["tolerances"] and spec.data["outputs"]
    d = {k: v for k, v in spec.to_dict().items() if k not in ("tolerances", "outputs")}
    assert parse_spec(d).problem().fingerprint() == spec.problem().fingerprint()


@pytest.mark.slow
def test_wing_first_order_and_monte_carlo_agree_at_small_scatter():
    from jaxdeploy.design.spec import load_spec

    spec = load_spec(WING)
    spec = dataclasses.replace(spec, tolerances=[
        {"key": "length/*", "sigma": "0.2 mm"}, {"key": "pressure/*", "sigma": "0.5 kPa"},
        {"key": "stiffness/*", "relative": 0.01, "distribution": "lognormal"}])
    m = build_model(spec)
    fo = first_order(m)
    mc = monte_carlo(m, range(96), seed=0, batch_size=32)
    st = statistics(mc.y, mc.ok)
    assert mc.ok.all()
    for i, name in enumerate(m.output_names):
        if name == "outline_rms":  # near the design optimum the RMS is quadratic: first order is blind to it
            continue
        assert abs(st["mean"][i] - fo.nominal[i]) < 3 * st["stderr"][i], name
        assert abs(st["std"][i] - fo.std[i]) < 3 * st["stderr_std"][i], name


@pytest.mark.slow
def test_chain_deploy_and_synchrony_margins_first_order_against_monte_carlo():
    # one shell's deploy ratio P / P_p and synchrony drop / (1 - drop) are smooth: the two agree;
    # the min over eight alike shells is an order statistic, biased low, which first order cannot see
    from jaxdeploy.design.spec import load_spec

    spec = load_spec(WING.replace("wing.json", "wing_chain.json"))
    spec = dataclasses.replace(
        spec, tolerances=[{"key": "pressure/*", "sigma": "2 kPa"}, {"key": "shell_ratio/*", "sigma": 0.02}],
        outputs=[{"kind": "deploy"}, {"kind": "deploy", "element": "s1"}, {"kind": "synchrony", "element": "t2"}])
    m = build_model(spec)
    fo = first_order(m)
    mc = monte_carlo(m, range(64), seed=0, batch_size=32)
    st = statistics(mc.y, mc.ok)
    assert mc.ok.all() and m.output_names == ("deploy", "deploy/s1", "synchrony/t2")
    for i in (1, 2):
        assert abs(st["mean"][i] - fo.nominal[i]) < 3 * st["stderr"][i]
        assert abs(st["std"][i] - fo.std[i]) < 3 * st["stderr_std"][i]
    assert st["mean"][0] < fo.nominal[0] - 3 * st["stderr"][0]
    assert fo.units[int(np.argmax(fo.shares[1]))] == "pressure/P_s1"


@pytest.mark.slow
def test_the_latex_modulus_scales_the_plateau_pressure_and_the_offset_of_the_law():
    # a chain cantilever with the paper's core tube: mu -> s mu gives P_p -> s P_p (P_p = p_p mu H / R), so
    # the deploy ratio P / P_p -> ratio / s exactly; the drop is dimensionless (unchanged); the law
    # b0 + b1 P -> s b0 + b1 P, so the tip deflection (proportional to 1 / B) -> delta B / (s b0 + b1 P)
    from jaxdeploy.physics.inflation.paper import SHEAR_MODULUS

    d = spec_dict([{"key": "material/mu", "relative": 0.02, "distribution": "lognormal"}], n=2,
                  outputs=[{"kind": "point", "element": "rod", "name": "tip"}, {"kind": "deploy"},
                           {"kind": "synchrony"}])
    d["parameters"].append({"key": "shell_ratio/rod", "initial": 3.0, "lower": 1.8, "upper": 4.0})
    d["tube"] = "paper"
    m = build_model(parse_spec(d))
    assert m.keys == ("material/mu",) and float(m.x0[0]) == SHEAR_MODULUS  # nominal: the tube's modulus, Pa
    fo = first_order(m)
    s, B = 1.1, B0 + B1 * P
    import equinox as eqx

    y = np.asarray(eqx.filter_jit(type(m).outputs_of)(m, m.x0 * s))
    assert y[2] == pytest.approx(fo.nominal[2] / s, rel=1e-12)
    assert y[3] == pytest.approx(fo.nominal[3], rel=1e-6)
    assert y[1] == pytest.approx(fo.nominal[1] * B / (s * B0 + B1 * P), rel=1e-9)
    assert fo.std[2] == pytest.approx(0.02 * fo.nominal[2], rel=1e-9)
    assert fo.std[1] == pytest.approx(0.02 * B0 / B * abs(fo.nominal[1]), rel=1e-6)
    mc = monte_carlo(m, range(96), seed=0, batch_size=32)
    st = statistics(mc.y, mc.ok)
    assert mc.ok.all()
    for i in (1, 2):
        assert abs(st["mean"][i] - fo.nominal[i]) < 3 * st["stderr"][i]
        assert abs(st["std"][i] - fo.std[i]) < 3 * st["stderr_std"][i]
    # sample by sample the deploy ratio is c / mu (the first-order model of it is exact in log space)
    np.testing.assert_allclose(mc.y[:, 2], fo.nominal[2] * float(m.x0[0]) / mc.x[:, 0], rtol=1e-10)
