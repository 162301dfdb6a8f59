"""Maxwell construction: equal g and equal areas, the paper's statements, shells, vmap, caching."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.integrate import quad

from jaxdeploy.physics.bulging import (
    BULGING,
    NO_PROPAGATION,
    SHELL_ACTIVE,
    SHELL_BELOW_PEAK,
    SHELL_INACTIVE,
    bulge,
    contact_axial_stretch,
    master_curve,
    maxwell,
)
from jaxdeploy.physics.materials import Gent, NeoHookean, latex, stress_derivatives
from jaxdeploy.physics.tube import Tube, axial_stretch, energy, pressure, volume
from scipy_reference import GentClosedTube

LATEX = Tube(material=latex())
RATIOS = jnp.array([1.3, 1.8, 2.0, 2.46, 3.0, 4.0, 5.0, 5.7, 6.5])


@pytest.fixture(scope="module")
def free_and_shells():
    return {m: maxwell(LATEX, RATIOS, shell_model=m) for m in ("sliding", "wall")}


def _g(tube, l1, l2, p):
    return float(energy(tube, l1, l2) - 0.5 * p * l1**2 * l2)


def test_free_phases_coexist_with_equal_g_and_equal_areas(free_and_shells):
    free, _ = free_and_shells["sliding"]
    assert int(free.regime) == BULGING and bool(free.converged)
    pp, lu, lb = float(free.p_prop), float(free.lambda_unbulged_hoop), float(free.lambda_bulge_hoop)
    assert float(pressure(LATEX, lu)) == pytest.approx(pp, abs=1e-12)
    assert float(pressure(LATEX, lb)) == pytest.approx(pp, abs=1e-12)
    gu = _g(LATEX, lu, float(axial_stretch(LATEX, lu)), pp)
    gb = _g(LATEX, lb, float(axial_stretch(LATEX, lb)), pp)
    assert abs(gu - gb) < 1e-10
    # Equal areas (Jones et al. 2023, Eq. 1), integrated independently with scipy's quad along the path.
    dv = jax.jit(jax.grad(lambda x: volume(LATEX, x)))
    p_of = jax.jit(lambda x: pressure(LATEX, x))
    integrand = lambda x: (float(p_of(x)) - pp) * float(dv(x))
    area = quad(integrand, lu, lb, epsabs=1e-13, epsrel=1e-13, limit=200)[0]
    assert abs(area) < 1e-10 * pp * (float(free.v_bulge) - float(free.v_unbulged))


def test_latex_calibration_reproduces_the_paper(free_and_shells):
    free, shells = free_and_shells["sliding"]
    # Free bulge hoop stretch ~5.8 (Jones et al. 2023: the shell never acts for R_s/R >~ 5.8).
    assert float(free.lambda_bulge_hoop) == pytest.approx(5.8, abs=0.02)
    drop = np.asarray(shells.drop)
    active = np.asarray(shells.regime) == SHELL_ACTIVE
    # Monotone: the drop falls as R_s/R decreases ...
    assert np.all(np.diff(drop[active]) > 0)
    # ... to about zero near R_s/R = 2 (under a tenth of the free drop), and to 0 at the peak stretch.
    i2 = list(np.asarray(RATIOS)).index(2.0)
    assert 0 < drop[i2] < 0.1 * float(free.drop)
    assert drop[0] == 0.0 and int(shells.regime[0]) == SHELL_BELOW_PEAK
    # Above the free bulge the shell never acts.
    assert int(shells.regime[-1]) == SHELL_INACTIVE and drop[-1] == pytest.approx(float(free.drop), abs=1e-15)


def test_against_independent_scipy_equal_area_construction(free_and_shells):
    ref = GentClosedTube(97.2)
    f = ref.maxwell_free()
    free, _ = free_and_shells["sliding"]
    assert float(free.p_prop) == pytest.approx(f["p_prop"], rel=1e-11)
    assert float(free.p_peak) == pytest.approx(f["p_peak"], rel=1e-13)
    for model in ("sliding", "wall"):
        _, shells = free_and_shells[model]
        for i in (2, 4, 6):
            expected = ref.maxwell_shell(float(RATIOS[i]), model, f)["p_prop"]
            assert float(shells.p_prop[i]) == pytest.approx(expected, rel=1e-10)


def test_sliding_shell_state_is_in_contact_and_axially_balanced(free_and_shells):
    _, shells = free_and_shells["sliding"]
    mat = LATEX.material
    for i in np.flatnonzero(np.asarray(shells.regime) == SHELL_ACTIVE):
        ls, l2, pp = float(RATIOS[i]), float(shells.lambda_bulge_axial[i]), float(shells.p_prop[i])
        w1, w2 = (float(x) for x in stress_derivatives(mat, ls, l2))
        assert 2 * w2 == pytest.approx(pp * ls**2, rel=1e-10)  # closed-end axial balance
        assert pp - w1 / (ls * l2) >= -1e-12  # contact pressure q >= 0: the shell pushes
        assert float(shells.lambda_bulge_hoop[i]) == ls


def test_wall_reading_gives_a_higher_plateau_than_sliding(free_and_shells):
    _, s = free_and_shells["sliding"]
    _, w = free_and_shells["wall"]
    active = np.asarray(s.regime) == SHELL_ACTIVE
    assert np.all(np.asarray(w.p_prop)[active] >= np.asarray(s.p_prop)[active] - 1e-14)
    # the wall reading's bulged phase is the uniform state at l1 = R_s/R
    i = 3
    assert float(w.lambda_bulge_axial[i]) == pytest.approx(float(axial_stretch(LATEX, RATIOS[i])), rel=1e-14)


def test_neo_hookean_has_a_peak_but_no_propagation_pressure():
    r = bulge(Tube(material=NeoHookean()))
    assert int(r.regime) == NO_PROPAGATION
    assert np.isfinite(float(r.p_peak)) and float(r.p_peak) > 0
    assert float(r.p_prop) == 0.0 and float(r.drop) == 1.0
    assert float(r.lambda_bulge_hoop) == np.inf  # documented sentinel, not NaN


def test_vmap_over_shell_ratios_equals_a_loop(free_and_shells):
    _, shells = free_and_shells["sliding"]
    for i in (1, 3, 5):
        one = bulge(LATEX, RATIOS[i])
        # equal to rounding (XLA may vectorise the batched program differently)
        assert float(one.p_prop) == pytest.approx(float(shells.p_prop[i]), rel=1e-14)
        assert float(one.lambda_bulge_axial) == pytest.approx(float(shells.lambda_bulge_axial[i]), rel=1e-13)


def test_vmap_over_materials_equals_a_loop():
    jms = jnp.array([40.0, 97.2, 300.0])
    batched = jax.vmap(lambda jm: bulge(Tube(material=Gent(1.0, jm))).p_prop)(jms)
    looped = [float(bulge(Tube(material=Gent(1.0, float(j)))).p_prop) for j in jms]
    np.testing.assert_allclose(batched, looped, rtol=1e-12)


def test_master_curve_new_values_do_not_recompile(free_and_shells, count_compiles):
    drop = free_and_shells["sliding"][1].drop
    other = Tube(material=Gent(2.0, 80.0), thickness=0.07)
    ratios2 = RATIOS * 0.999
    with count_compiles() as c:
        drop2 = master_curve(other, ratios2)
    assert c["n"] == 0
    assert not np.allclose(drop, drop2)


def test_contact_branch_starts_at_the_uniform_state():
    ls = 2.4
    p_touch = float(pressure(LATEX, ls))
    assert float(contact_axial_stretch(LATEX, ls, p_touch)) == pytest.approx(float(axial_stretch(LATEX, ls)), rel=1e-11)
