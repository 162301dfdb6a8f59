"""Bad input: clear ValueErrors naming the field, the value and the allowed range."""

from __future__ import annotations

import numpy as np
import pytest

from _inflation_cases import SHELL_LENGTH, injection, model
from jaxdeploy.physics.inflation import Inflatable, Fluctuations, Gas, Network, SupplyLine, paper_network, paper_tube, simulate


def test_no_tubes():
    with pytest.raises(ValueError, match=r"Network\.elements.*at least 1 tube.*got 0"):
        Network(())
    with pytest.raises(ValueError, match=r"n_tubes.*at least one tube.*got 0"):
        paper_network(0)


@pytest.mark.parametrize(
    "bad, pattern",
    [(-1e-6, r"injected must be >= 0.*-1e-06.*\[0, inf\)"), (np.nan, r"injected must be finite.*nan.*\[0, inf\)"),
     (np.inf, r"injected must be finite.*inf.*\[0, inf\)")],
)
def test_negative_or_non_finite_injection(bad, pattern):
    inj = np.array(injection(), copy=True)
    inj[3] = bad
    with pytest.raises(ValueError, match=pattern):
        simulate(model("shelled"), inj)


def test_shell_narrower_than_core():
    tube = paper_tube()
    with pytest.raises(ValueError, match=r"shell_radius must be > the core radius R = 0\.0037 m.*got 0\.003 m.*\(0\.0037, inf\)"):
        Inflatable(tube, shell_radius=3.0e-3, shell_length=SHELL_LENGTH)
    with pytest.raises(ValueError, match=r"shell_length must be > the core length L = 0\.1 m.*got 0\.05 m"):
        Inflatable(tube, shell_radius=9.1e-3, shell_length=0.05)
    with pytest.raises(ValueError, match=r"given together"):
        Inflatable(tube, shell_radius=9.1e-3)


def test_tube_on_undeclared_supply():
    el = Inflatable(paper_tube(), supply="aux")
    with pytest.raises(ValueError, match=r"elements\[1\]\.supply must be one of the declared supplies \('main',\).*'aux'"):
        Network((Inflatable(paper_tube()), el))
    with pytest.raises(ValueError, match=r"names must be unique"):
        Network((Inflatable(paper_tube()),), (SupplyLine("main"), SupplyLine("main")))


def test_effect_parameters_are_checked():
    with pytest.raises(ValueError, match=r"Fluctuations\.amplitude must lie in \[0\.0, 10\.0\], got -0\.1"):
        Fluctuations(-0.1)
    with pytest.raises(ValueError, match=r"Fluctuations\.correlation must be > 0, got 0"):
        Fluctuations(0.1, 0.0)
    with pytest.raises(ValueError, match=r"Gas\.dead_volume must be >= 0, got -1"):
        Gas(-1.0)
    with pytest.raises(ValueError, match=r"Gas\.control must be one of \('stroke', 'moles'\)"):
        Gas(1e-6, control="piston")


def test_shell_below_the_peak_stretch_has_no_sequence():
    from jaxdeploy.physics.inflation import deployment_model

    net = Network((Inflatable(paper_tube(), shell_radius=1.5 * 3.7e-3, shell_length=SHELL_LENGTH),))
    with pytest.raises(ValueError, match=r"shell_radius / R = 1\.5 must be > the peak hoop stretch l1_m = 1\.597"):
        deployment_model(net)


def test_wrong_injection_shape():
    with pytest.raises(ValueError, match=r"injected must have 1 columns"):
        simulate(model("shelled"), np.zeros((10, 2)))
