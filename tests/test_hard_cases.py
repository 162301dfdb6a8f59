"""The value-and-gradient table of the numerically hard points (``docs/reliability.md``).

At each point: the value is finite and right (a closed form, a threshold identity or an exact
zero), the gradient is finite and matches central finite differences in float64 where the
function is differentiable, and at a kink the derivative that comes out is the documented
one-sided one (or, for the smoothed tie, a value between the two one-sided ones); never NaN.
``HARD`` lists the rows; each has its own test below (most compile solves and run
finite differences, 5-60 s each: they run under ``-m slow``, with the thorough profile) (the finer hand-written checks stay in
tests/test_bulging_hard_cases.py and tests/test_solve_hard.py).
"""

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxdeploy.physics.bulging import bulge
from jaxdeploy.physics.materials import Gent, latex
from jaxdeploy.physics.tube import Tube, pressure, stretch_limit
from jaxdeploy.rods.planar.discrete import assemble
from jaxdeploy.rods.planar.scene import Element, Joint, PointLoad, Scene, Supply, Support, Tie
from jaxdeploy.rods.scenes import chord_amplitude, pinned_elastica_scene
from jaxdeploy.rods.planar.solve import perturb, solve
from jaxdeploy.rods.core.stiffness import ConstantStiffness, LinearStiffness

HARD = [
    ("Gent near locking, Jm 5 to 1e4", "p(l1) at l1 = (1 - 1e-6) l_lock: finite, above p at 1e-3 from locking; "
     "dp/dl1 = central FD (rel 1e-5)"),
    ("Jm 20 (near the loss of the peak at 18.2) and 1e4", "p_prop finite, 0 < drop < 1; dp_prop/dJm = FD (rel 1e-4)"),
    ("shell ratio exactly at the peak stretch", "drop = 0, p_prop = p_peak (rel 1e-12); d drop/dx = 0, the "
     "left-hand derivative (the right one is > 0)"),
    ("shell ratio exactly at the free bulge", "drop = free drop (1e-9); d drop/dx = the left-hand derivative "
     "(FD from below), the right one being 0"),
    ("Euler load exactly", "straight, amplitude 0, min eigenvalue ~ 0; d amplitude/dF = 0 = FD"),
    ("Euler load 5 % above", "bent branch: a/L = elastica closed form (5e-2 at 16 segments); d a/dF = FD (rel 1e-4)"),
    ("vanishing stiffness: B_eq offset 0 at P = 0", "B = 0 exactly, dB/dP = slope exactly; a scene with it is "
     "refused (ValueError naming the stiffness)"),
    ("collinear joint pulled straight", "tip at x = L exactly, amplitude 0; d tip/dT = 0 = FD"),
    ("coincident joints (three ends at one point)", "converged; d tip/dF = FD (rel 1e-5)"),
    ("l_i/l_o = 0.5, soft outer (B_o/B_i = 1e-2)", "converged, the inner element nearly straight: chord/l_o = 0.5 "
     "(5e-3), amplitude < 5e-2 l_o"),
    ("tie at exactly zero slack", "tip at the layout (1e-7, the smoothing scale); d tip/d length finite, between "
     "the one-sided slopes (slack: 0; taut: -0.5), measured -0.25"),
    ("float32", "bulge and a rod solve in float32: finite values within 1e-3 of float64, finite gradients"),
]


def _fd(f, x, h):
    return (f(x + h) - f(x - h)) / (2 * h)


def _left(f, x, h):
    return (f(x) - f(x - h)) / h


def _right(f, x, h):
    return (f(x + h) - f(x)) / h


def test_the_table_has_every_hard_point_of_the_issue():
    names = " ".join(n for n, _ in HARD)
    for needle in ("locking", "peak stretch", "free bulge", "Euler load exactly", "above", "vanishing stiffness",
                   "collinear", "coincident", "0.5", "zero slack", "float32"):
        assert needle in names


