"""Property-based checks of the physics layer (materials, tubes, bulging) and its refusal of
invalid input. The quick hypothesis profile runs here; set ``JAXDEPLOY_FUZZ=thorough`` for the
thorough one (more examples, no deadline).

Valid domain: results finite where the regime says so, the documented sentinels elsewhere, and
a result reported ``converged`` satisfies its own equations, checked independently of the
solver (equal grand potential of the coexisting phases at the plateau; zero pressure slope at
the peak). Invalid input: a ``ValueError`` naming the field, before any tracing.
"""

import math
import os
import sys

import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

sys.path.insert(0, os.path.dirname(__file__))
from _invalid_inputs import assert_named_value_error  # noqa: E402

import jaxdeploy as jd
from jaxdeploy.physics import bulging as B
from jaxdeploy.physics import tube as T

THOROUGH = os.environ.get("JAXDEPLOY_FUZZ") == "thorough"
PROFILE = settings(max_examples=200 if THOROUGH else 12, deadline=None, derandomize=not THOROUGH,
                   suppress_health_check=[HealthCheck.too_slow])

jms = st.floats(5.0, 1e4)
ratios = st.floats(1.02, 9.0)


def _tube(jm):
    return jd.Tube(radius=1.0, thickness=0.05, material=jd.Gent(1.0, jm))


@PROFILE
@given(jm=jms, ls=ratios)
def test_bulge_results_are_finite_or_documented_sentinels(jm, ls):
    free, shells = jd.maxwell(_tube(jm), jnp.asarray([ls]))
    regime = B.REGIMES[int(free.regime)]
    assert bool(free.converged)
    if regime == "NO_PEAK":  # documented sentinels of a monotone p(l1)
        assert float(free.p_peak) == float(free.p_prop) == math.inf and float(free.drop) == 0.0
    else:
        assert math.isfinite(float(free.p_peak)) and float(free.p_peak) > 0
    if regime == "BULGING":
        assert 0 < float(free.p_prop) < float(free.p_peak) and 0 < float(free.drop) < 1
        assert math.isfinite(float(free.lambda_bulge_hoop)) and float(free.lambda_bulge_hoop) > float(free.lambda_peak)
    # shelled: never NaN; the drop lies between 0 and the free drop
    for name in ("p_prop", "drop", "lambda_bulge_hoop", "lambda_unbulged_hoop", "v_bulge", "v_unbulged"):
        assert not np.isnan(np.asarray(getattr(shells, name))).any(), name
    assert -1e-12 <= float(shells.drop[0]) <= float(free.drop) + 1e-12
    assert bool(shells.converged[0])


@pytest.mark.slow
@PROFILE
@given(jm=st.floats(25.0, 1e4))
def test_converged_plateau_satisfies_equal_grand_potential(jm):
    """Independent check: at p_prop the two phases have equal g = w - p v / 2 (dimensionless).

    The mismatch is read as a plateau-pressure error, ``dg / dp = -(v_b - v_u) / 2``: it must be
    below 1e-10 of ``p_prop`` (the bisection works to 1e-13)."""
    tube = _tube(jm)
    free = jd.bulge(tube)
    if B.REGIMES[int(free.regime)] != "BULGING":
        return
    p = float(free.p_prop)

    def g(l1, l2):
        return float(T.energy(tube, jnp.asarray(l1), jnp.asarray(l2))) - 0.5 * p * l1**2 * l2

    gu = g(float(free.lambda_unbulged_hoop), float(free.lambda_unbulged_axial))
    gb = g(float(free.lambda_bulge_hoop), float(free.lambda_bulge_axial))
    dv = float(free.v_bulge) - float(free.v_unbulged)
    assert dv > 0 and abs(gu - gb) / (0.5 * dv) <= 1e-10 * p
    # and both phases sit on the uniform path at that pressure
    for l1 in (float(free.lambda_unbulged_hoop), float(free.lambda_bulge_hoop)):
        assert abs(float(T.pressure(tube, jnp.asarray(l1))) - p) <= 1e-9 * max(1.0, p)


