"""Hard cases stay finite and correct: Jm over four decades, locking, exact thresholds, float32."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxdeploy.physics.bulging import (
    BULGING,
    NO_PEAK,
    SHELL_ACTIVE,
    SHELL_BELOW_PEAK,
    SHELL_INACTIVE,
    bulge,
    maxwell,
)
from jaxdeploy.physics.materials import Gent, latex
from jaxdeploy.physics.tube import Tube, extrema, pressure, stretch_limit

FIELDS = ["lambda_peak", "p_peak", "p_prop", "drop", "lambda_unbulged_hoop", "lambda_bulge_hoop", "lambda_bulge_axial"]


@pytest.mark.parametrize("jm", [5.0, 18.0, 18.5, 30.0, 1e3, 1e4])
def test_jm_from_5_to_1e4(jm):
    r = bulge(Tube(material=Gent(1.0, jm)), 2.2)
    free = bulge(Tube(material=Gent(1.0, jm)))
    for res in (r, free):
        for f in FIELDS:
            assert not np.isnan(float(getattr(res, f))), f
        assert bool(res.converged)
    if jm < 18.2:  # Gent closed-end tubes lose their peak near Jm = 18.2
        assert int(free.regime) == NO_PEAK and float(free.drop) == 0.0
    else:
        assert int(free.regime) == BULGING
        assert 0 < float(free.drop) < 1
        assert float(free.p_prop) < float(free.p_peak)


def test_drop_grows_with_jm():
    drops = [float(bulge(Tube(material=Gent(1.0, jm))).drop) for jm in (20.0, 97.2, 1e3, 1e4)]
    assert np.all(np.diff(drops) > 0) and drops[-1] > 0.9  # towards neo-Hookean's drop of 1


def test_states_near_gent_locking_are_finite():
    tube = Tube(material=Gent(1.0, 30.0))
    lock = float(stretch_limit(tube))
    for eps in (1e-3, 1e-6, 1e-9):
        p = float(pressure(tube, lock * (1 - eps)))
        assert np.isfinite(p) and p > 1.0
    # A small Jm puts the bulged phase right against locking.
    r = bulge(Tube(material=Gent(1.0, 19.0)))
    assert bool(r.converged) and float(r.lambda_bulge_hoop) < float(stretch_limit(Tube(material=Gent(1.0, 19.0))))


def test_shell_exactly_at_the_thresholds():
    tube = Tube(material=latex())
    free = bulge(tube)
    at_peak = bulge(tube, free.lambda_peak)
    assert int(at_peak.regime) == SHELL_BELOW_PEAK
    assert float(at_peak.drop) == 0.0 and float(at_peak.p_prop) == pytest.approx(float(free.p_peak), rel=1e-12)
    just_above = bulge(tube, float(free.lambda_peak) * (1 + 1e-6))
    assert int(just_above.regime) == SHELL_ACTIVE and 0 <= float(just_above.drop) < 1e-8
    at_bulge = bulge(tube, free.lambda_bulge_hoop)
    assert int(at_bulge.regime) == SHELL_INACTIVE
    just_below = bulge(tube, float(free.lambda_bulge_hoop) * (1 - 1e-7))
    assert float(just_below.drop) == pytest.approx(float(free.drop), abs=1e-6)
    # gradients stay finite exactly at both thresholds
    for x in (free.lambda_peak, free.lambda_bulge_hoop):
        g = jax.grad(lambda s: bulge(tube, s).drop)(x)
        assert np.isfinite(float(g))


def test_float32_is_finite_and_within_1e_3_of_float64():
    ratios = np.array([1.3, 2.0, 2.46, 4.0, 6.5])
    t64 = Tube(material=latex())
    f64, s64 = maxwell(t64, ratios)
    t32 = jax.tree_util.tree_map(lambda x: jnp.asarray(x, jnp.float32), t64)
    f32, s32 = maxwell(t32, jnp.asarray(ratios, jnp.float32))
    assert s32.p_prop.dtype == jnp.float32
    for name in ("p_peak", "p_prop", "drop", "lambda_bulge_axial"):
        a32 = np.asarray(getattr(s32, name), float)
        a64 = np.asarray(getattr(s64, name))
        assert np.all(np.isfinite(a32)), name
        np.testing.assert_allclose(a32, a64, atol=1e-3, rtol=1e-3, err_msg=name)
    assert float(f32.p_prop) == pytest.approx(float(f64.p_prop), rel=1e-3)


def test_extrema_of_a_tube_without_instability_are_reported_missing():
    e = extrema(Tube(material=Gent(1.0, 5.0)))
    assert not bool(e.has_peak) and not bool(e.has_valley)
    assert np.isfinite(float(e.lambda_peak))


def test_hybrid_root_converges_and_stays_in_its_bracket():
    from jaxdeploy._roots import hybrid_root

    # steep and flat scalar functions; a converged Newton step must not be thrown away
    f = lambda y, a: jnp.tanh(a * (y - 1.234567890123))
    for a in (1e-3, 1.0, 1e3):
        y = hybrid_root(f, a, 0.0, 10.0)
        assert float(y) == pytest.approx(1.234567890123, abs=1e-12)
    y = hybrid_root(lambda y, a: y**3 - a, 8.0, 0.0, 3.0, bisect_steps=20)
    assert float(y) == pytest.approx(2.0, abs=1e-14)
