"""The deployment path (jaxdeploy.rods.path): partially deployed elements, bookkeeping against the
inflation layer, full deployment against the deployed solve, and the Euler bifurcation of an
element that grows under a dead axial load."""

import math
import warnings

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.special import ellipk

from jaxdeploy.physics.inflation import simulate
from jaxdeploy.rods.planar import discrete as R
from jaxdeploy.rods.path import (
    bare_tube_stiffness,
    deployment_path,
    network_for_scene,
    segment_profile,
)
from jaxdeploy.rods.planar.scene import Element, PointLoad, Scene, Supply, Support
from jaxdeploy.rods.scenes.three_point import DEFAULT_LAW
from jaxdeploy.rods.scenes.wing import wing_scene
from jaxdeploy.rods.planar.solve import solve

warnings.filterwarnings("ignore", message=r"H/R = .* thin-wall")

LE = 0.175


def column(force):
    """One element pinned at its start, its end on a roller along x, pushed back by ``force`` (N)."""
    return Scene([Element("c", LE, "P", DEFAULT_LAW)], [Supply("P", 0.0)],
                 supports=[Support("A", "pinned", "c", 0.0, (0.0, 0.0)),
                           Support("B", "roller", "c", 1.0, (LE, 0.0), 0.0)],
                 loads=[PointLoad("F", "c", 1.0, (-force, 0.0))])


def test_bare_tube_stiffness_thin_wall():
    net = network_for_scene(column(1.0), fluctuation=0.0)
    tube = net.elements[0].tube
    R_, H, mu = 3.7e-3, 1.0e-3, 0.54e6
    assert bare_tube_stiffness(tube) == pytest.approx(3 * mu * math.pi * R_**3 * H, rel=1e-12)
    annulus = math.pi / 4 * ((R_ + H / 2) ** 4 - (R_ - H / 2) ** 4)
    assert bare_tube_stiffness(tube) / (3 * mu * annulus) == pytest.approx(1.0, abs=0.02)


