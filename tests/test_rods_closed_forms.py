"""Discrete rods against closed forms: cantilever, Euler load, pinned elastica, 3-point bending, order 2."""

import numpy as np
import pytest
from scipy.integrate import solve_bvp

from jaxdeploy.rods.planar.discrete import assemble, point_positions, split_state
from jaxdeploy.rods.continuum import elastica_closed_form
from jaxdeploy.rods.scenes import (cantilever_scene, chord_amplitude, pinned_elastica,
                              pinned_elastica_scene, solve_pinned_elastica)
from jaxdeploy.rods.scenes.three_point import midspan_deflection, three_point_bending_scene
from jaxdeploy.rods.planar.solve import perturb, solve

N = 32


def tip(model, eq):
    q = split_state(model, eq.y)[0]
    return np.asarray(point_positions(model, q, [("rod", 1.0)])[0])


def test_cantilever_small_deflection():
    L, B, F = 0.5, 2e-3, 1e-6
    m = assemble(cantilever_scene((0.0, -F), L, B), N)
    eq = solve(m)
    assert bool(eq.converged) and bool(eq.stable)
    delta = -tip(m, eq)[1]
    assert delta == pytest.approx(F * L**3 / (3 * B), rel=2e-3)


def _bvp_cantilever(load, L=1.0, B=1.0):
    """High-accuracy reference: theta' = m/B, m' = -(cos th Fy - sin th Fx), theta(0)=0, m(L)=0."""
    Fx, Fy = load

    def f(s, y):
        th, mo, x, yy = y
        return np.vstack([mo / B, -(np.cos(th) * Fy - np.sin(th) * Fx), np.cos(th), np.sin(th)])

    def bc(ya, yb):
        return np.array([ya[0], yb[1], ya[2], ya[3]])

    s = np.linspace(0, L, 200)
    y0 = np.vstack([np.zeros_like(s), np.zeros_like(s), s, np.zeros_like(s)])
    sol = solve_bvp(f, bc, s, y0, tol=1e-10, max_nodes=100000)
    assert sol.success
    return sol.y[2, -1], sol.y[3, -1]


def test_cantilever_large_deflection_and_order():
    load = (0.0, -3.0)  # F L^2 / B = 3: tip rotation ~ 60 degrees
    ref = np.array(_bvp_cantilever(load))
    errs = []
    for n in (N, 2 * N):
        m = assemble(cantilever_scene(load), n)
        eq = solve(m)
        assert bool(eq.converged)
        errs.append(np.linalg.norm(tip(m, eq) - ref))
    assert errs[1] < 1e-3
    assert np.log2(errs[0] / errs[1]) == pytest.approx(2.0, abs=0.3)


@pytest.fixture(scope="module")
def euler():
    return [solve(assemble(pinned_elastica_scene(f * np.pi**2), N)) for f in (0.98, 1.02)]


def test_euler_load_stability_changes_sign(euler):
    below, above = euler
    assert bool(below.converged) and bool(above.converged)
    assert float(below.min_eigenvalue) > 0 and bool(below.stable)
    assert float(above.min_eigenvalue) < 0 and not bool(above.stable)
    # straight branch: zero amplitude
    assert float(chord_amplitude(above.nodes[0])) < 1e-12


def test_branch_switch_by_mode_picks_side(euler):
    above = euler[1]
    m = assemble(pinned_elastica_scene(1.02 * np.pi**2), N)
    up = solve(m, perturb(m, above, 0.2))
    down = solve(m, perturb(m, above, -0.2))
    assert bool(up.converged) and bool(up.stable) and bool(down.converged)
    ymid_up, ymid_down = float(up.nodes[0, N // 2, 1]), float(down.nodes[0, N // 2, 1])
    assert ymid_up * ymid_down < 0 and ymid_up == pytest.approx(-ymid_down, rel=1e-8)
    a = elastica_closed_form(1.0, 1.0, end_slope=2 * np.arcsin(np.sqrt(2 * 0.02))).amplitude  # asymptotic k
    assert abs(ymid_up) == pytest.approx(a, rel=0.05)


@pytest.mark.parametrize("slope_deg", [30, 90, 120, 150])
def test_post_buckled_pinned_elastica(slope_deg):
    slope = np.deg2rad(slope_deg)
    cf = elastica_closed_form(1.0, 1.0, end_slope=slope)
    F, d, a = cf.force, cf.chord, cf.amplitude
    m, g = pinned_elastica(N, end_slope=slope)
    amp, eq = solve_pinned_elastica(m, g, stability=True)
    assert bool(eq.converged)
    # under a dead end load the first mode is stable while the chord is positive; once the
    # ends cross (theta0 > 130.7 deg, d < 0) the verdict (and a constrained energy descent
    # along the mode) says unstable
    assert bool(eq.stable) == (d > 0)
    nodes = np.asarray(eq.nodes[0])
    theta = np.asarray(eq.y[:N])
    tol = 4.0 / N**2
    assert float(amp) == pytest.approx(a, abs=tol)
    assert nodes[-1, 0] - nodes[0, 0] == pytest.approx(d, abs=tol)
    assert abs(theta[0]) == pytest.approx(slope, abs=2 * tol)


@pytest.mark.slow
def test_convergence_order_two():
    slope = 1.0
    a = elastica_closed_form(1.0, 1.0, end_slope=slope).amplitude
    errs = []
    for n in (8, 16, 32):
        m, g = pinned_elastica(n, end_slope=slope)
        amp, eq = solve_pinned_elastica(m, g, stability=True)
        assert bool(eq.converged)
        errs.append(abs(float(amp) - a))
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(np.abs(orders - 2.0) < 0.15), orders


def test_three_point_bending_small_deflection_and_softening():
    """F = 48 B delta / L^3 (L: span) at small load; the beam sliding over the supports softens."""
    L, P = 0.14, 5e4
    m = assemble(three_point_bending_scene(1e-5, P, L), N)
    B = float(m.scene.stiffness()[0])
    eq = solve(m)
    assert bool(eq.converged) and bool(eq.stable)
    assert float(midspan_deflection(eq)) == pytest.approx(1e-5 * L**3 / (48 * B), rel=4 / N**2)
    F = 48 * B * 0.1 / L**2  # linear-law force for delta = 0.1 L
    big = solve(m.with_scene(three_point_bending_scene(F, P, L)), eq)
    assert bool(big.converged)
    assert float(midspan_deflection(big)) > 0.1 * L * 1.03  # softer than the linear law
