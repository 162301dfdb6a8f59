"""Declared effects: gas, fluctuations, imperfections, several supplies; and none when undeclared."""

from __future__ import annotations

import jax
import numpy as np
import pytest

from _inflation_cases import RATIO, SHELL_LENGTH, STEPS, injection, model, run
from jaxdeploy.physics.inflation import (
    Inflatable,
    Gas,
    Imperfections,
    Network,
    SupplyLine,
    deployment_model,
    nucleation_order,
    paper_network,
    paper_tube,
    simulate,
)
from jaxdeploy.physics.inflation import imperfections as imp_mod
from jaxdeploy.physics.inflation import sequence as seq_mod


def _primitives(jaxpr, acc=None):
    """Every primitive name in ``jaxpr``, recursively (scan, pjit, cond bodies)."""
    acc = [] if acc is None else acc
    for eqn in jaxpr.eqns:
        acc.append(eqn.primitive.name)
        for v in eqn.params.values():
            for sub in v if isinstance(v, (tuple, list)) else (v,):
                if isinstance(sub, jax.extend.core.ClosedJaxpr):
                    _primitives(sub.jaxpr, acc)
                elif isinstance(sub, jax.extend.core.Jaxpr):
                    _primitives(sub, acc)
    return acc


def _program(m):
    inj = np.asarray(injection())[:, None]
    return _primitives(jax.make_jaxpr(lambda x: seq_mod._run(m, x, 4, False))(inj).jaxpr)


def _gas_model(dead_volume, control="stroke"):
    tube = paper_tube()
    els = tuple(Inflatable(tube, shell_radius=9.1e-3, shell_length=SHELL_LENGTH) for _ in range(4))
    return deployment_model(Network(els, (SupplyLine("main", Gas(dead_volume, control=control)),)))


def test_undeclared_effects_are_not_compiled():
    plain, noisy, gas = model("shelled"), model("noisy"), _gas_model(1e-6)
    assert plain.effects == () and noisy.effects == ("fluctuations",) and gas.effects == ("gas",)
    assert plain.noise is None and plain.gas is None
    leaves = jax.tree_util.tree_leaves(plain)
    assert not any(jax.dtypes.issubdtype(getattr(x, "dtype", np.float64), np.uint32) for x in leaves)
    p_plain, p_noisy, p_gas = _program(plain), _program(noisy), _program(gas)
    rng = {"threefry2x32", "random_bits", "random_wrap", "random_seed", "erf_inv"}
    assert not rng & set(p_plain)
    assert rng & set(p_noisy)  # the test can see noise when it is there
    assert len(p_plain) < len(p_gas) < len(p_noisy) + len(p_gas)
    # Gas adds its Boyle terms: more divisions than the plain program.
    assert p_gas.count("div") > p_plain.count("div")


def test_gas_reduces_to_incompressible_as_dead_volume_vanishes():
    ref = run("shelled")
    P_ref = np.asarray(ref.pressure)[:, 0]
    window = np.asarray(injection()) < 0.8 * float(ref.nucleation_volume[0])  # the smooth rising branch
    errs = []
    for vd in (1e-5, 1e-6, 1e-7, 0.0):
        seq = simulate(_gas_model(vd), injection(), record=False)
        assert float(np.max(np.asarray(seq.volume_error))) < 1e-10
        errs.append(float(np.max(np.abs(np.asarray(seq.pressure)[:, 0] - P_ref)[window])) / P_ref.max())
        if vd == 1e-5:
            # The pocket delays nucleation by the volume it loses at P_m: V_d P_m / (P_a + P_m).
            pm = float(model("shelled").peak_pressure_pa()[0])
            shift = vd * pm / (101325.0 + pm)
            got = float(seq.nucleation_volume[0] - ref.nucleation_volume[0])
            assert got == pytest.approx(shift, rel=1e-8)
    assert errs[0] > errs[1] > errs[2] > errs[3]
    # First order in V_d: each decade of dead volume is a decade of pressure error.
    assert 8.0 < errs[1] / errs[2] < 12.0
    assert errs[3] < 1e-12


def test_gas_moles_control_compresses_the_injected_gas():
    vd, pa = 1e-6, 101325.0
    seq = simulate(_gas_model(vd, "moles"), injection(), record=False)
    assert float(np.max(np.asarray(seq.volume_error))) < 1e-10
    # At nucleation the tubes hold what they hold in the incompressible case at P_m, and Boyle's
    # law for the pocket fed with V_n (at ambient) gives V_n = (dV_tubes + V_d)(P_a + P_m)/P_a - V_d.
    m = model("shelled")
    held = float(np.sum(np.asarray(m.volume_scale) * (np.asarray(m.v_peak) - 1.0)))
    pm = float(m.peak_pressure_pa()[0])
    expected = (held + vd) * (pa + pm) / pa - vd
    dv = float(injection()[1])
    assert expected - 1e-3 * expected <= float(seq.nucleation_volume[0]) <= expected + dv + 1e-3 * expected