def test_segment_profile_limits_and_series_mean():
    ratio = np.array([0.25, 0.25])
    n = 8
    w0 = segment_profile(np.array([0.0, 0.0]), ratio, n)
    np.testing.assert_allclose(w0, 0.25)  # all unbulged: B_tube
    np.testing.assert_allclose(segment_profile(np.array([1.0, 1.0]), ratio, n), 1.0)
    phi = np.array([0.3, 0.3])  # front at 2.4 segments
    w = segment_profile(phi, ratio, n, "start")[0]
    np.testing.assert_allclose(w[:2], 1.0)
    np.testing.assert_allclose(w[3:], 0.25)
    assert w[2] == pytest.approx(1.0 / (0.4 + 0.6 / 0.25))  # straddling: compliances in series
    np.testing.assert_allclose(segment_profile(phi, ratio, n, "end")[0], w[::-1])
    c = segment_profile(phi, ratio, n, "centre")[0]
    np.testing.assert_allclose(c, c[::-1])
    assert c[n // 2] == 1.0 and c[0] == 0.25
    # the stiff share of the arclength is phi for every option (compliance-weighted count)
    for where in ("start", "end", "centre"):
        beta = (1.0 / segment_profile(phi, ratio, n, where)[0] - 1.0 / 0.25) / (1.0 - 1.0 / 0.25)
        assert beta.sum() / n == pytest.approx(0.3)
    with pytest.raises(ValueError, match="nucleation"):
        segment_profile(phi, ratio, n, "middle")


def test_profile_effect_only_when_declared():
    sc = column(0.1)
    plain = R.assemble(sc, 8)
    prof = R.assemble(sc, 8, stiffness_profile=True)
    assert plain.profile is None and "stiffness_profile" not in plain.effects
    assert "stiffness_profile" in prof.effects and prof.profile.shape == (1, 8)
    q = jnp.asarray(np.random.default_rng(0).normal(size=plain.n_q))
    e_plain = R.energy(plain.with_scene(sc), q)
    assert float(R.energy(prof, q)) == pytest.approx(float(e_plain), rel=1e-14)
    # a uniform factor c scales the bending energy by c (no other term here but the load's)
    load_only = float(e_plain) - float(R._energy_bending(R._Ctx(plain, q)))
    half = eqx.tree_at(lambda m: m.profile, prof, 0.5 * prof.profile)
    assert float(R.energy(half, q)) - load_only == pytest.approx(0.5 * (float(e_plain) - load_only), rel=1e-12)


@pytest.fixture(scope="module")
def column_path():
    """The Euler column's path (shared: one compiled topology for the tests below)."""
    net = network_for_scene(column(1.0), fluctuation=0.0)
    Bt, Lt = bare_tube_stiffness(net.elements[0].tube), float(net.elements[0].tube.length)
    F = math.pi**2 * Bt / (1.03 * Lt) ** 2
    return net, Bt, Lt, F, deployment_path(column(F), net, frames=12, n_segments=16, inflation_steps=110)


def _bookkeeping(sc, pr, per, network=None):
    seq = pr.sequence
    n = len(pr.volume)
    idx = np.arange(n) * per
    np.testing.assert_array_equal(pr.volume, np.asarray(seq.injected)[idx, 0])
    np.testing.assert_array_equal(pr.pressure, np.asarray(seq.pressure)[idx])
    np.testing.assert_array_equal(pr.lengths, np.asarray(seq.lengths)[idx])
    # an independent run of the inflation layer on the same schedule gives the same numbers
    from jaxdeploy.physics.inflation import deployment_model

    again = simulate(deployment_model(network or network_for_scene(sc)), np.asarray(seq.injected)[:, 0])
    np.testing.assert_array_equal(np.asarray(again.lengths)[idx], pr.lengths)
    np.testing.assert_array_equal(np.asarray(again.pressure)[idx], pr.pressure)
    # volume conserved by the inflation layer at every frame; the rods' arclength is the length
    assert float(np.max(np.asarray(seq.volume_error)[idx])) < 1e-12
    arc = np.sum(np.linalg.norm(np.diff(pr.nodes, axis=2), axis=-1), axis=-1)
    np.testing.assert_allclose(arc, pr.lengths, rtol=1e-12)
    d = pr.to_dict()
    assert d["schema"] == "jaxdeploy.deploy-path/1" and len(d["frames"]) == n
    fr = d["frames"][n // 2]
    assert set(fr) >= {"volume", "pressure", "lengths", "converged", "stable"}
    e = sc.element_names[-1]
    assert fr["lengths"][e] == pr.lengths[n // 2, -1] and fr["pressure"] == pr.pressure[n // 2, 0]


def _full_deployment(sc, pr, n, **scene_kw):
    # every element capped at the last frame: its length is the scene's, the stiffness uniform
    np.testing.assert_allclose(pr.lengths[-1], [float(e.length) for e in sc.elements], rtol=1e-12)
    assert np.all(pr.states.stiff_share[-1] == 1.0)
    P = float(pr.pressure[-1, 0])
    sc_end = eqx.tree_at(lambda s: [p.pressure for p in s.supplies], sc,
                         [jnp.asarray(P) for _ in sc.supplies])
    eq = solve(R.assemble(sc_end, n))
    assert bool(eq.converged)
    np.testing.assert_allclose(pr.nodes[-1], np.asarray(eq.nodes), atol=1e-9)


def test_column_path_bookkeeping_and_full_deployment(column_path):
    net, Bt, Lt, F, pr = column_path
    _bookkeeping(column(F), pr, 10, net)
    _full_deployment(column(F), pr, 16)


@pytest.fixture(scope="module")
def wing_path():
    sc = wing_scene(weight=0.002)
    return sc, deployment_path(sc, frames=4, n_segments=6, inflation_steps=300)


@pytest.mark.slow
def test_wing_path_bookkeeping_matches_inflation_layer(wing_path):
    sc, pr = wing_path
    _bookkeeping(sc, pr, 100)
    assert pr.ok and pr.stable.all()
    # the first nucleation (one tube alone, the pressure falling from P_m to the plateau) is a snap
    assert pr.snaps and "nucleation of s1" in pr.snaps[0]["cause"]
    v_nuc = float(np.asarray(pr.sequence.nucleation_volume)[0])
    lo, hi = pr.snaps[0]["volume_interval"]
    dv = float(pr.states.volume[1])
    assert lo - dv <= v_nuc <= hi + dv


@pytest.mark.slow
def test_wing_path_full_deployment_equals_deployed_solve(wing_path):
    """The wing under its weight: the last frame is the deployed network of ``jaxdeploy wing``."""
    sc, pr = wing_path
    _full_deployment(sc, pr, 6)


def test_euler_bifurcation_located_on_the_path(column_path):
    """Pinned-roller element of length L(V) under a dead load F: the straight state loses stability
    at F L^2 / B = pi^2. Before its bulge nucleates the element is uniform at B_tube and its length
    grows with the rising branch's axial stretch; F is chosen so that L crosses pi sqrt(B/F) there."""
    net, Bt, Lt, F, pr = column_path
    assert pr.ok
    assert len(pr.bifurcations) == 1
    b = pr.bifurcations[0]
    L = float(np.interp(b["volume"], pr.states.volume, pr.states.lengths[:, 0]))
    assert pr.states.stiff_share[np.searchsorted(pr.states.volume, b["volume"]), 0] == 0.0  # still uniform
    assert F * L**2 / Bt / math.pi**2 == pytest.approx(1.0, abs=6e-3)  # discrete: O(n^-2), -3.2e-3 at n=16
    assert b["mode"]["dominant_element"] == "c" and b["branch"] in ("+", "-")
    # the branch followed is the buckled elastica: amplitude a = 2 k sqrt(B/F), L sqrt(F/B) = 2 K(k)
    i = b["frames"][1]
    assert pr.stable[i] and pr.states.stiff_share[i * 10, 0] == 0.0
    Li = pr.lengths[i, 0]
    k = brentq(lambda k: 2 * ellipk(k * k) - Li * math.sqrt(F / Bt), 1e-9, 0.999)
    a = float(np.max(np.abs(pr.nodes[i, 0, :, 1])))
    # 3 % at n = 16: near threshold a ~ sqrt(L - L_c), and the discrete L_c is 1.6e-3 long
    assert a == pytest.approx(2 * k * math.sqrt(Bt / F), rel=0.05)


def test_path_compiles_once_per_topology(column_path, count_compiles):
    """After one path of a topology, another (new load, new volumes, every frame a new model)
    compiles nothing: lengths, pressures and the profile are leaves of one compiled solve."""
    net, Bt, Lt, F, _ = column_path
    with count_compiles() as c:
        pr = deployment_path(column(0.5 * F), net, frames=12, n_segments=16, inflation_steps=110, v_end=3e-5)
    assert pr.info["solves"] >= 3
    assert c["n"] == 0


def test_path_invalid_inputs():
    sc = column(0.1)
    with pytest.raises(ValueError, match="frames"):
        deployment_path(sc, frames=1)
    with pytest.raises(ValueError, match="nucleation"):
        deployment_path(sc, nucleation="middle")
    with pytest.raises(ValueError, match="one inflatable per scene element"):
        deployment_path(wing_scene(), network_for_scene(sc))
