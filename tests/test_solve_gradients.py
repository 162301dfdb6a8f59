"""Implicit gradients vs central finite differences for every parameter family; vmap vs loop;
no recompilation when only values change."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxdeploy.rods.planar import solve as S
from jaxdeploy.rods.planar.discrete import assemble, point_positions, split_state
from jaxdeploy.rods.planar.scene import Element, Joint, PointLoad, Scene, Supply, Support, Torque
from jaxdeploy.rods.core.stiffness import LinearStiffness

N = 12


def frame_scene():
    """Clamped element 'a' (with weight) rigidly joined at 90 deg to 'b'; load and torque on 'b'."""
    law = LinearStiffness(2e-4, 1e-8)
    return Scene(
        [Element("a", 0.2, "p", law, start=(0.01, 0.02), angle=0.1, weight=0.05),
         Element("b", 0.1, "p", law, start=(0.2, 0.04), angle=0.1 + np.pi / 2)],
        [Supply("p", 5e4)],
        joints=[Joint("j", "rigid", [("a", 1.0), ("b", 0.0)])],
        supports=[Support("c", "clamped", "a", 0.0, (0.01, 0.02), 0.1)],
        loads=[PointLoad("f", "b", 1.0, (0.02, -0.03))],
        torques=[Torque("t", "b", 0.5, 1e-3)],
    )


@pytest.fixture(scope="module")
def frame():
    return assemble(frame_scene(), N)


def objective(model):
    eq = S.solve(model, stability=False)
    q = split_state(model, eq.y)[0]
    tip = point_positions(model, q, [("b", 1.0)])[0]
    return tip[0] + 2.0 * tip[1]


LEAVES = {
    "length a": lambda m: m.scene.elements[0].length,
    "length b": lambda m: m.scene.elements[1].length,
    "pressure": lambda m: m.scene.supplies[0].pressure,
    "law offset": lambda m: m.scene.elements[0].law.offset,
    "law slope": lambda m: m.scene.elements[1].law.slope,
    "support x": lambda m: m.scene.supports[0].position,
    "support angle": lambda m: m.scene.supports[0].angle,
    "load": lambda m: m.scene.loads[0].force,
    "torque": lambda m: m.scene.torques[0].torque,
    "weight": lambda m: m.scene.elements[0].weight,
    "joint offset": lambda m: m.scene.joints[0].offsets,
}


@pytest.fixture(scope="module")
def grads(frame):
    return eqx.filter_jit(eqx.filter_grad(objective))(frame)


@pytest.mark.parametrize("name", list(LEAVES))
def test_gradient_matches_central_differences(frame, grads, name):
    get = LEAVES[name]
    x0 = np.asarray(get(frame), float)
    g = np.asarray(get(grads), float).reshape(-1)
    f = eqx.filter_jit(objective)
    for i in range(x0.size):
        step = 1e-5 * max(abs(x0.reshape(-1)[i]), 1e-3 if "law" not in name else abs(x0.reshape(-1)[i]) + 1e-12)
        vals = []
        for sgn in (1, -1):
            x = x0.reshape(-1).copy()
            x[i] += sgn * step
            vals.append(float(f(eqx.tree_at(get, frame, jnp.asarray(x.reshape(x0.shape))))))
        fd = (vals[0] - vals[1]) / (2 * step)
        assert np.isfinite(g[i])
        assert abs(g[i] - fd) <= 1e-5 * max(abs(fd), 1e-12) + 1e-9 * abs(fd) + 1e-12, (name, i, g[i], fd)


def test_no_recompilation_when_values_change(frame, count_compiles):
    def new_values(P):
        m = eqx.tree_at(lambda m: m.scene.supplies[0].pressure, frame, jnp.asarray(P))
        return eqx.tree_at(lambda m: m.scene.elements[0].length, m, jnp.asarray(0.15 + P * 1e-6))

    assert bool(S.solve(new_values(8e4), stability=False).converged)  # compiles (and the eager ops above)
    with count_compiles() as same:
        for P in (3e4, 6e4, 9e4):
            assert bool(S.solve(new_values(P), stability=False).converged)
    assert same["n"] == 0
    with count_compiles() as new:
        S.solve(assemble(frame_scene(), N + 2), stability=False)  # a new topology does compile
    assert new["n"] >= 1


@pytest.mark.slow
@pytest.mark.parametrize("linear_solver", ["dense", "sparse"])
def test_implicit_adjoint_matches_optimistix_adjoint(frame, linear_solver):
    """The two ``adjoint`` choices of ``solve`` give the same gradient (dense, and sparse in the
    slow run: the custom VJP's transposed solve uses the solve's own linear solver)."""
    def tip(P, adjoint):
        m = eqx.tree_at(lambda m: m.scene.supplies[0].pressure, frame, P)
        eq = S.solve(m, stability=False, adjoint=adjoint, linear_solver=linear_solver)
        return eq.nodes[-1, -1, 1]

    g = {a: jax.jit(jax.grad(tip), static_argnums=1)(jnp.asarray(5e4), a) for a in ("optimistix", "implicit")}
    assert np.isfinite(float(g["implicit"])) and float(g["implicit"]) != 0.0
    np.testing.assert_allclose(g["implicit"], g["optimistix"], rtol=1e-9)
    with pytest.raises(ValueError, match="adjoint"):
        S.solve(frame, adjoint="unrolled")


@pytest.mark.slow
def test_vmap_over_pressures_equals_loop(frame):
    def tip_y(P):
        m = eqx.tree_at(lambda m: m.scene.supplies[0].pressure, frame, P)
        eq = S.solve(m, stability=False)
        return eq.nodes[1, -1, 1], eq.converged

    P = jnp.array([6e4, 8e4, 1e5, 2e5])
    batched, ok = jax.vmap(tip_y)(P)
    assert bool(jnp.all(ok))
    looped = jnp.stack([tip_y(p)[0] for p in P])
    np.testing.assert_allclose(batched, looped, rtol=1e-12, atol=1e-14)
    assert len(set(np.round(np.asarray(looped), 12))) == 4  # pressure matters


def test_cold_start_failure_is_flagged_and_load_ramp_fixes_it(frame):
    soft = eqx.tree_at(lambda m: m.scene.supplies[0].pressure, frame, jnp.asarray(2e4))
    cold = S.solve(soft, stability=False)
    assert not bool(cold.converged) and float(cold.residual) > 1e-3  # flagged, not silent
    ramped = S.solve(soft, stability=False, load_steps=4)
    assert bool(ramped.converged) and float(ramped.residual) < 1e-10