def test_seeded_runs_are_deterministic():
    a = simulate(model("noisy", 1), injection())
    b = simulate(deployment_model(paper_network(4, RATIO, 0.15, 1)), injection())
    c = run("noisy", 2)
    np.testing.assert_array_equal(np.asarray(a.pressure), np.asarray(b.pressure))
    np.testing.assert_array_equal(np.asarray(a.lengths), np.asarray(b.lengths))
    assert np.max(np.abs(np.asarray(a.pressure) - np.asarray(c.pressure))) > 1e3


def test_thickness_imperfections_scatter_the_peaks_and_set_the_order():
    imp = Imperfections(0.05, "thickness", seed=3)
    f = imp_mod.factors(imp, 4)
    np.testing.assert_array_equal(f, imp_mod.factors(imp, 4))
    m = deployment_model(paper_network(4, RATIO, 0.0, imperfections=imp))
    assert m.effects == ("imperfections",)
    pm0 = float(model("shelled").peak_pressure_pa()[0])
    np.testing.assert_allclose(np.asarray(m.peak_pressure_pa()), pm0 * f, rtol=1e-12)
    np.testing.assert_allclose(np.asarray(m.drop), float(model("shelled").drop[0]), rtol=1e-12)
    seq = simulate(m, injection())
    assert nucleation_order(seq) == [int(i) for i in np.argsort(f)]
    assert float(np.max(np.asarray(seq.volume_error))) < 1e-10


def test_radius_imperfections_change_the_shell_ratio_and_drop():
    m = deployment_model(paper_network(4, RATIO, 0.0, imperfections=Imperfections(0.03, "radius", seed=1)))
    f = imp_mod.factors(Imperfections(0.03, "radius", seed=1), 4)
    drops = np.asarray(m.drop)
    # A wider core in the same shell (smaller R_s / R) has a smaller drop.
    assert np.all(np.diff(drops[np.argsort(f)]) < 0)


def test_independent_supplies_do_not_share_pressure():
    tube = paper_tube()
    shelled = Inflatable(tube, shell_radius=9.1e-3, shell_length=SHELL_LENGTH, supply="a")
    free = Inflatable(tube, supply="b")
    net = Network((shelled, free, shelled, free), (SupplyLine("a"), SupplyLine("b")))
    m = deployment_model(net)
    assert m.effects == ("supplies",)
    inj = np.asarray(injection())
    sched = np.stack([inj / 2, inj / 3], axis=1)
    seq = simulate(m, sched)
    assert np.asarray(seq.pressure).shape == (STEPS + 1, 2)
    assert float(np.max(np.asarray(seq.volume_error))) < 1e-10
    vols = np.asarray(seq.volumes)
    np.testing.assert_allclose(vols[1:, [0, 2]].sum(axis=1), sched[1:, 0], rtol=1e-10)
    np.testing.assert_allclose(vols[1:, [1, 3]].sum(axis=1), sched[1:, 1], rtol=1e-10)
    # Each supply behaves like its own two-tube network.
    alone_a = simulate(deployment_model(Network((Inflatable(tube, 9.1e-3, SHELL_LENGTH),) * 2)), sched[:, 0])
    alone_b = simulate(deployment_model(Network((Inflatable(tube),) * 2)), sched[:, 1])
    np.testing.assert_allclose(np.asarray(seq.pressure)[:, 0], np.asarray(alone_a.pressure)[:, 0], rtol=1e-9, atol=1e-6)
    np.testing.assert_allclose(np.asarray(seq.pressure)[:, 1], np.asarray(alone_b.pressure)[:, 0], rtol=1e-9, atol=1e-6)
    assert not np.allclose(np.asarray(seq.pressure)[:, 0], np.asarray(seq.pressure)[:, 1])


def test_new_parameters_reuse_the_compiled_sequence():
    run("noisy", 1)
    before = seq_mod._run._cached._cache_size()
    for seed in (7, 8):
        simulate(deployment_model(paper_network(4, RATIO, 0.2, seed)), injection())
    simulate(deployment_model(paper_network(4, RATIO, 0.15, 1, imperfections=Imperfections(0.01, seed=2))), injection())
    assert seq_mod._run._cached._cache_size() == before + 1  # only the new effect set compiles


@pytest.mark.slow
def test_synchrony_margin_is_differentiable_in_the_shell_ratio():
    from jaxdeploy.physics.inflation import synchrony_margin

    tube = paper_tube()
    g = jax.grad(lambda r: synchrony_margin(tube, r, 0.15))(RATIO)
    h = 1e-5
    fd = (synchrony_margin(tube, RATIO + h, 0.15) - synchrony_margin(tube, RATIO - h, 0.15)) / (2 * h)
    assert float(g) == pytest.approx(float(fd), rel=1e-5)
    assert float(g) < 0  # a wider shell raises the drop, lowering the margin
    assert float(synchrony_margin(tube, RATIO, 0.15)) > 0
