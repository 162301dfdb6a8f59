"""One failure convention: RESULTS members, derived flags, and throw= behaviour."""

import jax
import jax.numpy as jnp
import optimistix as optx
import pytest

import jaxdeploy as jd
from jaxdeploy import results as R
from jaxdeploy.design.result import DesignResult
from jaxdeploy.physics.bulging import REGIMES


def test_successful_members_hold_the_lowest_codes():
    """``is_successful`` is one comparison because the successes are declared first."""
    assert sorted(int(m._value) for m in R.SUCCESSFUL) == list(range(len(R.SUCCESSFUL)))
    failures = [item for key, item in R.RESULTS._name_to_item.items() if item not in R.SUCCESSFUL]
    assert failures and not bool(jnp.any(jnp.stack([R.is_successful(f) for f in failures])))


def test_regimes_are_members_in_order_and_successful():
    assert [R.name(m) for m in R.REGIME_MEMBERS] == [r.lower() for r in REGIMES]
    codes = R.from_regime(jnp.arange(len(REGIMES)), True)
    assert bool(jnp.all(R.is_successful(codes)))
    failed = R.from_regime(jnp.arange(len(REGIMES)), False)
    assert not bool(jnp.any(R.is_successful(failed))) and set(R.name(failed)) == {"not_converged"}


def test_optimistix_outcomes_map_and_fail():
    for src, dst in [(optx.RESULTS.successful, "successful"), (optx.RESULTS.max_steps_reached, "max_steps_reached"),
                     (optx.RESULTS.singular, "singular"), (optx.RESULTS.nonlinear_divergence, "nonfinite")]:
        out = R.from_optimistix(src)
        assert R.name(out) == dst
        assert bool(R.is_successful(out)) == (dst == "successful")


def test_elementwise_where_is_batched_and_jittable():
    out = jax.jit(lambda p: R.where(p, R.RESULTS.shell_active, R.RESULTS.bracket_failed))(jnp.array([True, False]))
    assert R.name(out) == ["shell_active", "bracket_failed"]


def test_throw_raises_only_on_failure_also_under_jit():
    ok = jax.jit(lambda x: R.raise_if_failed(x, R.RESULTS.successful, True, "probe"))(jnp.ones(2))
    assert ok.shape == (2,)
    with pytest.raises(Exception, match="probe: the solve failed"):
        jax.block_until_ready(jax.jit(lambda x: R.raise_if_failed(x, R.RESULTS.singular, True, "probe"))(jnp.ones(2)))


def test_bulge_result_carries_its_regime_member():
    res = jd.bulge(jd.Tube(material=jd.latex()), 2.46)
    assert R.name(res.result) == "shell_active" and bool(res.converged)
    free = jd.bulge(jd.Tube(material=jd.Gent(1.0, 10.0)))  # Jm below ~18: monotone p(l1)
    assert R.name(free.result) == "no_peak" and REGIMES[int(free.regime)] == "NO_PEAK"


def test_extrema_and_axial_stretch_keep_their_results():
    ext = jd.extrema(jd.Tube(material=jd.latex()))
    assert R.name(ext.result) == "successful" and bool(ext.converged)
    tube = jd.Tube(material=jd.MooneyRivlin(0.4, 0.1))  # not I1-only: a Newton solve
    l2, res = jd.axial_stretch(tube, jnp.asarray(1.5), with_result=True)
    assert R.name(res) == "successful" and jnp.isfinite(l2)
    _, res = jd.axial_stretch(jd.Tube(material=jd.latex()), jnp.asarray(1.5), with_result=True)
    assert R.name(res) == "successful"  # the closed form


@pytest.mark.parametrize("status,member,converged", [("target_loss", "successful", True), ("gtol", "successful", True),
                                                     ("ftol", "successful", True), ("max_steps", "max_steps_reached", False),
                                                     ("failed", "not_converged", False)])
def test_design_status_maps_onto_results(status, member, converged):
    res = DesignResult(values={}, space=None, history={}, final={}, status=status)
    assert R.name(res.result) == member and res.converged is converged
