"""Hard cases, declared effects (gravity), tension-only ties, float32."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxdeploy.rods.planar import discrete as R
from jaxdeploy.rods.planar.discrete import assemble, point_positions, split_state
from jaxdeploy.rods.planar.scene import Element, Joint, PointLoad, Scene, Supply, Support, Tie
from jaxdeploy.rods.scenes import cantilever_scene, chord_amplitude, pinned_elastica, pinned_elastica_scene, solve_pinned_elastica
from jaxdeploy.rods.planar.solve import continuation, perturb, solve, stack_models
from jaxdeploy.rods.core.stiffness import ConstantStiffness, LinearStiffness

N = 16


def tip(model, eq, name="rod"):
    return point_positions(model, split_state(model, eq.y)[0], [(name, 1.0)])[0]


def test_gravity_only_when_declared(monkeypatch):
    def boom(ctx):
        raise RuntimeError("gravity term traced")

    monkeypatch.setitem(R._ENERGY_TERMS, "gravity", boom)
    plain = assemble(cantilever_scene((0.0, -1e-3)), 6)
    assert "gravity" not in plain.effects and plain.scene.elements[0].weight is None
    assert bool(solve(plain, stability=False).converged)  # compiles without touching gravity
    heavy = Scene([Element("rod", 1.0, "p", ConstantStiffness(1.0), weight=1e-3)], [Supply("p", 0.0)],
                  supports=[cantilever_scene((0, 0)).supports[0]])
    with pytest.raises(RuntimeError, match="gravity term traced"):
        solve(assemble(heavy, 6), stability=False)


def test_gravity_cantilever_closed_form():
    w, L, B = 1e-3, 1.0, 1.0  # small deflection: w L^4 / (8 B)
    s = Scene([Element("rod", L, "p", ConstantStiffness(B), weight=w)], [Supply("p", 0.0)],
              supports=[Support("c", "clamped", "rod", 0.0, (0.0, 0.0))])
    m = assemble(s, N)
    eq = solve(m)
    assert -float(tip(m, eq)[1]) == pytest.approx(w * L**4 / (8 * B), rel=4 / N**2)


def test_exactly_at_buckling_load():
    m = assemble(pinned_elastica_scene(np.pi**2), N)
    straight = solve(m)
    assert bool(straight.converged)
    assert float(chord_amplitude(straight.nodes[0])) < 1e-12
    assert abs(float(straight.min_eigenvalue)) < 5e-3  # critical: discrete F_c = F_c (1 + O(N^-2))
    bent = solve(m, perturb(m, straight, 0.05))
    assert np.all(np.isfinite(np.asarray(bent.y))) and bool(bent.converged)
    assert float(chord_amplitude(bent.nodes[0])) < 0.05  # on (or next to) the bifurcation point

    def amp(F):
        mm = eqx.tree_at(lambda mm: mm.scene.loads[0].force, m, jnp.stack([-F, 0.0 * F]))
        return chord_amplitude(solve(mm, stability=False).nodes[0])

    g = jax.grad(amp)(jnp.asarray(np.pi**2))
    assert np.isfinite(float(g))


def test_stiffness_near_zero():
    """P just above the pressure where B_eq vanishes (B ~ 1e-10 N m^2): a load of
    F L^2 / B = 10 with a 4-step load ramp, then up to 1e3 by continuation in load."""
    law = LinearStiffness(-1e-4, 1e-8)  # zero at 1e4 Pa
    P = 1e4 * (1 + 1e-6)
    B = 1e-4 * 1e-6

    def model(ratio):
        s = Scene([Element("rod", 0.1, "p", law)], [Supply("p", P)],
                  supports=[Support("c", "clamped", "rod", 0.0, (0.0, 0.0))],
                  loads=[PointLoad("f", "rod", 1.0, (0.0, -ratio * B / 0.1**2))])
        return assemble(s, N)

    m = model(10.0)
    assert float(m.scene.stiffness()[0]) == pytest.approx(B, rel=1e-6)
    eq = solve(m, stability=False, load_steps=4)
    assert bool(eq.converged) and np.all(np.isfinite(np.asarray(eq.y)))
    steps = stack_models([model(r) for r in np.geomspace(10.0, 1e3, 8)])
    eqs = continuation(steps, eq, stability=False)
    assert bool(np.all(eqs.converged))
    x, y = np.asarray(eqs.nodes[-1, 0, -1])
    # hangs along the load except for a boundary layer of size ~ sqrt(B/F) = L / sqrt(1e3)
    assert -y / 0.1 > 1 - 2 / np.sqrt(1e3) and abs(x) / 0.1 < 0.1


def test_element_1000_times_longer():
    """A 1 m cantilever continued rigidly by a 1 mm element: one beam of length 1.001 m."""
    F = 1e-4
    s = Scene([Element("long", 1.0, "p", ConstantStiffness(1.0)),
               Element("short", 1e-3, "p", ConstantStiffness(1.0), start=(1.0, 0.0))], [Supply("p", 0.0)],
              joints=[Joint("j", "rigid", [("long", 1.0), ("short", 0.0)])],
              supports=[Support("c", "clamped", "long", 0.0, (0.0, 0.0))],
              loads=[PointLoad("f", "short", 1.0, (0.0, -F))])
    m = assemble(s, N)
    eq = solve(m)
    assert bool(eq.converged) and bool(eq.stable)
    assert -float(tip(m, eq, "short")[1]) == pytest.approx(F * 1.001**3 / 3, rel=4 / N**2)


def test_straight_collinear_rods_no_nan():
    """Two collinear elements rigidly joined, pulled straight; gradients at the straight state."""
    def scene(T):
        return Scene([Element("a", 0.5, "p", ConstantStiffness(1.0)),
                      Element("b", 0.5, "p", ConstantStiffness(1.0), start=(0.5, 0.0))], [Supply("p", 0.0)],
                     joints=[Joint("j", "rigid", [("a", 1.0), ("b", 0.0)])],
                     supports=[Support("pin", "pinned", "a", 0.0, (0.0, 0.0)),
                               Support("rol", "roller", "b", 1.0, (1.0, 0.0), 0.0)],
                     loads=[PointLoad("f", "b", 1.0, jnp.stack([T, 0.0 * T]))],
                     ties=[Tie("m", ("a", 0.5), ("b", 0.0), 0.5)])
    m = assemble(scene(1.0), N)

    def f(T):
        mm = eqx.tree_at(lambda mm: mm.scene.loads[0].force, m, jnp.stack([T, 0.0 * T]))
        eq = solve(mm)
        return chord_amplitude(eq.nodes[0]) + eq.nodes[1, -1, 0], eq

    (val, eq), g = jax.value_and_grad(f, has_aux=True)(jnp.asarray(1.0))
    assert bool(eq.converged) and bool(eq.stable)
    assert float(val) == pytest.approx(1.0, abs=1e-12)
    assert np.isfinite(float(g)) and np.all(np.isfinite(np.asarray(eq.y)))


def test_tension_only_tie():
    """Two parallel cantilevers whose tips are tied (taut at rest): the tie carries tension only."""
    L, F = 1.0, 1e-4

    def scene(Fy):
        return Scene([Element("a", L, "p", ConstantStiffness(1.0)),
                      Element("b", L, "p", ConstantStiffness(1.0), start=(0.0, -0.5))], [Supply("p", 0.0)],
                     supports=[Support("ca", "clamped", "a", 0.0, (0.0, 0.0)),
                               Support("cb", "clamped", "b", 0.0, (0.0, -0.5))],
                     loads=[PointLoad("f", "a", 1.0, (0.0, Fy))],
                     ties=[Tie("m", ("a", 1.0), ("b", 1.0), 0.5)])

    down = assemble(scene(-F), N)
    eq = solve(down)
    mu = split_state(down, eq.y)[2]
    assert bool(eq.converged) and abs(float(mu[0])) < 1e-8  # slack: plain cantilever
    assert -float(tip(down, eq, "a")[1]) == pytest.approx(F * L**3 / 3, rel=4 / N**2)
    up = down.with_scene(scene(F))
    eq = solve(up)
    mu = split_state(up, eq.y)[2]
    assert bool(eq.converged) and float(mu[0]) > 0  # taut: pulls b up, shares the load
    ya, yb = float(tip(up, eq, "a")[1]), float(tip(up, eq, "b")[1]) + 0.5
    assert ya == pytest.approx(F * L**3 / 6, rel=1e-2) and yb == pytest.approx(ya, rel=1e-2)


def test_float32_finite_with_documented_accuracy():
    m64, g64 = pinned_elastica(N, end_slope=1.0)
    a64, _ = solve_pinned_elastica(m64, g64, stability=True)
    with jax.enable_x64(False):
        m32, g32 = pinned_elastica(N, end_slope=1.0)
        a32, eq = solve_pinned_elastica(m32, g32, stability=True)
        assert eq.y.dtype == jnp.float32
        assert np.all(np.isfinite(np.asarray(eq.y))) and bool(eq.converged) and bool(eq.stable)
        # documented float32 accuracy: ~1e-5 relative on positions
        assert abs(float(a32) - float(a64)) < 1e-5


def test_rigid_interior_t_joint_transmits_the_moment():
    """Element 'b' rigidly fixed upright at the midpoint of a clamped beam 'a'; a small
    horizontal tip force F on 'b' puts the moment M = F l_b into 'a' at L/2:
    tip deflection of 'a' = 3 M L^2 / (8 B) (Euler-Bernoulli)."""
    L, lb, F = 1.0, 0.3, 1e-5
    s = Scene([Element("a", L, "p", ConstantStiffness(1.0)),
               Element("b", lb, "p", ConstantStiffness(1.0), start=(0.5, 0.0), angle=np.pi / 2)], [Supply("p", 0.0)],
              joints=[Joint("t", "rigid", [("a", 0.5), ("b", 0.0)])],
              supports=[Support("c", "clamped", "a", 0.0, (0.0, 0.0))],
              loads=[PointLoad("f", "b", 1.0, (F, 0.0))])
    m = assemble(s, N)
    eq = solve(m)
    assert bool(eq.converged) and bool(eq.stable)
    assert -float(eq.nodes[0, -1, 1]) == pytest.approx(3 * F * lb * L**2 / 8, rel=4 / N**2)
    assert float(eq.nodes[1, 0, 0]) == pytest.approx(0.5, abs=1e-9)  # b's base stays on a
