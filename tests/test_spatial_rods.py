"""Spatial Kirchhoff rods (jaxdeploy.rods.spatial) against closed forms, convergence, gradients.

Closed forms used:
* tip-loaded cantilever (dead load P normal to the clamp), Bisshopp and Drucker, Q. Appl.
  Math. 3, 272 (1945): with the tip slope phi, ``B theta'^2 / 2 = P (sin phi - sin theta)``,
  so ``L = sqrt(B / 2P) I[1]``, ``x_tip = sqrt(2 B sin(phi) / P)``,
  ``deflection = sqrt(B / 2P) I[sin]``, ``I[f] = int_0^phi f(t) / sqrt(sin phi - sin t) dt``;
* the pinned elastica (``docs/theory/rods.md#elastica-closed-forms``; ``elastica_closed_form``);
* a clamped, unloaded rod of natural curvature kappa0 is a circular arc;
* a cantilever under a small self weight w deflects by ``w L^4 / (8 B)``.
"""

import math
import warnings

import equinox as eqx
import jax
import jax.numpy as jnp
import lineax as lx
import numpy as np
import pytest
from scipy.integrate import IntegrationWarning, quad
from scipy.optimize import brentq

from jaxdeploy.rods.continuum import elastica_closed_form
from jaxdeploy.rods.spatial import Joint3, Load3, Rod3, Support3, assemble, solve

B, L = 1.0, 1.0


def _I(phi, fn):
    def g(t):
        if phi - t > 1e-9:
            return fn(t) * math.sqrt((phi - t) / (math.sin(phi) - math.sin(t)))
        return fn(t) / math.sqrt(math.cos(phi))
    with warnings.catch_warnings():  # quadpack flags roundoff at the requested 1e-12: accurate anyway
        warnings.simplefilter("ignore", IntegrationWarning)
        return quad(g, 0, phi, weight="alg", wvar=(0, -0.5), epsabs=1e-13, epsrel=1e-12, limit=500)[0]


def cantilever_closed_form(P):
    phi = brentq(lambda p: math.sqrt(B / (2 * P)) * _I(p, lambda t: 1.0) - L, 1e-6, math.pi / 2 - 1e-6, xtol=1e-15)
    return math.sqrt(2 * B * math.sin(phi) / P), math.sqrt(B / (2 * P)) * _I(phi, math.sin)


def cantilever(P, n, weight=None, kappa0=None):
    rod = Rod3(np.array([[0, 0, 0], [L, 0, 0.0]]), B, normal=(0, 1, 0), weight=weight, kappa0=kappa0)
    clamp = Support3("clamped", 0, 0, np.zeros(3), tangent=np.array([1.0, 0, 0]), normal=np.array([0, 1.0, 0]))
    loads = [Load3(0, 1, np.array([0, 0, -P]))] if P else []
    return assemble([rod], [clamp], loads=loads, segments=n)


def _set_load(model, P):
    f = np.array([[0.0, 0.0, -P]]) if isinstance(P, float) else jnp.stack([0.0 * P, 0.0 * P, -P])[None]
    return eqx.tree_at(lambda m: m.load_force, model, jnp.asarray(f))


@pytest.fixture(scope="module")
def cant16():
    return cantilever(3.0, 16)


def test_cantilever_matches_bisshopp_drucker(cant16, count_compiles):
    eq = solve(cant16)
    assert bool(eq.converged) and float(eq.max_axial_strain) <= 1e-8
    x, d = cantilever_closed_form(3.0)
    tip = np.asarray(eq.nodes[-1])
    assert abs(tip[0] - x) < 6e-4 and abs(-tip[2] - d) < 3e-4  # O(h^2), h = L / 16
    assert abs(tip[1]) < 1e-12  # stays in its plane
    with count_compiles() as c:  # a new load is a new leaf value: no recompilation
        eq1 = solve(_set_load(cant16, 1.0))
    assert c["n"] == 0 and bool(eq1.converged)
    x1, d1 = cantilever_closed_form(1.0)
    assert abs(float(eq1.nodes[-1, 0]) - x1) < 6e-4 and abs(-float(eq1.nodes[-1, 2]) - d1) < 6e-4


@pytest.mark.slow
def test_gradient_matches_finite_differences(cant16):
    def tip_drop(P, scale):
        m = _set_load(cant16, P)
        m = eqx.tree_at(lambda m: (m.pair_B, m.pair_C), m, (m.pair_B * scale, m.pair_C * scale))
        return -solve(m).nodes[-1, 2]

    g = jax.grad(tip_drop, argnums=(0, 1))(3.0, 1.0)
    eps = 1e-5
    fdP = (tip_drop(3.0 + eps, 1.0) - tip_drop(3.0 - eps, 1.0)) / (2 * eps)
    fdB = (tip_drop(3.0, 1.0 + eps) - tip_drop(3.0, 1.0 - eps)) / (2 * eps)
    np.testing.assert_allclose(g[0], fdP, rtol=1e-6)
    np.testing.assert_allclose(g[1], fdB, rtol=1e-6)
    # scale invariance: the drop depends on P / B only, so P dd/dP = -B dd/dB
    np.testing.assert_allclose(3.0 * g[0], -g[1], rtol=1e-8)


