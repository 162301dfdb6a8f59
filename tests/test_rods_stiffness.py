"""B_eq(P) laws and the three-point-bending fit (F = 48 B delta / L^3)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxdeploy.rods.core.stiffness import (ConstantStiffness, LinearStiffness, ModulusScaled, fit_three_point_bending,
                                 law_from_dict, law_to_dict, three_point_bending_stiffness)


def test_linear_law_values_and_zero():
    law = LinearStiffness(offset=-2e-4, slope=1e-8)
    assert float(law(1e5)) == pytest.approx(-2e-4 + 1e-3)
    assert float(law.zero_pressure()) == pytest.approx(2e4)
    assert float(jax.grad(lambda p: law(p))(3.0)) == pytest.approx(1e-8)
    assert np.isneginf(float(LinearStiffness(1.0, 0.0).zero_pressure()))


def test_law_vmap_and_json_roundtrip():
    law = LinearStiffness(1e-4, 2e-9)
    P = jnp.linspace(0, 1e5, 5)
    np.testing.assert_allclose(jax.vmap(law)(P), 1e-4 + 2e-9 * P)
    back = law_from_dict(law_to_dict(law))
    assert isinstance(back, LinearStiffness) and float(back.slope) == pytest.approx(2e-9)
    assert float(law_from_dict({"kind": "constant", "value": 3.0})(7.0)) == 3.0


def test_a_stiffer_latex_scales_the_offset_not_the_pressure_stiffening():
    # B(P; s mu) = s B(P / s; mu): a linear law b0 + b P becomes s b0 + b P, a constant one s B
    s, P = 1.3, jnp.linspace(0.0, 2e5, 4)
    law = ModulusScaled(LinearStiffness(1e-4, 1e-8), s)
    np.testing.assert_allclose(jax.vmap(law)(P), s * 1e-4 + 1e-8 * P, rtol=1e-14)
    assert float(law.zero_pressure()) == pytest.approx(-s * 1e4, rel=1e-14)
    assert float(ModulusScaled(ConstantStiffness(2.0), s)(5.0)) == pytest.approx(2.6, rel=1e-15)
    assert float(jax.grad(lambda f: ModulusScaled(LinearStiffness(1e-4, 1e-8), f)(1e5))(s)) == pytest.approx(1e-4)
    with pytest.raises(ValueError, match="ModulusScaled.factor must be > 0"):
        ModulusScaled(LinearStiffness(1e-4, 1e-8), 0.0)
    with pytest.raises(ValueError, match="law must be a stiffness law"):
        ModulusScaled(1.0, 2.0)
    with pytest.raises(ValueError, match="not registered"):
        law_to_dict(law)


def test_three_point_law_inverts():
    L, B, F = 0.175, 2e-3, 0.05
    delta = F * L**3 / (48 * B)
    assert float(three_point_bending_stiffness(L, F, delta)) == pytest.approx(B)


def test_fit_recovers_linear_law_with_uncertainties():
    rng = np.random.default_rng(0)
    L = 0.175
    P = np.array([20e3, 40e3, 60e3, 80e3, 100e3])
    B_true = 1e-4 + 2e-8 * P
    defl, force = [], []
    for b in B_true:
        d = np.linspace(0, 0.1 * L, 30)
        f = 48 * b * d / L**3 * (1 - 0.5 * (d / L) ** 2)  # softening outside the fit range
        defl.append(d)
        force.append(f * (1 + 1e-3 * rng.standard_normal(d.shape)))
    fit = fit_three_point_bending(L, P, defl, force, max_deflection_ratio=0.02)
    assert float(fit.law.slope) == pytest.approx(2e-8, rel=5e-3)
    assert float(fit.law.offset) == pytest.approx(1e-4, rel=5e-2)
    assert 0 < fit.slope_std < 1e-2 * 2e-8 * 10 and fit.offset_std > 0
    np.testing.assert_allclose(fit.stiffness, B_true, rtol=2e-3)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(span=-1.0), "span"),
        (dict(pressures=[1.0]), "at least 2"),
        (dict(max_deflection_ratio=2.0), "max_deflection_ratio"),
    ],
)
def test_fit_bad_input(kwargs, match):
    base = dict(span=0.1, pressures=[1.0, 2.0], deflections=[[0, 1e-4, 2e-4]] * 2, forces=[[0, 1, 2]] * 2)
    base.update(kwargs)
    with pytest.raises(ValueError, match=match):
        fit_three_point_bending(**base)


def test_bad_laws():
    with pytest.raises(ValueError, match="ConstantStiffness.value"):
        ConstantStiffness(0.0)
    with pytest.raises(ValueError, match="kind"):
        law_from_dict({"kind": "cubic"})
    with pytest.raises(ValueError, match="missing"):
        law_from_dict({"kind": "linear", "offset": 1.0})
