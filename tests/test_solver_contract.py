"""Every public solver keeps the failure convention of ``jaxdeploy.results``: a ``throw``
parameter defaulting to ``False`` and a result carrying a ``RESULTS`` member (``result``), and
``throw=True`` raises on a forced failure (one small case each: ``max_steps=1`` on a load no
single Newton step reaches, or a failed inflation step injected into the sequence)."""

import dataclasses
import importlib
import inspect

import jax.numpy as jnp
import numpy as np
import pytest

from jaxdeploy.results import RESULTS

#: Every public solver (module, name, the result type's module and name). A new solver is added here.
SOLVERS = [
    ("jaxdeploy.rods.planar.solve", "solve", "jaxdeploy.rods.planar.solve", "Equilibrium"),
    ("jaxdeploy.rods.planar.solve", "continuation", "jaxdeploy.rods.planar.solve", "Equilibrium"),
    ("jaxdeploy.rods.spatial", "solve", "jaxdeploy.rods.spatial", "Equilibrium"),
    ("jaxdeploy.rods.gridshell", "solve_gridshell", "jaxdeploy.rods.spatial", "Equilibrium"),
    ("jaxdeploy.rods.path", "deployment_path", "jaxdeploy.rods.path", "DeploymentPath"),
    ("jaxdeploy.rods.continuum", "solve_elastica_chord", "jaxdeploy.rods.continuum", "ContinuumResult"),
    ("jaxdeploy.rods.continuum", "solve_elastica_force", "jaxdeploy.rods.continuum", "ContinuumResult"),
    ("jaxdeploy.rods.continuum", "solve_cantilever", "jaxdeploy.rods.continuum", "ContinuumResult"),
    ("jaxdeploy.physics.inflation", "simulate", "jaxdeploy.physics.inflation", "Sequence"),
    ("jaxdeploy.physics.inflation", "deploy", "jaxdeploy.physics.inflation", "Sequence"),
    ("jaxdeploy.physics.bulging", "bulge", "jaxdeploy.physics.bulging", "BulgeResult"),
    ("jaxdeploy.physics.bulging", "maxwell", "jaxdeploy.physics.bulging", "BulgeResult"),
]


def _get(mod, name):
    return getattr(importlib.import_module(mod), name)


@pytest.mark.parametrize("mod, name, rmod, rname", SOLVERS, ids=[f"{m}.{n}" for m, n, _, _ in SOLVERS])
def test_every_solver_takes_throw_and_returns_a_result_member(mod, name, rmod, rname):
    fn = _get(mod, name)
    p = inspect.signature(fn).parameters.get("throw")
    assert p is not None and p.default is False and p.kind == p.KEYWORD_ONLY, f"{mod}.{name}: throw"
    res = _get(rmod, rname)
    fields = {f.name: f.type for f in dataclasses.fields(res)}
    assert "result" in fields, f"{rname} has no result field"
    # an equinox result holds a RESULTS member; the host-side path holds their names, per frame
    assert fields["result"] in (RESULTS, "RESULTS", list, "list"), (rname, fields["result"])


def _cantilever(F=2.0, n=4):
    from jaxdeploy.rods.planar.discrete import assemble
    from jaxdeploy.rods.planar.scene import Element, PointLoad, Scene, Supply, Support
    from jaxdeploy.rods.core.stiffness import ConstantStiffness

    sc = Scene([Element("c", 0.175, "P", ConstantStiffness(1e-3))], [Supply("P", 0.0)],
               supports=[Support("A", "clamped", "c", 0.0, (0.0, 0.0))],
               loads=[PointLoad("F", "c", 1.0, (0.0, -F))])
    return sc, assemble(sc, n)


def test_planar_solve_and_continuation_raise_with_throw():
    from jaxdeploy.rods import solve
    from jaxdeploy.rods.planar.solve import continuation, stack_models

    _, m = _cantilever()
    eq = solve(m, max_steps=1, stability=False)
    assert not bool(eq.converged) and isinstance(eq.result, RESULTS)
    with pytest.raises(Exception, match="did not converge"):
        solve(m, max_steps=1, stability=False, throw=True)
    with pytest.raises(Exception, match="a step did not converge"):
        continuation(stack_models([m, m]), max_steps=1, stability=False, linear_solver="dense", throw=True)


