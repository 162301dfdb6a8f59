"""Gradients of every objective term and parameter family against central finite differences,
implicit against unrolled gradients, and a Taylor-remainder test (float64)."""

import equinox as eqx
import jax
import numpy as np
import pytest

from jaxdeploy.apps.examples import design as X

TERMS = ("outline", "chamfer", "tip", "amp", "range", "smooth")


def _terms_and_jac(problem, u, carry):
    def terms(u):
        _, (parts, _, new_carry, diag) = problem.loss(u, carry)
        return parts, (new_carry, diag)

    parts, aux = terms(u)
    jac = jax.jacrev(lambda v: terms(v)[0])(u)
    return parts, jac, aux


_terms_and_jac_jit = eqx.filter_jit(_terms_and_jac)


def _converged_carry(problem):
    """Converged equilibrium at the initial design (from the layout)."""
    u = problem.space.initial()
    _, _, (carry, diag) = _terms_and_jac_jit(problem, u, problem.init_carry())
    assert bool(diag["converged"])
    return u, carry


@pytest.fixture(scope="module")
def demo():
    problem = X.demo_problem()
    u, carry = _converged_carry(problem)
    return problem, u, carry


def _fd(problem, u, carry, h=1e-5):
    keys = list(u)
    out = {}
    for k in keys:
        up = dict(u, **{k: u[k] + h})
        um = dict(u, **{k: u[k] - h})
        fp, _, (_, dp) = _terms_and_jac_jit(problem, up, carry)
        fm, _, (_, dm) = _terms_and_jac_jit(problem, um, carry)
        assert bool(dp["converged"]) and bool(dm["converged"])
        out[k] = {t: (float(fp[t]) - float(fm[t])) / (2 * h) for t in fp}
    return out


def test_every_term_and_family_matches_central_differences(demo):
    problem, u, carry = demo
    parts, jac, _ = _terms_and_jac_jit(problem, u, carry)
    fd = _fd(problem, u, carry)
    keys = list(u)
    assert {k.split("/")[0] for k in keys} == {"length", "pressure"}
    for t in TERMS:
        g = np.array([float(jac[t][k]) for k in keys])
        f = np.array([fd[k][t] for k in keys])
        assert np.linalg.norm(g) > 0, t
        err = np.linalg.norm(g - f) / np.linalg.norm(g)
        assert err < 1e-5, (t, g, f, err)
    # the physics depends on both families (not only the regularisers)
    for k in keys:
        assert abs(float(jac["tip"][k])) > 1e-8, k


@pytest.mark.slow
def test_implicit_matches_unrolled_newton(demo):
    problem, u, carry = demo
    unrolled = X.demo_problem(adjoint="unrolled")
    # start the unrolled Newton off the solution: the converged state of a nearby design
    u_near = {k: v + 0.05 for k, v in u.items()}
    _, _, (carry_near, _) = _terms_and_jac_jit(problem, u_near, carry)
    parts_u, jac_u, (_, diag_u) = _terms_and_jac_jit(unrolled, u, carry_near)
    assert bool(diag_u["converged"])
    parts_i, jac_i, _ = _terms_and_jac_jit(problem, u, carry)
    for t in ("outline", "tip", "amp"):
        np.testing.assert_allclose(float(parts_u[t]), float(parts_i[t]), rtol=1e-10)
        gi = np.array([float(jac_i[t][k]) for k in u])
        gu = np.array([float(jac_u[t][k]) for k in u])
        assert np.linalg.norm(gi - gu) / np.linalg.norm(gi) < 1e-8, (t, gi, gu)


def test_taylor_remainder_decays_at_second_order(demo):
    problem, u, carry = demo
    parts, jac, _ = _terms_and_jac_jit(problem, u, carry)
    rng = np.random.default_rng(0)
    d = {k: float(v) for k, v in zip(u, rng.standard_normal(len(u)))}

    def total(p):
        return sum(w * float(p[n]) for n, w in zip(problem.objective.names, problem.objective.weights))

    J0 = total(parts)
    gd = sum(w * sum(float(jac[n][k]) * d[k] for k in u)
             for n, w in zip(problem.objective.names, problem.objective.weights))
    rem = []
    for eps in (4e-3, 2e-3, 1e-3, 5e-4):
        pe, _, _ = _terms_and_jac_jit(problem, {k: u[k] + eps * d[k] for k in u}, carry)
        rem.append(abs(total(pe) - J0 - eps * gd))
    ratios = np.array(rem[:-1]) / np.array(rem[1:])
    assert np.all((ratios > 3.5) & (ratios < 4.5)), (rem, ratios)
    # the first-order remainder alone (without the gradient) decays only linearly
    pe, _, _ = _terms_and_jac_jit(problem, {k: u[k] + 1e-3 * d[k] for k in u}, carry)
    assert abs(total(pe) - J0) > 10 * rem[2]


@pytest.fixture(scope="module")
def shell():
    problem, _, _ = X.shell_problem(start=2.6)
    u = problem.space.initial()
    return problem, u, problem.init_carry()


@pytest.mark.slow
def test_shell_ratio_family_matches_central_differences(shell):
    problem, u, carry = shell
    parts, jac, _ = _terms_and_jac_jit(problem, u, carry)
    fd = _fd(problem, u, carry, h=1e-5)
    k = "shell_ratio/network"
    for t in ("target", "margin"):
        g, f = float(jac[t][k]), fd[k][t]
        assert abs(g) > 0 and abs(g - f) / abs(g) < 1e-5, (t, g, f)
    # the margin is violated at R_s/R = 2.6 (drop too large), so the margin term is active
    assert float(parts["margin"]) > 0
