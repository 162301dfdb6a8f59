"""Two-element loop reconfiguration (Fig. 3c-d analogue) and its CLI subcommand."""

import json

import pytest
from scipy.optimize import brentq
from scipy.special import ellipe, ellipk

from jaxdeploy.apps.cli import main
from jaxdeploy.rods.scenes.loop import loop_scene, loop_sweep

N = 16


@pytest.fixture(scope="module")
def sweep():
    return loop_sweep(0.45, [1e-2, 1.0, 1e3], n_segments=N)


def test_stiff_outer_closes_into_the_drop_elastica(sweep):
    """B_o >> B_i: the outer element is the torque-free elastica of zero chord, 2E(k) = K(k),
    whose |AM| is the amplitude k l_o / K(k) (docs/theory/rods.md#elastica-closed-forms)."""
    k = brentq(lambda k: 2 * ellipe(k**2) - ellipk(k**2), 0.5, 0.99)
    am = k / ellipk(k**2)
    row = sweep[2]
    assert row["converged"] and row["stable"]
    assert row["chord_over_lo"] == pytest.approx(am, abs=4 / N**2)


def test_stiff_inner_stays_straight_and_amplitude_grows_with_ratio(sweep):
    soft_outer, mid, stiff_outer = sweep
    assert all(r["converged"] for r in sweep)
    assert soft_outer["amplitude_over_lo"] < 1e-3  # imperfection-sized
    assert soft_outer["chord_over_lo"] == pytest.approx(0.45, abs=1e-3)
    assert soft_outer["amplitude_over_lo"] < mid["amplitude_over_lo"] < stiff_outer["amplitude_over_lo"]


def test_loop_cli_json(capsys):
    rc = main(["loop", "--li-over-lo", "0.55", "--stiffness-ratio", "10", "0.1", "--n-segments", str(N), "--json"])
    doc = json.loads(capsys.readouterr().out)
    assert doc["schema"] == "jaxdeploy.loop/1" and set(doc) == {"schema", "rows"}
    rows = doc["rows"]
    assert rc == 0 and [r["stiffness_ratio"] for r in rows] == [10.0, 0.1]
    for r in rows:
        assert set(r) >= {"stiffness_ratio", "amplitude_over_lo", "chord_over_lo", "converged", "stable"}
        assert r["converged"] and 0 < r["chord_over_lo"] <= 0.5 + 1e-9
    assert rows[0]["amplitude_over_lo"] > rows[1]["amplitude_over_lo"]


def test_loop_bad_input():
    with pytest.raises(ValueError, match="li_over_lo"):
        loop_scene(li_over_lo=1.5)
    with pytest.raises(ValueError, match="stiffness_ratio"):
        loop_scene(stiffness_ratio=0.0)
    assert main(["loop", "--li-over-lo", "-1", "--json"]) == 2


@pytest.mark.slow
def test_sparse_request_follows_the_branch_like_a_dense_sweep():
    """Four decades in one step: intermediate ratios are inserted, so every point converges and
    the requested points equal those of a dense sweep."""
    sparse = loop_sweep(0.55, [1e-2, 1e2], n_segments=N)
    dense = loop_sweep(0.55, [1e2, 10 ** 1.5, 10.0, 10 ** 0.5, 1.0, 10 ** -0.5, 0.1, 10 ** -1.5, 1e-2], n_segments=N)
    assert all(r["converged"] for r in sparse)
    assert sparse[0]["amplitude_over_lo"] == pytest.approx(dense[-1]["amplitude_over_lo"], rel=1e-9)
    assert sparse[1]["amplitude_over_lo"] == pytest.approx(dense[0]["amplitude_over_lo"], rel=1e-9)