def _elastica(n, theta0=1.0):
    cf = elastica_closed_form(B, L, end_slope=theta0)
    F, chord, amp = cf.force, cf.chord, cf.amplitude
    rod = Rod3(np.array([[0, 0, 0], [L / 2, 0, 0], [L, 0, 0.0]]), B, normal=(0, 0, 1))
    m = assemble([rod], [Support3("pinned", 0, 0, np.zeros(3)),
                         Support3("roller", 0, 2, np.array([L, 0, 0.0]), axis=np.array([1.0, 0, 0]))],
                 loads=[Load3(0, 2, np.array([-F, 0, 0]))], segments=n)
    E = m.n_edges
    th = 0.8 * theta0 * np.cos(np.pi * (np.arange(E) + 0.5) / E)  # first mode, in the xy plane
    phi = np.zeros((E, 3))
    phi[:, 2] = 2 * np.tan(th / 2)
    # spinning about the chord and a uniform twist are exact symmetries: minimum-norm steps
    eq = solve(m, jnp.concatenate([jnp.zeros(3), jnp.asarray(phi.ravel())]), stability=True,
                linear_solver=lx.SVD())
    return eq, chord, amp


@pytest.mark.slow
def test_planar_elastica_through_the_3d_model_converges_at_second_order():
    errs = []
    for n in (8, 16, 32):
        eq, chord, amp = _elastica(n)
        assert bool(eq.converged) and bool(eq.stable)
        X = np.asarray(eq.nodes)
        # the planar answer: all nodes in one plane through the chord (the solve may spin the
        # plane about the chord, an exact symmetry of the pinned-roller rod)
        assert np.linalg.svd(X - X.mean(0), compute_uv=False)[2] < 1e-12
        errs.append((abs(np.max(np.abs(X[:, 1])) - amp), abs(X[-1, 0] - chord)))
    errs = np.asarray(errs)
    assert errs[1, 0] < 2e-3 and errs[1, 1] < 4e-3
    order = np.log2(errs[:-1] / errs[1:])
    assert np.all(order > 1.9), order


@pytest.mark.slow
def test_cantilever_converges_at_second_order():
    x, d = cantilever_closed_form(3.0)
    errs = []
    for n in (16, 32, 64):
        tip = np.asarray(solve(cantilever(3.0, n)).nodes[-1])
        errs.append((abs(tip[0] - x), abs(-tip[2] - d)))
    errs = np.asarray(errs)
    assert np.all(np.log2(errs[:-1] / errs[1:]) > 1.7), errs


@pytest.mark.slow
def test_natural_curvature_gives_the_circular_arc_and_gravity_the_linear_sag():
    k = 2.0  # natural Darboux vector along d2: bends in the plane of d1 (= y) and the tangent
    m = cantilever(0.0, 16, kappa0=(0.0, k, 0.0))
    assert "natural_curvature" in m.effects and "gravity" not in m.effects
    eq = solve(m)
    tip = np.asarray(eq.nodes[-1])
    # arc of radius 1/k in the x-(d1 or -d1) plane, chord 2 sin(kL/2)/k
    np.testing.assert_allclose(np.linalg.norm(tip), 2 * math.sin(k * L / 2) / k, rtol=3e-3)  # O((k h)^2)
    assert abs(tip[2]) < 1e-12
    w = 1e-4
    m = cantilever(0.0, 16, weight=w)
    assert "gravity" in m.effects
    sag = -float(solve(m).nodes[-1, 2])
    np.testing.assert_allclose(sag, w * L**4 / (8 * B), rtol=6e-3)  # midpoint quadrature: (h / L)^2


def test_effects_are_declared():
    m = cantilever(3.0, 2)
    assert m.effects == ("bending", "twist", "point_loads") and m.weight is None and m.pair_k0 is None


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: Rod3(np.zeros((1, 3)), 1.0), "rod points"),
        (lambda: Rod3(np.array([[0, 0, 0], [1, 0, 0.0]]), -1.0), "rod B"),
        (lambda: Rod3(np.array([[0, 0, 0], [1, 0, 0.0]]), 1.0, lengths=0.0), "rod lengths"),
        (lambda: Rod3(np.array([[0, 0, 0], [1, 0, float("nan")]]), 1.0), "rod points"),
        (lambda: assemble([Rod3(np.array([[0, 0, 0], [1, 0, 0.0]]), 1.0)], segments=0), "segments"),
        (lambda: assemble([Rod3(np.array([[0, 0, 0], [1, 0, 0.0]]), 1.0)],
                          [Support3("glued", 0, 0, np.zeros(3))]), "kind"),
        (lambda: assemble([Rod3(np.array([[0, 0, 0], [1, 0, 0.0]]), 1.0)],
                          [Support3("pinned", 0, 5, np.zeros(3))]), "node"),
        (lambda: assemble([Rod3(np.array([[0, 0, 0], [1, 0, 0.0]]), 1.0)] * 2, (),
                          [Joint3("scissor", ((0, 0), (1, 0), (1, 1)))]), "members"),
    ],
)
def test_bad_input(make, match):
    with pytest.raises(ValueError, match=match):
        make()
