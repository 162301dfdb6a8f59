"""Uniform inflation of a thin-walled tube: end conditions, pressures, extrema."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxdeploy.physics.materials import Gent, MooneyRivlin, NeoHookean, stress_derivatives
from jaxdeploy.physics.tube import (
    Tube,
    axial_stretch,
    extrema,
    pressure,
    pressure_scale,
    pressure_slope,
    stretch_limit,
    volume,
    volume_scale,
)

L1 = jnp.array([1.05, 1.4, 2.0, 3.5, 5.0])


def test_closed_end_closed_form_for_i1_materials():
    tube = Tube(material=Gent(1.0, 97.2))
    l2 = jax.vmap(lambda x: axial_stretch(tube, x))(L1)
    expected = jnp.sqrt((L1**2 + jnp.sqrt(L1**4 + 8 / L1**2)) / 4)
    np.testing.assert_allclose(l2, expected, rtol=1e-15)
    # ... and it satisfies the closed-end axial balance 2 l2 W_2 = l1 W_1.
    w1, w2 = jax.vmap(lambda a, b: stress_derivatives(tube.material, a, b))(L1, l2)
    np.testing.assert_allclose(2 * l2 * w2, L1 * w1, rtol=1e-13)


def test_closed_end_newton_for_mooney_rivlin():
    tube = Tube(material=MooneyRivlin(0.4, 0.1))
    for l1 in [1.1, 1.8, 3.0]:
        l2 = axial_stretch(tube, l1)
        w1, w2 = stress_derivatives(tube.material, l1, l2)
        assert float(2 * l2 * w2) == pytest.approx(float(l1 * w1), rel=1e-11)


def test_zero_axial_force_and_fixed_stretch():
    free = Tube(material=NeoHookean(), end_condition="zero_axial_force")
    np.testing.assert_allclose(jax.vmap(lambda x: axial_stretch(free, x))(L1), L1**-0.5, rtol=1e-15)
    mr = Tube(material=MooneyRivlin(0.4, 0.1), end_condition="zero_axial_force")
    assert float(stress_derivatives(mr.material, 1.7, axial_stretch(mr, 1.7))[1]) == pytest.approx(0.0, abs=1e-11)
    fixed = Tube(material=NeoHookean(), end_condition="fixed_stretch", axial_stretch=1.3)
    assert float(axial_stretch(fixed, 2.0)) == 1.3
    # Monotone pressure under these end conditions (docs/theory/materials-and-tubes.md): no bulging at all.
    for tube in (Tube(material=Gent(1.0, 97.2), end_condition="zero_axial_force"), fixed):
        e = extrema(tube)
        assert not bool(e.has_peak)


def test_laplace_law_in_si_units():
    mu, H, R = 4e5, 0.3e-3, 3.7e-3
    tube = Tube(radius=R, thickness=H, length=0.1, material=Gent(mu, 97.2))
    l1 = 1.5
    l2 = float(axial_stretch(tube, l1))
    w1 = float(stress_derivatives(tube.material, l1, l2)[0])
    p_si = float(pressure(tube, l1) * pressure_scale(tube))
    assert p_si == pytest.approx(H * w1 / (R * l1 * l2), rel=1e-13)
    assert float(volume(tube, l1) * volume_scale(tube)) == pytest.approx(np.pi * R**2 * 0.1 * l1**2 * l2, rel=1e-13)


def test_peak_is_a_root_of_the_slope_to_float64_precision():
    tube = Tube(material=Gent(1.0, 97.2))
    e = extrema(tube)
    assert bool(e.has_peak) and bool(e.has_valley) and bool(e.converged)
    assert abs(float(pressure_slope(tube, e.lambda_peak))) < 1e-12
    assert abs(float(pressure_slope(tube, e.lambda_valley))) < 1e-12
    # a maximum then a minimum
    assert float(jax.grad(pressure_slope, argnums=1)(tube, e.lambda_peak)) < 0
    assert float(jax.grad(pressure_slope, argnums=1)(tube, e.lambda_valley)) > 0
    # independent check with scipy on a dense grid + bounded minimisation
    from scipy.optimize import minimize_scalar

    r = minimize_scalar(lambda x: -float(pressure(tube, x)), bounds=(1.2, 2.2), method="bounded", options={"xatol": 1e-10})
    assert float(e.lambda_peak) == pytest.approx(r.x, abs=1e-7)
    assert float(e.p_peak) == pytest.approx(-r.fun, rel=1e-13)


def test_neo_hookean_has_a_peak_and_decays():
    tube = Tube(material=NeoHookean())
    e = extrema(tube)
    assert bool(e.has_peak) and not bool(e.has_valley)
    assert float(pressure(tube, 20.0)) < 0.1 * float(e.p_peak)


def test_stretch_limit_is_gent_locking():
    tube = Tube(material=Gent(1.0, 50.0))
    lock = float(stretch_limit(tube))
    l2 = float(axial_stretch(tube, lock))
    assert lock**2 + l2**2 + (lock * l2) ** -2 == pytest.approx(53.0, rel=1e-12)
    assert np.isfinite(float(pressure(tube, lock * (1 - 1e-9))))


def test_uniform_path_branches_follow_the_slope():
    from jaxdeploy.physics.tube import FALLING, RISING, STIFFENING, uniform_path

    tube = Tube(material=Gent(1.0, 97.2))
    path = uniform_path(tube, 7.0, n=200)
    slope = np.asarray(jax.vmap(lambda x: pressure_slope(tube, x))(path["l1"]))
    branch = np.asarray(path["branch"])
    assert set(branch.tolist()) == {RISING, FALLING, STIFFENING}
    assert np.all(slope[branch == FALLING] < 0)
    assert np.all(slope[(branch != FALLING)][1:] > 0)
    np.testing.assert_allclose(path["v"], path["l1"] ** 2 * path["l2"], rtol=1e-15)