def _rod3(F):
    from jaxdeploy.rods.spatial import Load3, Rod3, Support3, assemble

    z, x = np.array([0, 0, 1.0]), np.array([1.0, 0, 0])
    P = np.array([[0, 0, 0], [1.0, 0, 0]])
    return assemble([Rod3(P, 1.0, normal=z)], [Support3("clamped", 0, 0, P[0], tangent=x, normal=z)],
                    [], [Load3(0, 1, np.array([0, 0, -F]))], n_segments=4)


def test_spatial_solve_raises_with_throw():
    from jaxdeploy.rods import solve

    m = _rod3(50.0)
    eq = solve(m, max_steps=1, linear_solver="sparse")  # one compilation: throw acts outside it
    assert not bool(eq.converged) and isinstance(eq.result, RESULTS)
    with pytest.raises(Exception, match="spatial"):
        solve(m, max_steps=1, linear_solver="sparse", throw=True)


def test_simulate_raises_with_throw_on_a_failed_step(monkeypatch):
    from _inflation_cases import injection, model
    from jaxdeploy.physics.inflation import sequence

    run = sequence._run

    def failing(*a):  # one step's pressure bracket "held no root"
        out, *rest = run(*a)
        return ({**out, "ok": jnp.zeros_like(out["ok"])}, *rest)

    m, inj = model("shelled"), injection()
    assert bool(sequence.simulate(m, inj, throw=True).ok)
    monkeypatch.setattr(sequence, "_run", failing)
    assert sequence.simulate(m, inj).result == RESULTS.bracket_failed
    with pytest.raises(Exception, match="simulate"):
        sequence.simulate(m, inj, throw=True)


@pytest.mark.slow
def test_deployment_path_raises_with_throw():
    from jaxdeploy.rods.path import deployment_path

    sc, _ = _cantilever(F=0.5)
    kw = dict(frames=2, n_segments=4, inflation_steps=8, max_refine=0, max_steps=1, linear_solver="dense")
    pr = deployment_path(sc, **kw)
    assert not pr.ok and all(r in RESULTS._name_to_item for r in pr.result)
    with pytest.raises(RuntimeError, match="deployment_path: frames"):
        deployment_path(sc, throw=True, **kw)


def test_gridshell_solve_passes_throw_to_the_spatial_solve(monkeypatch):
    """``solve_gridshell`` is the spatial solve of the shell's model (whose ``throw`` is tested
    above): it hands ``throw`` on. The full gridshell solve with a forced failure is in the slow set."""
    from jaxdeploy.rods.gridshell import shell as S

    seen = {}
    monkeypatch.setattr(S, "check_shell", lambda shell: None)
    monkeypatch.setattr(S, "solve", lambda model, **kw: seen.update(kw) or "eq")
    fake = type("Shell", (), {"model": "model"})()
    assert S.solve_gridshell(fake, throw=True, max_steps=3) == "eq"
    assert seen == {"stability": True, "throw": True, "max_steps": 3}


@pytest.mark.slow
def test_gridshell_solve_raises_with_throw():
    from jaxdeploy.rods.gridshell import gridshell, solve_gridshell
    from jaxdeploy.rods.gridshell.nets import chebyshev_net, hemisphere, step_for_cells
    from jaxdeploy.rods.scenes.three_point import DEFAULT_LAW

    s = hemisphere(0.25)
    shell = gridshell(chebyshev_net(s, step_for_cells(s, 2)), s, DEFAULT_LAW, pressure=5e4, segments=1)
    eq = solve_gridshell(shell, max_steps=1, stability=False)
    assert not bool(eq.converged) and isinstance(eq.result, RESULTS)
    with pytest.raises(Exception, match="spatial"):
        solve_gridshell(shell, max_steps=1, stability=False, throw=True)