# -- physics -----------------------------------------------------------------------------
@pytest.mark.parametrize("jm", [5.0, 97.2, 1e4])
def test_gent_near_locking(jm):
    tube = Tube(material=Gent(1.0, jm))
    lock = float(stretch_limit(tube))
    x = lock * (1 - 1e-6)
    p = float(pressure(tube, jnp.asarray(x)))
    assert math.isfinite(p) and p > float(pressure(tube, jnp.asarray(lock * (1 - 1e-3))))
    g = float(jax.grad(lambda l1: pressure(tube, l1))(jnp.asarray(x)))
    fd = _fd(lambda l1: float(pressure(tube, jnp.asarray(l1))), x, 1e-9 * lock)
    assert math.isfinite(g) and g == pytest.approx(fd, rel=1e-5)


@pytest.mark.slow  # compiles and finite differences: 5-60 s each; the thorough run
@pytest.mark.parametrize("jm", [20.0, 1e4])
def test_plateau_gradient_in_jm(jm):
    def p_prop(j):
        return bulge(Tube(material=Gent(1.0, j))).p_prop

    r = bulge(Tube(material=Gent(1.0, jm)))
    assert math.isfinite(float(r.p_prop)) and 0 < float(r.drop) < 1
    g = float(jax.grad(p_prop)(jnp.asarray(jm)))
    fd = _fd(lambda j: float(p_prop(jnp.asarray(j))), jm, 1e-5 * jm)
    assert math.isfinite(g) and g == pytest.approx(fd, rel=1e-4)


@pytest.fixture(scope="module")
def latex_tube():
    tube = Tube(material=latex())
    return tube, bulge(tube)


@pytest.mark.slow  # compiles and finite differences: 5-60 s each; the thorough run
def test_shell_exactly_at_the_peak_stretch(latex_tube):
    tube, free = latex_tube
    x = float(free.lambda_peak)
    r = bulge(tube, jnp.asarray(x))
    assert float(r.drop) == 0.0 and float(r.p_prop) == pytest.approx(float(free.p_peak), rel=1e-12)
    drop = lambda s: float(bulge(tube, jnp.asarray(s)).drop)  # noqa: E731
    g = float(jax.grad(lambda s: bulge(tube, s).drop)(jnp.asarray(x)))
    left, right = _left(drop, x, 1e-7), _right(drop, x, 1e-7)
    assert left == 0.0 and right > 0 and math.isfinite(g)
    assert g == 0.0  # the left-hand derivative (documented): x = lambda_peak is on the SHELL_BELOW_PEAK side


@pytest.mark.slow  # compiles and finite differences: 5-60 s each; the thorough run
def test_shell_exactly_at_the_free_bulge(latex_tube):
    tube, free = latex_tube
    x = float(free.lambda_bulge_hoop)
    r = bulge(tube, jnp.asarray(x))
    assert float(r.drop) == pytest.approx(float(free.drop), abs=1e-9)
    drop = lambda s: float(bulge(tube, jnp.asarray(s)).drop)  # noqa: E731
    g = float(jax.grad(lambda s: bulge(tube, s).drop)(jnp.asarray(x)))
    left, right = _left(drop, x, 1e-6), _right(drop, x, 1e-6)
    assert abs(right) <= 1e-9 and math.isfinite(g)
    assert g == pytest.approx(left, rel=1e-2, abs=1e-6)  # the left-hand derivative (documented)


# -- rods --------------------------------------------------------------------------------
N = 16


@pytest.fixture(scope="module")
def euler():
    m = assemble(pinned_elastica_scene(np.pi**2), N)
    straight = solve(m)
    return m, straight


def _with_force(m, F):
    return eqx.tree_at(lambda mm: mm.scene.loads[0].force, m, jnp.stack([-F, 0.0 * F]))


@pytest.mark.slow  # compiles and finite differences: 5-60 s each; the thorough run
def test_euler_load_exactly(euler):
    m, straight = euler
    assert bool(straight.converged) and float(chord_amplitude(straight.nodes[0])) < 1e-12
    assert abs(float(straight.min_eigenvalue)) < 5e-3

    def amp(F):
        return chord_amplitude(solve(_with_force(m, F), stability=False).nodes[0])

    g = float(jax.grad(amp)(jnp.asarray(np.pi**2)))
    fd = _fd(lambda F: float(amp(jnp.asarray(F))), np.pi**2, 1e-4)
    assert math.isfinite(g) and g == pytest.approx(0.0, abs=1e-9) and fd == pytest.approx(0.0, abs=1e-9)


