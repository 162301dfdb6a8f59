"""Bad input gets a ValueError naming the field, before any tracing."""

import math
import re
import warnings

import pytest

from jaxdeploy.physics.bulging import bulge, maxwell
from jaxdeploy.physics.materials import Gent, MooneyRivlin, NeoHookean, Ogden
from jaxdeploy.physics.tube import Tube


@pytest.mark.parametrize(
    "make,field",
    [
        (lambda: Gent(1.0, 0.0), "Jm"),
        (lambda: Gent(1.0, -3.0), "Jm"),
        (lambda: Gent(0.0, 97.2), "mu"),
        (lambda: Gent(-1.0, 97.2), "mu"),
        (lambda: Gent(math.nan, 97.2), "mu"),
        (lambda: Gent(1.0, math.inf), "Jm"),
        (lambda: NeoHookean(-2.0), "mu"),
        (lambda: MooneyRivlin(0.0, 0.1), "c1"),
        (lambda: Ogden((1.0,), (-2.0,)), "mus[0] * alphas[0] must be > 0"),
        (lambda: Ogden((1.0, 2.0), (2.0,)), "matching"),
        (lambda: Tube(thickness=0.0), "H"),
        (lambda: Tube(thickness=-0.01), "H"),
        (lambda: Tube(radius=0.0), "R"),
        (lambda: Tube(radius=1.0, thickness=0.5), "H/R"),
        (lambda: Tube(radius=1.0, thickness=0.7), "H/R"),
        (lambda: Tube(length=math.nan), "L"),
        (lambda: Tube(end_condition="clamped"), "end_condition"),
    ],
)
def test_invalid_parameters_are_named(make, field):
    with pytest.raises(ValueError, match=re.escape(field)):
        make()


def test_thin_wall_warning_from_one_tenth():
    with pytest.warns(UserWarning, match="H/R"):
        Tube(radius=1.0, thickness=0.2)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        Tube(radius=1.0, thickness=0.09)


@pytest.mark.parametrize("ratio", [1.0, 0.8, -2.0, math.nan, math.inf])
def test_shell_must_be_wider_than_the_core(ratio):
    with pytest.raises(ValueError, match="shell_ratio"):
        bulge(Tube(), ratio)


def test_unknown_shell_model_and_unsupported_end_condition():
    with pytest.raises(ValueError, match="shell_model"):
        bulge(Tube(), 2.0, shell_model="rigid")
    with pytest.raises(ValueError, match="end_condition"):
        maxwell(Tube(end_condition="zero_axial_force"))
    with pytest.raises(ValueError, match="n_grid"):
        maxwell(Tube(), n_grid=3)
