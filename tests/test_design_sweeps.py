"""Sensitivities (Jacobians vs finite differences, ranking), vmap sweeps and sharded sweeps."""

import os
import subprocess
import sys
import textwrap

import jax.numpy as jnp
import numpy as np
import pytest

from jaxdeploy.design import sensitivity as S
from jaxdeploy.design import sweeps as W


def beam(values):
    """Small-deflection cantilever tip deflection ``F L^3 / (3 B)`` and rotation ``F L^2 / (2 B)``."""
    L, B, F = values["length/a"], values["x/B"], values["x/F"]
    return {"tip": jnp.stack([F * L**3 / (3 * B), F * L**2 / (2 * B)]), "L": L}


VALUES = {"length/a": 0.2, "x/B": 1e-3, "x/F": 0.01}


def test_jacobian_matches_closed_form_and_ranking():
    sens = S.jacobian(beam, VALUES)
    fwd = S.jacobian(beam, VALUES, mode="fwd")
    np.testing.assert_allclose(fwd.jac["tip"], sens.jac["tip"], rtol=1e-14)
    L, B, F = 0.2, 1e-3, 0.01
    np.testing.assert_allclose(sens.jac["tip"][0], [F * L**2 / B, -F * L**3 / (3 * B**2), L**3 / (3 * B)], rtol=1e-12)
    ranked = S.rank(sens, "tip")
    # normalised by value: d ln delta / d ln L = 3, d ln delta / d ln B = -1, d ln delta / d ln F = 1
    assert [k for k, _, _ in ranked][0] == "length/a"
    mags = {k: m for k, m, _ in ranked}
    assert mags["x/B"] == pytest.approx(mags["x/F"], rel=1e-12)
    with pytest.raises(ValueError, match="no output"):
        S.rank(sens, "nope")
    with pytest.raises(ValueError, match="not in the design values"):
        S.jacobian(beam, VALUES, keys=["length/zz"])


def test_vmap_sweep_matches_loop():
    grid = {"length/a": np.linspace(0.1, 0.3, 7), "x/F": np.linspace(0.0, 0.02, 7)}
    out = W.sweep(beam, VALUES, grid)
    for i in range(7):
        v = dict(VALUES, **{"length/a": grid["length/a"][i], "x/F": grid["x/F"][i]})
        np.testing.assert_allclose(out["tip"][i], beam({k: jnp.asarray(x) for k, x in v.items()})["tip"], rtol=1e-14)
    with pytest.raises(ValueError, match="one length"):
        W.sweep(beam, VALUES, {"length/a": [0.1, 0.2], "x/F": [0.1]})
    with pytest.raises(ValueError, match="not in the design values"):
        W.sweep(beam, VALUES, {"length/q": [0.1]})


def test_sharded_sweep_on_one_device_equals_vmap():
    grid = {"length/a": np.linspace(0.1, 0.3, 5)}
    np.testing.assert_allclose(W.sharded_sweep(beam, VALUES, grid)["tip"], W.sweep(beam, VALUES, grid)["tip"],
                               rtol=1e-14)


def test_sharded_sweep_across_four_host_devices():
    code = textwrap.dedent("""
        import jax, json, numpy as np
        jax.config.update("jax_enable_x64", True)
        assert len(jax.devices()) == 4, jax.devices()
        from jaxdeploy.design import sweeps as W
        import jax.numpy as jnp

        def beam(values):
            L, B, F = values["length/a"], values["x/B"], values["x/F"]
            return {"tip": jnp.stack([F * L**3 / (3 * B), F * L**2 / (2 * B)])}

        VALUES = {"length/a": 0.2, "x/B": 1e-3, "x/F": 0.01}
        grid = {"length/a": np.linspace(0.1, 0.3, 10)}
        a = W.sharded_sweep(beam, VALUES, grid)["tip"]
        c = W.sharded_sweep(beam, VALUES, grid, mode="spmd")["tip"]
        b = W.sweep(beam, VALUES, grid)["tip"]
        print(json.dumps({"err": float(max(np.max(np.abs(a - b)), np.max(np.abs(c - b)))), "n": int(a.shape[0]),
                          "shards": W.output_shards(beam, VALUES, grid),
                          "shards_spmd": W.output_shards(beam, VALUES, grid, mode="spmd")}))
    """)
    env = dict(os.environ, XLA_FLAGS="--xla_force_host_platform_device_count=4", JAX_PLATFORMS="cpu")
    here = os.path.dirname(os.path.abspath(__file__))
    res = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=180,
                         cwd=os.path.dirname(here))
    assert res.returncode == 0, res.stderr[-2000:]
    import json

    out = json.loads(res.stdout.strip().splitlines()[-1])
    assert out["n"] == 10 and out["err"] == 0.0
    assert out["shards"] == [0, 1, 2, 3] and out["shards_spmd"] == [0, 1, 2, 3]