@pytest.mark.slow  # compiles and finite differences: 5-60 s each; the thorough run
def test_euler_load_just_above(euler):
    """``F = 1.05 F_c``: the bent branch; amplitude against the elastica's closed form, gradient
    against central differences (each solve warm-started on the same branch)."""
    from jaxdeploy.rods.scenes.elastica import elastica_closed_form

    m, straight = euler
    F0 = 1.05 * np.pi**2
    m1 = _with_force(m, jnp.asarray(F0))
    bent = solve(m1, perturb(m, straight, 0.3), stability=False)
    assert bool(bent.converged)

    def amp(F):
        return chord_amplitude(solve(_with_force(m, F), bent, stability=False).nodes[0])

    a = float(amp(jnp.asarray(F0)))
    ref = elastica_closed_form(1.0, 1.0, force=F0)
    assert a == pytest.approx(float(ref.amplitude), rel=5e-2)  # N = 16 segments
    g = float(jax.grad(amp)(jnp.asarray(F0)))
    fd = _fd(lambda F: float(amp(jnp.asarray(F))), F0, 1e-5)
    assert math.isfinite(g) and g == pytest.approx(fd, rel=1e-4)


def test_vanishing_stiffness_at_zero_pressure():
    law = LinearStiffness(0.0, 1e-8)
    assert float(law(0.0)) == 0.0
    assert float(jax.grad(law)(jnp.asarray(0.0))) == 1e-8
    with pytest.raises(ValueError, match="bending stiffness"):
        Scene([Element("a", 0.1, "p", law)], [Supply("p", 0.0)],
              supports=[Support("c", "clamped", "a", 0.0, (0.0, 0.0))])


@pytest.mark.slow  # compiles and finite differences: 5-60 s each; the thorough run
def test_collinear_joint_pulled_straight():
    def scene(T):
        return Scene([Element("a", 0.5, "p", ConstantStiffness(1.0)),
                      Element("b", 0.5, "p", ConstantStiffness(1.0), start=(0.5, 0.0))], [Supply("p", 0.0)],
                     joints=[Joint("j", "rigid", [("a", 1.0), ("b", 0.0)])],
                     supports=[Support("pin", "pinned", "a", 0.0, (0.0, 0.0)),
                               Support("rol", "roller", "b", 1.0, (1.0, 0.0), 0.0)],
                     loads=[PointLoad("f", "b", 1.0, jnp.stack([T, 0.0 * T]))])
    m = assemble(scene(1.0), N)

    def tip(T):
        eq = solve(eqx.tree_at(lambda mm: mm.scene.loads[0].force, m, jnp.stack([T, 0.0 * T])), stability=False)
        return eq.nodes[1, -1, 0] + chord_amplitude(eq.nodes[0])

    assert float(tip(jnp.asarray(1.0))) == pytest.approx(1.0, abs=1e-12)
    g = float(jax.grad(tip)(jnp.asarray(1.0)))
    fd = _fd(lambda T: float(tip(jnp.asarray(T))), 1.0, 1e-3)
    assert g == pytest.approx(0.0, abs=1e-9) and fd == pytest.approx(0.0, abs=1e-9)


@pytest.mark.slow  # compiles and finite differences: 5-60 s each; the thorough run
def test_coincident_joints():
    """Three elements from one point (a pinned three-member joint at coincident ends), the
    first clamped; a load at the tip of the third."""
    law = ConstantStiffness(1e-3)
    els = [Element("a", 0.2, "p", law), Element("b", 0.1, "p", law, start=(0.2, 0.0), angle=0.5),
           Element("c", 0.1, "p", law, start=(0.2, 0.0), angle=-0.5)]

    def scene(F):
        return Scene(els, [Supply("p", 0.0)],
                     joints=[Joint("j", "rigid", [("a", 1.0), ("b", 0.0), ("c", 0.0)])],
                     supports=[Support("s", "clamped", "a", 0.0, (0.0, 0.0))],
                     loads=[PointLoad("f", "c", 1.0, jnp.stack([0.0 * F, -F]))])
    m = assemble(scene(1e-3), N)

    def tip(F):
        eq = solve(m.with_scene(scene(F)), stability=False)
        return eq.nodes[2, -1, 1], eq

    (y, eq), g = jax.value_and_grad(tip, has_aux=True)(jnp.asarray(1e-3))
    assert bool(eq.converged) and math.isfinite(float(y))
    fd = _fd(lambda F: float(tip(jnp.asarray(F))[0]), 1e-3, 1e-6)
    assert float(g) == pytest.approx(fd, rel=1e-5)


