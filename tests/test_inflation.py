"""Deployment sequences of the paper's network (Fig. 2d) and of two tubes with set peaks."""

from __future__ import annotations

import numpy as np
import pytest

import jaxdeploy as jd

from _inflation_cases import SHELL_LENGTH, STEPS, gent_closed_end, model, rising_volume, run
from jaxdeploy.physics.inflation import (
    Inflatable,
    Network,
    deployment_model,
    nucleation_order,
    paper_tube,
    simulate,
    summary,
    synchrony,
)


def test_free_network_deploys_one_tube_where_shelled_network_deploys_all():
    shelled, free = run("shelled"), run("free")
    np.testing.assert_allclose(np.asarray(shelled.final_lengths), SHELL_LENGTH, rtol=0, atol=1e-12)
    assert np.all(np.isfinite(np.asarray(shelled.cap_volume)))
    assert nucleation_order(free) == [0]
    assert summary(free)["nucleation_volumes"][1:] == [None, None, None]
    # The deploying balloon is far from fully bulged; the others stay near their rest length.
    lengths = np.asarray(free.final_lengths)
    assert lengths[0] > 0.15 and np.all(lengths[1:] < 0.11)
    assert synchrony(free) == 0.0
    # Fluctuations at the paper's level do not change this (drop 0.37 >> F).
    assert nucleation_order(run("free_noisy")) == [0]


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_fluctuating_shelled_network_nucleates_all_before_first_is_full(seed):
    seq = run("noisy", seed)
    nuc, cap = np.asarray(seq.nucleation_volume), np.asarray(seq.cap_volume)
    assert np.all(np.isfinite(nuc))
    assert nuc.max() < cap.min()
    assert synchrony(seq) > 0.9
    np.testing.assert_allclose(np.asarray(seq.final_lengths), SHELL_LENGTH, atol=1e-12)


def test_quiet_shelled_network_deploys_in_sequence():
    seq = run("shelled")
    nuc, cap = np.asarray(seq.nucleation_volume), np.asarray(seq.cap_volume)
    order = nucleation_order(seq)
    assert order == [0, 1, 2, 3]
    v = np.asarray(seq.injected)[:, 0]
    lengths = np.asarray(seq.lengths)
    frac = np.asarray(seq.fraction)
    dv = v[1] - v[0]
    for a, b in zip(order[:-1], order[1:]):
        assert nuc[b] > cap[a]  # the next nucleates only once the previous is full
        k = int(np.searchsorted(v, nuc[b]))
        assert lengths[k, a] == pytest.approx(SHELL_LENGTH, abs=1e-12)
        # Between the previous cap and the next nucleation no front moves: the pressure rises.
        window = (v > cap[a] + dv) & (v < nuc[b] - dv)
        assert window.sum() > 5
        assert np.all(np.diff(frac[window], axis=0) == 0.0)
        assert np.all(np.diff(np.asarray(seq.pressure)[window, 0]) > 0)
    # Strict sequence: synchrony between 1/N and 1/N + the pre-nucleation share.
    assert 0.2 < synchrony(seq) < 0.3


def test_first_nucleation_volume_matches_the_peak_volume():
    m = model("shelled")
    seq = run("shelled")
    expected = float(np.sum(np.asarray(m.volume_scale) * (np.asarray(m.v_peak) - 1.0)))
    # The event is located inside the volume step: exact, not merely to one step.
    assert float(seq.nucleation_volume[0]) == pytest.approx(expected, rel=1e-12)
    # v_peak and P_m are those of the closed-form Gent tube at its pressure maximum.
    l1 = np.linspace(1.5, 1.7, 200001)
    p, v = gent_closed_end(l1)
    assert float(m.pm[0]) == pytest.approx(p.max(), rel=1e-9)
    assert float(m.v_peak[0]) == pytest.approx(v[np.argmax(p)], rel=1e-5)


@pytest.mark.parametrize("kind", ["shelled", "noisy", "free"])
def test_volume_conserved_at_every_step(kind):
    seq = run(kind)
    assert float(np.max(np.asarray(seq.volume_error))) < 1e-10
    # Independently, from the recorded tube volumes.
    v = np.asarray(seq.injected)[:, 0]
    total = np.asarray(seq.volumes).sum(axis=1)
    rel = np.abs(total - v) / np.maximum(v, 1e-15)
    assert rel[1:].max() < 1e-10
    assert bool(seq.ok) and seq.result == jd.RESULTS.successful


def test_lengths_never_exceed_shell_length():
    for kind in ("shelled", "noisy"):
        lengths = np.asarray(run(kind).lengths)
        assert lengths.max() <= SHELL_LENGTH
        assert lengths.max() == pytest.approx(SHELL_LENGTH, abs=1e-12)


def test_one_pressure_per_supply_is_consistent_with_every_uniform_tube():
    """Unnucleated tubes sit on their rising branch at the supply's pressure."""
    m, seq = model("shelled"), run("shelled")
    P = np.asarray(seq.pressure)[:, 0]
    vols = np.asarray(seq.volumes)
    frac = np.asarray(seq.fraction)
    S = np.asarray(m.volume_scale)
    c = float(m.pressure_scale[0])
    rng = np.random.default_rng(0)
    checked = 0
    for k in rng.choice(np.arange(1, STEPS), 40, replace=False):
        for i in range(4):
            if frac[k, i] == 0 and P[k] / c < float(m.pm[i]) * 0.999:
                v_exact = rising_volume(P[k] / c)
                assert vols[k, i] / S[i] + 1.0 == pytest.approx(v_exact, rel=2e-3)
                checked += 1
    assert checked > 20


def _two_tubes(h0, h1):
    els = tuple(
        Inflatable(paper_tube(thickness=h), shell_radius=9.1e-3, shell_length=SHELL_LENGTH) for h in (h0, h1)
    )
    return deployment_model(Network(els))


@pytest.mark.parametrize("thick", [0, 1])
def test_event_order_of_two_tubes_follows_their_peak_pressures(thick):
    h = [0.9e-3, 0.9e-3]
    h[thick] = 1.0e-3
    m = _two_tubes(*h)
    pm = np.asarray(m.peak_pressure_pa())
    thin = 1 - thick
    assert pm[thin] < pm[thick]
    v_end = 1.02 * float(np.sum(np.asarray(m.volume_scale) * ((1 - m.s_cap) * m.vu + m.s_cap * m.vb - 1)))
    inj = np.linspace(0.0, v_end, STEPS + 1)
    seq = simulate(m, inj)
    assert nucleation_order(seq) == [thin, thick]
    nuc = np.asarray(seq.nucleation_volume)
    assert nuc[thick] > float(seq.cap_volume[thin])
    # First nucleation: the thin tube at its peak, the thick one on its rising branch at that pressure.
    v_thick = rising_volume(pm[thin] / pm[thick] * float(m.pm[thick]))
    S = float(m.volume_scale[0])
    expected = S * (float(m.v_peak[thin]) - 1.0) + S * (v_thick - 1.0)
    # Located inside the step; the thick tube's volume comes from the rising-branch table.
    assert nuc[thin] == pytest.approx(expected, rel=1e-4)
