"""Continuum (shooting) reference solver: closed forms, small-deflection laws, gradients, networks, errors.

All solves share one tight configuration so that each scene compiles once for the whole module.
"""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxdeploy as jd
from jaxdeploy.rods import continuum as c
from jaxdeploy.rods.continuum import _shooting

B, L = 2.0, 1.5  # N m^2, m
F_EULER = math.pi**2 * B / L**2
CFG = c.ShootingConfig(rtol=1e-12, atol=1e-14, newton_rtol=1e-11, newton_atol=1e-11)


def _chord(B_, L_, d):
    return c.solve_elastica_chord(B_, L_, d, config=CFG)


def _fd(f, x, h):
    return (f(x + h) - f(x - h)) / (2.0 * h)


# ----------------------------------------------------------------- closed forms (elliptic integrals)


@pytest.mark.parametrize("ratio", [0.95, 0.6, 0.2, -0.3, -0.6])
def test_pinned_chord_matches_elliptic_closed_form(ratio):
    res = _chord(B, L, ratio * L)
    cf = c.elastica_closed_form(B, L, chord=ratio * L)
    assert bool(res.converged) and float(res.residual) < 1e-10
    # L sqrt(F/B) = 2K(k): compressive force F = -n_x
    assert abs(-float(res.start_state[0, 3]) / cf.force - 1.0) < 1e-8
    # amplitude a = k L / K(k), also the maximum of y (first mode, symmetric)
    assert abs(float(c.midspan_amplitude(res)) - cf.amplitude) / L < 1e-8
    assert abs(float(jnp.max(res.y)) - cf.amplitude) / L < 1e-8
    # end slope theta0 = 2 arcsin k, antisymmetric end slopes, torque-free ends
    assert abs(float(res.start_state[0, 2]) - cf.theta0) < 1e-8
    assert abs(float(res.end_state[0, 2]) + cf.theta0) < 1e-8
    assert abs(float(res.end_state[0, 5])) < 1e-8 * B / L


@pytest.mark.slow
@pytest.mark.parametrize("mode, direction", [(2, 1.0), (3, 1.0), (1, -1.0)])
def test_guess_selects_mode_and_side(mode, direction):
    # mode n: n half-waves, each a first-mode elastica of length L/n and chord d/n (force n^2 times)
    res = c.solve_elastica_chord(B, L, 0.6 * L, mode=mode, direction=direction, config=CFG)
    cf = c.elastica_closed_form(B, L / mode, chord=0.6 * L / mode)
    assert abs(-float(res.start_state[0, 3]) / cf.force - 1.0) < 1e-8
    assert abs(float(jnp.max(jnp.abs(res.y))) - cf.amplitude) / L < 1e-8
    assert np.sign(float(res.start_state[0, 2])) == direction


@pytest.mark.parametrize("load_ratio", [1.05, 1.6, 3.0])
def test_pinned_force_matches_elliptic_closed_form(load_ratio):
    F = load_ratio * F_EULER
    res = c.solve_elastica_force(B, L, F, config=CFG)
    cf = c.elastica_closed_form(B, L, force=F)
    assert bool(res.converged)
    assert abs(float(res.end_state[0, 0]) - cf.chord) / L < 1e-8  # d = L (2E/K - 1)
    assert abs(float(c.midspan_amplitude(res)) - cf.amplitude) / L < 1e-8
    assert abs(float(res.end_state[0, 1])) < 1e-10 * L  # roller stays on y = 0


def test_closed_form_helper_is_consistent():
    cf = c.elastica_closed_form(B, L, chord=0.4 * L)
    back = c.elastica_closed_form(B, L, force=cf.force)
    assert back.chord == pytest.approx(0.4 * L, rel=1e-12)
    assert cf.amplitude == pytest.approx(2.0 * cf.k * math.sqrt(B / cf.force), rel=1e-12)  # a = 2 k sqrt(B/F)


def test_below_buckling_load_rod_stays_straight_without_nan():
    res = c.solve_elastica_force(B, L, 0.5 * F_EULER, config=CFG)
    assert bool(res.converged)
    leaves = jax.tree_util.tree_leaves(res)
    assert all(bool(jnp.all(jnp.isfinite(x))) for x in leaves)
    assert float(jnp.max(jnp.abs(res.y))) < 1e-14
    np.testing.assert_allclose(res.x[0], res.s[0], atol=1e-13)


# ----------------------------------------------------------------- cantilever


