"""Strain energies: limits, invariants, autodiff stresses against closed forms."""

import jax.numpy as jnp
import numpy as np
import pytest

from jaxdeploy.physics.materials import Gent, MooneyRivlin, NeoHookean, Ogden, invariants, latex, stress_derivatives

STRETCHES = [(1.0, 1.0), (1.7, 1.2), (3.0, 2.1), (0.8, 1.4)]


@pytest.mark.parametrize("l1,l2", STRETCHES)
def test_gent_tends_to_neo_hookean(l1, l2):
    nh = NeoHookean(2.0).energy(l1, l2)
    assert float(Gent(2.0, 1e9).energy(l1, l2)) == pytest.approx(float(nh), rel=1e-7)


@pytest.mark.parametrize("l1,l2", STRETCHES)
def test_one_term_ogden_alpha2_is_neo_hookean(l1, l2):
    assert float(Ogden((1.5,), (2.0,)).energy(l1, l2)) == pytest.approx(float(NeoHookean(1.5).energy(l1, l2)), rel=1e-13)


@pytest.mark.parametrize("l1,l2", STRETCHES)
def test_mooney_rivlin_closed_form(l1, l2):
    i1, i2 = invariants(l1, l2)
    l3 = 1 / (l1 * l2)
    assert float(i1) == pytest.approx(l1**2 + l2**2 + l3**2, rel=1e-14)
    assert float(i2) == pytest.approx((l1 * l2) ** 2 + (l2 * l3) ** 2 + (l1 * l3) ** 2, rel=1e-14)
    mr = MooneyRivlin(0.3, 0.1)
    assert float(mr.energy(l1, l2)) == pytest.approx(0.3 * (float(i1) - 3) + 0.1 * (float(i2) - 3), rel=1e-13)


def test_small_strain_shear_moduli():
    assert float(MooneyRivlin(0.3, 0.1).mu) == pytest.approx(0.8)
    assert float(Ogden((1.0, -0.1), (2.0, -2.0)).mu) == pytest.approx(1.1)
    assert float(latex(5e5).mu) == 5e5
    assert float(Gent(1.0, 10.0).i1_limit) == 13.0
    assert NeoHookean().i1_limit == jnp.inf


@pytest.mark.parametrize("mat", [Gent(1.3, 40.0), NeoHookean(0.7), MooneyRivlin(0.4, 0.05), Ogden((1.0, 0.02), (1.8, 5.0))])
def test_stress_derivatives_match_finite_differences(mat):
    l1, l2, h = 1.9, 1.3, 1e-6
    w1, w2 = stress_derivatives(mat, l1, l2)
    fd1 = (mat.energy(l1 + h, l2) - mat.energy(l1 - h, l2)) / (2 * h)
    fd2 = (mat.energy(l1, l2 + h) - mat.energy(l1, l2 - h)) / (2 * h)
    np.testing.assert_allclose([w1, w2], [fd1, fd2], rtol=1e-8)


def test_gent_stress_closed_form():
    # W_1 = mu (l1 - l1^-3 l2^-2) / (1 - (I1 - 3)/Jm) for Gent.
    mu, jm, l1, l2 = 2.0, 30.0, 2.2, 1.6
    i1 = l1**2 + l2**2 + (l1 * l2) ** -2
    expected = mu * (l1 - l1**-3 * l2**-2) / (1 - (i1 - 3) / jm)
    assert float(stress_derivatives(Gent(mu, jm), l1, l2)[0]) == pytest.approx(expected, rel=1e-13)