@pytest.mark.slow  # compiles and finite differences: 5-60 s each; the thorough run
def test_loop_half_length_soft_outer():
    from jaxdeploy.rods.scenes.loop import loop_sweep

    (row,) = loop_sweep(0.5, [1e-2], n_segments=N)
    assert row["converged"]
    assert row["chord_over_lo"] == pytest.approx(0.5, abs=5e-3)
    assert 0 <= row["amplitude_over_lo"] < 5e-2


@pytest.mark.slow  # compiles and finite differences: 5-60 s each; the thorough run
def test_tie_at_exactly_zero_slack():
    """Two parallel clamped cantilevers 0.1 m apart, tips tied with a tie of exactly 0.1 m (zero
    slack at the layout), a small pull on the lower tip: the tie is exactly at its kink."""
    law = ConstantStiffness(1e-3)

    def scene(length):
        return Scene([Element("a", 0.3, "p", law), Element("b", 0.3, "p", law, start=(0.0, 0.1))],
                     [Supply("p", 0.0)],
                     supports=[Support("ca", "clamped", "a", 0.0, (0.0, 0.0)),
                               Support("cb", "clamped", "b", 0.0, (0.0, 0.1))],
                     ties=[Tie("m", ("a", 1.0), ("b", 1.0), length)])
    m = assemble(scene(0.1), N)

    def tip(length):
        eq = solve(m.with_scene(scene(length)), stability=False)
        return eq.nodes[0, -1, 1], eq

    (y, eq), g = jax.value_and_grad(tip, has_aux=True)(jnp.asarray(0.1))
    assert bool(eq.converged) and float(y) == pytest.approx(0.0, abs=1e-7)  # the tie's smoothing scale, 1e-7
    # one-sided slopes from points beyond the smoothing region on each side (h >> 1e-7)
    f = lambda L: float(tip(jnp.asarray(L))[0])  # noqa: E731
    h = 1e-4
    left = (f(0.1 - h) - f(0.1 - 2 * h)) / h  # taut: shortening the tie lifts a by half of it
    right = (f(0.1 + 2 * h) - f(0.1 + h)) / h  # slack: nothing moves
    assert left == pytest.approx(-0.5, abs=1e-3)
    assert right == pytest.approx(0.0, abs=1e-6)  # zero up to the smoothing's tail
    assert math.isfinite(float(g)) and min(left, right) - 1e-6 <= float(g) <= max(left, right) + 1e-6


@pytest.mark.slow  # compiles and finite differences: 5-60 s each; the thorough run
def test_float32_values_and_gradients():
    t64 = Tube(material=latex())
    d64 = float(bulge(t64, 2.46).drop)
    g64 = float(jax.grad(lambda s: bulge(t64, s).drop)(jnp.asarray(2.46)))
    with jax.enable_x64(False):
        t32 = jax.tree_util.tree_map(lambda x: jnp.asarray(x, jnp.float32), t64)
        d32 = bulge(t32, jnp.asarray(2.46, jnp.float32)).drop
        g32 = jax.grad(lambda s: bulge(t32, s).drop)(jnp.asarray(2.46, jnp.float32))
        assert d32.dtype == jnp.float32 and math.isfinite(float(g32))
        m = assemble(pinned_elastica_scene(0.5 * np.pi**2), 8)
        eq = solve(m, stability=False)
        assert eq.y.dtype == jnp.float32 and bool(eq.converged)
        gF = jax.grad(lambda F: solve(_with_force(m, F), stability=False).nodes[0, -1, 0])(
            jnp.asarray(0.5 * np.pi**2, jnp.float32))
        assert math.isfinite(float(gF))
    assert float(d32) == pytest.approx(d64, abs=1e-3)
    assert float(g32) == pytest.approx(g64, rel=1e-2, abs=1e-3)