def test_cantilever_small_deflection_tip_force():
    P = 1e-5 * B / L**2  # P L^2 / B = 1e-5: nonlinear corrections ~ 1e-10 relative
    res = c.solve_cantilever(B, L, (0.0, -P), config=CFG)
    assert bool(res.converged)
    assert float(res.end_state[0, 1]) / (-P * L**3 / (3 * B)) == pytest.approx(1.0, abs=1e-6)  # P L^3 / (3B)
    assert float(res.end_state[0, 2]) / (-P * L**2 / (2 * B)) == pytest.approx(1.0, abs=1e-6)  # P L^2 / (2B)
    assert float(res.start_state[0, 5]) == pytest.approx(-P * L, rel=1e-6)  # root moment -P L


def test_cantilever_uniform_load_and_natural_curvature():
    q = 1e-5 * B / L**3
    res = c.solve_cantilever(B, L, load=(0.0, -q), config=CFG)
    assert float(res.end_state[0, 1]) / (-q * L**4 / (8 * B)) == pytest.approx(1.0, abs=1e-6)  # q L^4 / (8B)
    k0 = 1.3
    arc = c.solve_cantilever(B, L, kappa0=k0, config=CFG)  # unloaded: a circular arc of curvature kappa0
    s = arc.s[0]
    np.testing.assert_allclose(arc.theta[0], k0 * s, atol=1e-10)
    np.testing.assert_allclose(arc.x[0], jnp.sin(k0 * s) / k0, atol=1e-10)
    np.testing.assert_allclose(arc.y[0], (1 - jnp.cos(k0 * s)) / k0, atol=1e-10)


def _cantilever_tip(p):
    """Tip position ``(x, y)`` [m] of a cantilever, ``p = (B, L, F_x, F_y)``."""
    return c.solve_cantilever(p[0], p[1], (p[2], p[3]), config=CFG).end_state[0, :2]


def test_straight_cantilever_values_and_gradients_are_finite():
    p = jnp.array([B, L, 0.0, 0.0])
    assert float(_cantilever_tip(p)[1]) == 0.0
    J = jax.jacfwd(_cantilever_tip)(p)
    assert bool(jnp.all(jnp.isfinite(J)))
    assert float(J[1, 3]) == pytest.approx(L**3 / (3 * B), rel=1e-10)  # linear theory is exact at P = 0
    assert float(J[0, 1]) == pytest.approx(1.0, rel=1e-12)  # dx_tip/dL of the straight rod
    assert abs(float(J[1, 0])) < 1e-14 and abs(float(J[1, 1])) < 1e-14


# ----------------------------------------------------------------- gradients vs central differences


def _chord_outputs(p):
    """Mid-span amplitude [m] and compressive end force [N] of the pinned elastica, ``p = (B, L, d)``."""
    res = _chord(p[0], p[1], p[2])
    return jnp.stack([c.midspan_amplitude(res), -res.start_state[0, 3]])


@pytest.mark.slow  # 24 s: test_jacfwd_cantilever_large_deflection_vs_fd checks the continuum's gradients by default
def test_grad_chord_scene_wrt_stiffness_length_and_chord():
    p = jnp.array([B, L, 0.7 * L])
    J = jax.jacrev(_chord_outputs)(p)  # reverse mode (jax.grad of each output)
    for j in range(3):
        h = 1e-4 * float(p[j])
        e = jnp.zeros(3).at[j].set(h)
        fd = (_chord_outputs(p + e) - _chord_outputs(p - e)) / (2 * h)
        np.testing.assert_allclose(J[:, j], fd, rtol=1e-6, atol=1e-7)  # atol: FD noise on dA/dB = 0
    # F = (2K/L)^2 B: at fixed chord the force is linear in B and the shape does not depend on B
    F = float(_chord_outputs(p)[1])
    assert float(J[1, 0]) == pytest.approx(F / B, rel=1e-10)
    assert abs(float(J[0, 0])) < 1e-12
    # and against the closed form differentiated by central differences (scipy, exact to 1e-15)
    cf = lambda d: c.elastica_closed_form(B, L, chord=d).amplitude  # noqa: E731
    assert float(J[0, 2]) == pytest.approx(_fd(cf, 0.7 * L, 1e-5), rel=1e-6)