@pytest.mark.slow
@PROFILE
@given(jm=st.floats(25.0, 1e4))
def test_reported_peak_is_a_stationary_point(jm):
    tube = _tube(jm)
    ext = jd.extrema(tube)
    assert bool(ext.converged) and bool(ext.has_peak)
    slope = float(T.pressure_slope(tube, ext.lambda_peak))
    assert abs(slope) <= 1e-8 * max(1.0, float(ext.p_peak))


# -- invalid input: each entry is one class of bad input, with the field the message must name --
def _gent(**kw):
    return lambda: jd.Gent(**kw)


def _tube_kw(**kw):
    return lambda: jd.Tube(**kw)


def _bulge(shell, **kw):
    return lambda: jd.bulge(_tube(97.2), shell, **kw)


def _maxwell(shell, **kw):
    return lambda: jd.maxwell(_tube(97.2), shell, **kw)


INVALID = [
    ("gent mu negative", _gent(shear_modulus=-1.0), "mu"),
    ("gent mu zero", _gent(shear_modulus=0.0), "mu"),
    ("gent mu nan", _gent(shear_modulus=float("nan")), "mu"),
    ("gent mu inf", _gent(shear_modulus=float("inf")), "mu"),
    ("gent mu string", _gent(shear_modulus="soft"), "mu"),
    ("gent jm negative", _gent(jm=-5.0), "Jm"),
    ("gent jm zero", _gent(jm=0.0), "Jm"),
    ("gent jm nan", _gent(jm=float("nan")), "Jm"),
    ("neo-hookean mu negative", lambda: jd.NeoHookean(-1.0), "mu"),
    ("mooney-rivlin c1 zero", lambda: jd.MooneyRivlin(0.0, 0.1), "c1"),
    ("mooney-rivlin c2 negative", lambda: jd.MooneyRivlin(1.0, -0.1), "c2"),
    ("ogden mu alpha sign", lambda: jd.Ogden((1.0,), (-2.0,)), "mus[0]"),
    ("ogden nan", lambda: jd.Ogden((float("nan"),), (2.0,)), "mus[0]"),
    ("tube radius negative", _tube_kw(radius=-1.0), "R"),
    ("tube radius nan", _tube_kw(radius=float("nan")), "R"),
    ("tube thickness zero", _tube_kw(thickness=0.0), "H"),
    ("tube length negative", _tube_kw(length=-0.1), "L"),
    ("tube thick wall", _tube_kw(radius=1.0, thickness=0.6), "H/R"),
    ("tube end condition unknown", _tube_kw(end_condition="open"), "end_condition"),
    ("tube axial stretch zero", _tube_kw(axial_stretch=0.0), "axial_stretch"),
    ("tube material not a Material", _tube_kw(material="latex"), "material"),
    ("bulge shell ratio below one", _bulge(0.9), "shell_ratio"),
    ("bulge shell ratio exactly one", _bulge(1.0), "shell_ratio"),
    ("bulge shell ratio nan", _bulge(float("nan")), "shell_ratio"),
    ("bulge shell ratio inf", _bulge(float("inf")), "shell_ratio"),
    ("bulge shell model unknown", _bulge(2.0, shell_model="glue"), "shell_model"),
    ("bulge n_grid too small", _bulge(2.0, n_grid=4), "n_grid"),
    ("bulge n_grid not an int", _bulge(2.0, n_grid=64.5), "n_grid"),
    ("maxwell ratios 2-d", _maxwell([[2.0, 3.0]]), "shell_ratio"),
    ("maxwell one bad ratio among good", _maxwell([2.0, 0.5, 3.0]), "shell_ratio"),
    ("maxwell tube not a Tube", lambda: jd.maxwell("tube", None), "tube"),
    ("maxwell zero axial force", lambda: jd.maxwell(jd.Tube(end_condition="zero_axial_force"), None), "end_condition"),
]


@pytest.mark.parametrize("name,make,field", INVALID, ids=[c[0] for c in INVALID])
def test_invalid_input_is_a_named_value_error(name, make, field):
    assert_named_value_error(name, make, field)
