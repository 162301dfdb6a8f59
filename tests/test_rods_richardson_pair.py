"""The Richardson knob on pre-assembled models (``richardson_pair``), inside one jit."""

import jax
import pytest

from jaxdeploy.rods.continuum import elastica_closed_form
from jaxdeploy.rods.planar.discrete import assemble
from jaxdeploy.rods.core.richardson import richardson_pair
from jaxdeploy.rods.scenes.elastica import chord_amplitude, elastica_guess, pinned_elastica_scene


def amp(m, eq):
    return chord_amplitude(eq.nodes[0])


def test_pair_in_one_jit_extrapolates_and_warm_starts_the_fine_solve():
    """Inside a user's jit: the fine amplitude has the second-order error of 20 segments and
    the extrapolation is >= 10x closer to the closed form than it. The fine solve starts from
    the coarse equilibrium (``prolong``): fewer Newton steps, and the same equilibrium (to
    1e-10) as the fine solve from its own rough guess (speed without change)."""
    import jax.numpy as jnp

    from jaxdeploy.rods.core.richardson import prolong
    from jaxdeploy.rods.planar.solve import solve

    cf = elastica_closed_form(1.0, 1.0, end_slope=1.0)
    sc = pinned_elastica_scene(cf.force)
    mc, mf = assemble(sc, 10), assemble(sc, 20)

    def everything(m, eq):  # any array is a quantity: the amplitude, the state (padded), the Newton steps
        y = jnp.pad(eq.y, (0, mf.n_y - eq.y.size))
        return jnp.concatenate([amp(m, eq)[None], y, jnp.asarray(eq.iterations, eq.y.dtype)[None]])

    @jax.jit
    def run(mc, mf, gc, gf):
        return richardson_pair(everything, mc, mf, gc, stability=False), solve(mf, gf, stability=False)

    full, cold = run(mc, mf, elastica_guess(mc), elastica_guess(mf))
    value, coarse, fine = float(full.value[0]), float(full.coarse[0]), float(full.fine[0])  # the amplitude's
    assert bool(full.converged) and bool(cold.converged)
    assert 0 < abs(fine - cf.amplitude) < 4.0 / 20**2  # second order (as the closed-form tests)
    assert value == pytest.approx((4 * fine - coarse) / 3, rel=1e-14)
    assert abs(value - cf.amplitude) < abs(fine - cf.amplitude) / 10
    y_c, y_f, steps = full.coarse[1:1 + mc.n_y], full.fine[1:-1], int(full.fine[-1])
    assert steps < int(cold.iterations)
    assert float(jnp.max(jnp.abs(y_f - cold.y))) < 1e-10
    assert abs(fine - float(amp(mf, cold))) < 1e-12
    # the prolonged coarse state is O(n^-2) from the fine one, the support multipliers included
    gap = jnp.abs(prolong(mc, mf, y_c) - cold.y)
    assert float(jnp.max(gap[:mf.n])) < 2.0 / 10**2
    assert float(jnp.max(gap[mf.n:])) < 5.0 / 10**2 * float(jnp.max(jnp.abs(cold.y[mf.n:])))
    with pytest.raises(ValueError, match="prolong needs the same scene at n and 2n segments, got 10 and 10"):
        prolong(mc, mc, y_c)


def test_pair_refuses_mismatched_models():
    sc = pinned_elastica_scene(12.0)
    with pytest.raises(ValueError, match="fine must have twice the coarse segment count, got 12 and 8"):
        richardson_pair(amp, assemble(sc, 8), assemble(sc, 12))
    with pytest.raises(ValueError, match="coarse and fine must be Models"):
        richardson_pair(amp, sc, assemble(sc, 12))