def test_jacfwd_cantilever_large_deflection_vs_fd():
    p = jnp.array([B, L, 0.3, -2.0 * B / L**2])  # P L^2 / B = 2: far from linear theory
    J = jax.jacfwd(_cantilever_tip)(p)
    for j in range(4):
        h = 1e-4 * max(abs(float(p[j])), 1.0)
        e = jnp.zeros(4).at[j].set(h)
        fd = (_cantilever_tip(p + e) - _cantilever_tip(p - e)) / (2 * h)
        np.testing.assert_allclose(J[:, j], fd, rtol=1e-6, atol=1e-8 * L)


@pytest.mark.slow
def test_jacrev_matches_jacfwd_cantilever():
    p = jnp.array([B, L, 0.3, -2.0 * B / L**2])
    np.testing.assert_allclose(jax.jacrev(_cantilever_tip)(p), jax.jacfwd(_cantilever_tip)(p), rtol=1e-9, atol=1e-12)


# ----------------------------------------------------------------- networks


def _clamp_root(L_, end):
    return c.ShootingElement(B=B, L=L_, start=c.clamped((0.0, 0.0), 0.0), end=end)




def test_two_element_chain_equals_single_cantilever():
    F = (0.5, -1.5 * B / L**2)
    single = c.solve_cantilever(B, L, F, config=CFG)
    a, b = 0.4 * L, 0.6 * L
    els = [_clamp_root(a, c.free()), c.ShootingElement(B=B, L=b, end=c.free(F), parent=0)]
    res = c.solve_network(els, config=CFG)
    assert bool(res.converged)
    np.testing.assert_allclose(res.end_state[1, :3], single.end_state[0, :3], atol=1e-10)


def test_tree_global_equilibrium_and_pinned_child():
    F1, F2 = (0.2, 0.8), (-0.5, -0.3)
    th = math.atan2(F2[1], F2[0])
    els = [
        _clamp_root(0.5 * L, c.free()),
        c.ShootingElement(B=B, L=0.7 * L, end=c.free(F1), parent=0, joint_angle=0.6),
        # a pinned joint's joint_angle only seeds the guess: near the force direction, the tension branch
        c.ShootingElement(B=0.5 * B, L=0.4 * L, end=c.free(F2), parent=0, joint="pinned", joint_angle=th + 0.3),
    ]
    guess = c.straight_guess(els)
    np.testing.assert_allclose(guess[0, 3:5], np.add(F1, F2))  # statics of the straight guess
    res = c.solve_network(els, config=CFG)
    assert bool(res.converged)
    # root force carries both tip loads; root moment balances their moments about the clamp
    np.testing.assert_allclose(res.start_state[0, 3:5], np.add(F1, F2), atol=1e-10)
    r1, r2 = res.end_state[1, :2], res.end_state[2, :2]
    moment = r1[0] * F1[1] - r1[1] * F1[0] + r2[0] * F2[1] - r2[1] * F2[0]
    assert float(res.start_state[0, 5]) == pytest.approx(float(moment), abs=1e-10)
    # the pinned child is a two-force member: straight, along its tip force, torque free
    np.testing.assert_allclose(res.theta[2], th, atol=1e-9)
    assert abs(float(res.start_state[2, 5])) < 1e-12
    # rigid child: its start angle is the parent's end angle + joint_angle
    assert float(res.start_state[1, 2]) == pytest.approx(float(res.end_state[0, 2]) + 0.6, abs=1e-12)


@pytest.mark.slow
def test_grad_through_network():
    def tip_x(Bc):
        els = [_clamp_root(0.5 * L, c.free()), c.ShootingElement(B=Bc, L=0.5 * L, end=c.free((0.0, -1.0)), parent=0)]
        return c.solve_network(els, config=CFG).end_state[1, 0]

    g = jax.grad(tip_x)(B)
    assert float(g) == pytest.approx(float(_fd(tip_x, B, 1e-4)), rel=1e-6)


# ----------------------------------------------------------------- compilation, failure reporting


def test_new_values_do_not_recompile():
    _chord(B, L, 0.5 * L)
    before = _shooting._solve._cached._cache_size()
    _chord(1.1 * B, 0.9 * L, 0.3 * L)
    _chord(B, L, 0.8 * L)
    assert _shooting._solve._cached._cache_size() == before


def test_unconverged_is_reported_never_silent():
    # a deep loop (chord -0.95 L) is out of the default guess's reach: Newton fails, and says so
    res = c.solve_elastica_chord(B, L, -0.95 * L, config=CFG)  # throw=False is the default
    assert not bool(res.converged)
    assert not bool(res.result == jd.RESULTS.successful)
    with pytest.raises(Exception, match="did not converge"):
        jax.block_until_ready(c.solve_elastica_chord(B, L, -0.95 * L, config=CFG, throw=True))


