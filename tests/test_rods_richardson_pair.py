"""The Richardson knob on pre-assembled models (``richardson_pair``), inside one jit."""

import jax
import pytest

from jaxdeploy.rods.continuum import elastica_closed_form
from jaxdeploy.rods.planar.discrete import assemble
from jaxdeploy.rods.core.richardson import richardson_pair
from jaxdeploy.rods.scenes.elastica import chord_amplitude, elastica_guess, pinned_elastica_scene


def amp(m, eq):
    return chord_amplitude(eq.nodes[0])


def test_pair_in_one_jit_extrapolates():
    """Inside a user's jit: the fine amplitude has the second-order error of 20 segments and
    the extrapolation is >= 10x closer to the closed form than it."""
    cf = elastica_closed_form(1.0, 1.0, end_slope=1.0)
    sc = pinned_elastica_scene(cf.force)
    mc, mf = assemble(sc, 10), assemble(sc, 20)
    r = jax.jit(lambda mc, mf, gc, gf: richardson_pair(amp, mc, mf, gc, gf, stability=False))(
        mc, mf, elastica_guess(mc), elastica_guess(mf))
    assert bool(r.converged)
    assert 0 < abs(float(r.fine) - cf.amplitude) < 4.0 / 20**2  # second order (as the closed-form tests)
    assert float(r.value) == pytest.approx((4 * float(r.fine) - float(r.coarse)) / 3, rel=1e-14)
    assert abs(float(r.value) - cf.amplitude) < abs(float(r.fine) - cf.amplitude) / 10


def test_pair_refuses_mismatched_models():
    sc = pinned_elastica_scene(12.0)
    with pytest.raises(ValueError, match="fine must have twice the coarse segment count, got 12 and 8"):
        richardson_pair(amp, assemble(sc, 8), assemble(sc, 12))
    with pytest.raises(ValueError, match="coarse and fine must be Models"):
        richardson_pair(amp, sc, assemble(sc, 12))
