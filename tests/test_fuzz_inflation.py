"""Property-based checks of the inflation layer and its refusal of invalid input (quick
hypothesis profile here; ``JAXDEPLOY_FUZZ=thorough`` for the thorough one).

Valid domain: over shell ratios, fluctuation levels and seeds of a three-tube network, the
sequence conserves volume (checked independently from the recorded volumes), fronts never
recede, nothing is NaN, and the run reports ``ok``. Invalid input: ``ValueError`` naming the field.
"""

import os
import sys

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

sys.path.insert(0, os.path.dirname(__file__))
from _invalid_inputs import assert_named_value_error  # noqa: E402

from jaxdeploy.physics import inflation as I
from jaxdeploy.physics.inflation.paper import paper_tube

THOROUGH = os.environ.get("JAXDEPLOY_FUZZ") == "thorough"
PROFILE = settings(max_examples=60 if THOROUGH else 6, deadline=None, derandomize=not THOROUGH,
                   suppress_health_check=[HealthCheck.too_slow])
STEPS = 400


@pytest.mark.slow
@PROFILE
@given(ratio=st.floats(1.8, 5.0), fluctuation=st.floats(0.01, 0.3), seed=st.integers(0, 10_000))
def test_sequence_conserves_volume_and_fronts_never_recede(ratio, fluctuation, seed):
    model = I.deployment_model(I.paper_network(3, ratio, fluctuation, seed))
    v = I.linear_injection(1.1 * np.asarray(I.full_deployment_volume(model)), STEPS)
    seq = I.simulate(model, v)
    assert bool(seq.ok)
    vol = np.asarray(seq.volumes)  # (steps, tubes): V_i - S_i, m^3
    lengths = np.asarray(seq.lengths)
    assert np.all(np.isfinite(vol)) and np.all(np.isfinite(lengths)) and np.all(np.isfinite(np.asarray(seq.pressure)))
    # incompressible supply: the tubes' volume changes add up to the injected volume
    injected = np.asarray(seq.injected).reshape(len(vol), -1)[:, 0]
    np.testing.assert_allclose(vol.sum(axis=1), injected, rtol=1e-9, atol=1e-12 * float(injected[-1]))
    fraction = np.asarray(seq.fraction)
    assert np.all(np.diff(fraction, axis=0) >= -1e-12)  # a bulged fraction never shrinks
    assert np.all(lengths <= np.asarray(seq.cap_length)[None, :] * (1 + 1e-12))


def _tube(**kw):
    return lambda: paper_tube(**kw)


def _net(*elements, **kw):
    return lambda: I.Network(tuple(elements), **kw)


T = paper_tube()
INVALID = [
    ("paper tube radius negative", _tube(radius=-1e-3), "R"),
    ("paper tube length nan", _tube(length=float("nan")), "L"),
    ("paper tube thickness zero", _tube(thickness=0.0), "H"),
    ("paper tube mu negative", _tube(mu=-1.0), "mu"),
    ("inflatable tube not a Tube", lambda: I.Inflatable("tube"), "Inflatable.tube"),
    ("shell radius without length", lambda: I.Inflatable(T, shell_radius=9e-3), "shell_length"),
    ("shell length without radius", lambda: I.Inflatable(T, shell_length=0.2), "shell_radius"),
    ("shell narrower than core", lambda: I.Inflatable(T, shell_radius=1e-3, shell_length=0.2), "shell_radius"),
    ("shell shorter than core", lambda: I.Inflatable(T, shell_radius=9e-3, shell_length=0.05), "shell_length"),
    ("shell radius nan", lambda: I.Inflatable(T, shell_radius=float("nan"), shell_length=0.2), "shell_radius"),
    ("shell length negative", lambda: I.Inflatable(T, shell_radius=9e-3, shell_length=-0.2), "shell_length"),
    ("supply name empty", lambda: I.SupplyLine(""), "SupplyLine.name"),
    ("supply name not a string", lambda: I.SupplyLine(3), "SupplyLine.name"),
    ("supply gas not a Gas", lambda: I.SupplyLine("a", gas=1.0), "SupplyLine.gas"),
    ("gas dead volume negative", lambda: I.Gas(-1e-6), "Gas.dead_volume"),
    ("gas ambient pressure zero", lambda: I.Gas(1e-6, 0.0), "Gas.ambient_pressure"),
    ("gas control unknown", lambda: I.Gas(1e-6, 1e5, "valve"), "Gas.control"),
    ("network without elements", _net(), "Network.elements"),
    ("network element not an Inflatable", _net("tube"), "Network.elements[0]"),
    ("network undeclared supply", _net(I.Inflatable(T, supply="b")), "Network.elements[0].supply"),
    ("network duplicate supplies", _net(I.Inflatable(T), supplies=(I.SupplyLine(), I.SupplyLine())), "unique"),
    ("network empty supplies", _net(I.Inflatable(T), supplies=()), "Network.supplies"),
    ("network imperfections wrong type", _net(I.Inflatable(T), imperfections=0.1), "Network.imperfections"),
    ("network fluctuations wrong type", _net(I.Inflatable(T), fluctuations=0.1), "Network.fluctuations"),
    ("fluctuation amplitude negative", lambda: I.Fluctuations(-0.1), "Fluctuations.amplitude"),
    ("fluctuation correlation zero", lambda: I.Fluctuations(0.1, 0.0), "Fluctuations.correlation"),
    ("fluctuation seed not an int", lambda: I.Fluctuations(0.1, 1e-6, 1.5), "Fluctuations.seed"),
    ("imperfection scatter too large", lambda: I.Imperfections(0.5), "Imperfections.scatter"),
    ("imperfection field unknown", lambda: I.Imperfections(0.02, "colour"), "Imperfections.field"),
    ("paper network no tubes", lambda: I.paper_network(0), "n_tubes"),
    ("paper network fluctuation negative", lambda: I.paper_network(2, 2.46, -0.1), "fluctuation"),
    ("deployment model not a network", lambda: I.deployment_model("net"), "network"),
    ("deployment model shell below the peak", lambda: I.deployment_model(I.paper_network(2, 1.2)), "shell_radius / R"),
    ("simulate model not a model", lambda: I.simulate("model", np.linspace(0, 1e-6, 5)), "model"),
    ("injection with NaN", lambda: I.simulate(I.deployment_model(I.paper_network(1)), np.array([0.0, np.nan])), "injected"),
    ("injection negative", lambda: I.simulate(I.deployment_model(I.paper_network(1)), np.array([0.0, -1e-6])), "injected"),
    ("injection 3-d", lambda: I.simulate(I.deployment_model(I.paper_network(1)), np.zeros((2, 1, 1))), "injected"),
    ("linear injection zero steps", lambda: I.linear_injection(1e-6, 0), "n_steps"),
    ("linear injection inf volume", lambda: I.linear_injection(float("inf"), 10), "v_end"),
]


@pytest.mark.parametrize("name,make,field", INVALID, ids=[c[0] for c in INVALID])
def test_invalid_input_is_a_named_value_error(name, make, field):
    assert_named_value_error(name, make, field)