@pytest.mark.slow
def test_ode_step_cap_is_reported():
    res = c.solve_elastica_chord(B, L, 0.5 * L, config=c.ShootingConfig(max_steps=2), throw=False)
    assert not bool(res.converged) and not math.isfinite(float(res.residual))


# ----------------------------------------------------------------- eager input validation


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(B=0.0, L=L, chord=0.5), "B must be > 0"),
        (dict(B=-1.0, L=L, chord=0.5), "B must be > 0"),
        (dict(B=B, L=0.0, chord=0.5), "L must be > 0"),
        (dict(B=B, L=-2.0, chord=0.5), "L must be > 0"),
        (dict(B=B, L=L, chord=L), "chord must lie in"),
        (dict(B=B, L=L, chord=2 * L), "chord must lie in"),
        (dict(B=B, L=L, chord=-L), "chord must lie in"),
        (dict(B=B, L=L, chord=0.0), "chord must be != 0"),
        (dict(B=B, L=L, chord=float("nan")), "chord must be finite"),
        (dict(B=float("inf"), L=L, chord=0.5), "B must be finite"),
    ],
)
def test_chord_scene_rejects_bad_input(kwargs, match):
    with pytest.raises(ValueError, match=match):
        c.solve_elastica_chord(**kwargs)


def test_network_and_config_reject_bad_input():
    root = _clamp_root(L, c.free())
    with pytest.raises(ValueError, match="guess must have shape"):
        c.solve_network([root], jnp.zeros((2, 6)))
    with pytest.raises(ValueError, match="fractions must lie in"):
        c.solve_network([root], jnp.zeros((1, 6)), fractions=[0.0, 1.5])
    with pytest.raises(ValueError, match="fractions must be non-decreasing"):
        c.solve_network([root], jnp.zeros((1, 6)), fractions=[0.5, 0.2])
    with pytest.raises(ValueError, match="parent must be an index"):
        c.topology([root, c.ShootingElement(B=B, L=L, end=c.free(), parent=3)])
    with pytest.raises(ValueError, match="must impose x"):
        c.topology([c.ShootingElement(B=B, L=L, start=c.free(), end=c.roller())])
    with pytest.raises(ValueError, match="start must be an EndCondition"):
        c.ShootingElement(B=B, L=L, end=c.free())
    with pytest.raises(ValueError, match="start must be None"):
        c.ShootingElement(B=B, L=L, start=c.pinned(), end=c.free(), parent=0)
    with pytest.raises(ValueError, match="joint must be one of"):
        c.ShootingElement(B=B, L=L, end=c.free(), parent=0, joint="welded")
    with pytest.raises(ValueError, match="load must have shape"):
        c.ShootingElement(B=B, L=L, start=c.pinned(), end=c.free(), load=(1.0, 2.0, 3.0))
    with pytest.raises(ValueError, match="solver must be one of"):
        c.ShootingConfig(solver="euler")
    with pytest.raises(ValueError, match="rtol must lie in"):
        c.ShootingConfig(rtol=0.0)
    with pytest.raises(ValueError, match="max_steps must be an integer"):
        c.ShootingConfig(max_steps=0)
    with pytest.raises(ValueError, match="position must have shape"):
        c.pinned((0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="force must be > pi"):
        c.elastica_closed_form(B, L, force=0.5 * F_EULER)


@pytest.mark.slow
def test_float32_defaults_converge():
    """float32 (x64 off, in a fresh interpreter): the precision's default tolerances converge."""
    import subprocess
    import sys

    code = (
        "import jax; from jaxdeploy.rods import continuum as c\n"
        "r = c.solve_elastica_chord(2.0, 1.5, 0.75)\n"
        "cf = c.elastica_closed_form(2.0, 1.5, chord=0.75)\n"
        "assert r.y.dtype == 'float32' and bool(r.converged)\n"
        "assert abs(float(c.midspan_amplitude(r)) - cf.amplitude) < 1e-5, float(c.midspan_amplitude(r)) - cf.amplitude\n"
    )
    import os

    env = {k: v for k, v in os.environ.items() if k != "JAX_ENABLE_X64"}
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env["PYTHONPATH"] = os.pathsep.join([root] + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else []))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
