"""Implicit gradients of the Maxwell construction against central finite differences (float64)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxdeploy.physics.bulging import bulge
from jaxdeploy.physics.materials import Gent
from jaxdeploy.physics.tube import Tube, pressure_scale

#: theta = (R_s/R, Jm, mu [Pa], H/R); R = 1 m so that H = H/R.
THETA = np.array([2.46, 97.2, 5e5, 0.05])
NAMES = ["p_peak_pa", "p_prop_pa", "drop", "lambda_bulge_hoop", "lambda_bulge_axial", "lambda_unbulged_hoop"]


def outputs(theta):
    ratio, jm, mu, h = theta[0], theta[1], theta[2], theta[3]
    tube = Tube(radius=1.0, thickness=h, material=Gent(mu, jm))
    r = bulge(tube, ratio)
    scale = pressure_scale(tube)
    return jnp.stack(
        [r.p_peak * scale, r.p_prop * scale, r.drop, r.lambda_bulge_hoop, r.lambda_bulge_axial, r.lambda_unbulged_hoop]
    )


@pytest.fixture(scope="module")
def jacobian():
    return np.asarray(jax.jacfwd(outputs)(jnp.asarray(THETA)))


@pytest.mark.parametrize("j,step", [(0, 1e-5), (1, 1e-3), (2, 1.0), (3, 1e-6)], ids=["shell_ratio", "Jm", "mu", "H/R"])
def test_jacfwd_matches_central_differences(jacobian, j, step):
    e = np.zeros(4)
    e[j] = step
    fd = (np.asarray(outputs(jnp.asarray(THETA + e))) - np.asarray(outputs(jnp.asarray(THETA - e)))) / (2 * step)
    for i, name in enumerate(NAMES):
        scale = max(abs(fd[i]), 1e-8 * np.max(np.abs(np.asarray(outputs(jnp.asarray(THETA))))[i]))
        assert abs(jacobian[i, j] - fd[i]) <= 1e-6 * scale + 1e-12, (name, jacobian[i, j], fd[i])


def test_jax_grad_of_drop_and_plateau():
    tube = Tube(material=Gent(1.0, 97.2))
    g = jax.grad(lambda x: bulge(tube, x).drop)(3.0)
    h = 1e-5
    fd = (float(bulge(tube, 3.0 + h).drop) - float(bulge(tube, 3.0 - h).drop)) / (2 * h)
    assert float(g) == pytest.approx(fd, rel=1e-6)
    assert float(g) > 0  # a wider shell leaves a larger drop
