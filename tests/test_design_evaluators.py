"""One evaluator family (function, bulge, scene, chain, gridshell): each says what it evaluates,
its sizes and declared effects, and (given design values) the result of a solve there; every
design entry point takes ``throw`` and reports a ``RESULTS`` member."""

import os
import sys
import warnings

import jax.numpy as jnp
import numpy as np
import pytest

sys.path.insert(0, os.path.dirname(__file__))
from test_design_optimize import rosenbrock  # noqa: E402

from jaxdeploy import design as D  # noqa: E402
from jaxdeploy.results import RESULTS  # noqa: E402

KEYS = ("kind", "evaluates", "sizes", "effects", "last_solve")


def _rosen(start=(-1.0, 1.5)):
    space = D.DesignSpace((D.Param("x/a", start[0]), D.Param("x/b", start[1])))
    return D.Problem(space, D.FunctionEvaluator(rosenbrock), D.Objective({"fit": D.TargetValue("r", [0.0, 0.0])}))


def test_function_and_bulge_diagnostics():
    from jaxdeploy.physics.inflation.paper import paper_tube

    f = D.FunctionEvaluator(rosenbrock).diagnostics({"x/a": 1.0, "x/b": 1.0})
    assert tuple(f) == KEYS and f["kind"] == "function" and "rosenbrock" in f["evaluates"]
    assert f["last_solve"] == {"converged": True, "solver_iterations": 0, "residual": 0.0, "result": "successful"}
    ev = D.BulgeEvaluator(paper_tube(), ("shell_ratio/a", "shell_ratio/b"))
    b = ev.diagnostics()
    assert b["kind"] == "bulge" and b["sizes"] == {"shells": 2} and b["effects"] == ["bulging"]
    assert b["last_solve"] is None  # nothing solved without values
    b = ev.diagnostics({"shell_ratio/a": 2.46, "shell_ratio/b": 3.0})
    assert b["last_solve"]["converged"] and b["last_solve"]["result"] == "successful"


def test_scene_and_chain_diagnostics():
    from jaxdeploy.apps.examples.design import demo_problem
    from jaxdeploy.design.spec import parse_spec
    from test_design_spec import _base

    prob = demo_problem(n_segments=4, terms=("tip",))
    d = prob.evaluator.diagnostics(prob.space.initial_values())
    assert d["kind"] == "scene" and d["sizes"]["elements"] == 2 and d["sizes"]["segments_per_element"] == 4
    assert d["sizes"]["unknowns"] == prob.evaluator.model.n_y and d["effects"][0] == "bending"
    solve = d["last_solve"]
    assert solve["converged"] and solve["solver_iterations"] >= 1 and 0 <= solve["residual"] < 1e-8
    spec = _base()
    spec["tube"] = "paper"
    spec["parameters"].append({"key": "shell_ratio/a", "initial": 2.4, "lower": 1.5, "upper": 4.0})
    chain = parse_spec(spec, ".").problem().evaluator.diagnostics()
    assert chain["kind"] == "chain" and chain["sizes"]["shells"] == 1 and chain["effects"][-1] == "bulging"
    assert chain["sizes"]["elements"] == 1 and "bulging" not in d["effects"]  # declared only with shells


def test_gridshell_evaluator_summary_without_a_solve():
    from jaxdeploy.design.gridshell import GridshellEvaluator
    from jaxdeploy.rods.gridshell import gridshell
    from jaxdeploy.rods.gridshell.nets import chebyshev_net, hemisphere, step_for_cells

    s = hemisphere(0.25)
    net = chebyshev_net(s, step_for_cells(s, 2))
    shell = gridshell(net, s, 0.01)
    n = len(shell.element_lengths)
    keys = tuple(f"log_length/e{i:05d}" for i in range(n))
    ev = GridshellEvaluator(shell, s, jnp.zeros((5, 2)), keys)
    d = ev.diagnostics()
    assert d["kind"] == "gridshell" and d["sizes"]["elements"] == n and d["last_solve"] is None
    assert d["effects"] == list(shell.model.effects) and "gravity" not in d["effects"]  # no weight declared
    with pytest.raises(ValueError, match="lacks"):
        ev.check(D.DesignSpace((D.Param("log_length/e00000", 0.0),)))


def test_optimize_reports_a_results_member_and_throws_on_request():
    prob = _rosen()
    short = D.optimize(prob, steps=1, progress=False)
    assert short.status == "max_steps" and short.result == RESULTS.max_steps_reached and not short.converged
    with pytest.raises(RuntimeError, match="maximum number of steps.*max_steps"):
        D.optimize(prob, steps=1, progress=False, throw=True)
    done = D.optimize(prob, steps=200, progress=False, target_loss=1e-12, throw=True)
    assert done.result == RESULTS.successful and done.converged


@pytest.mark.slow
def test_run_spec_and_multistart_throw():
    from jaxdeploy.design.spec import parse_spec
    from jaxdeploy.design.spec_run import run_spec
    from test_design_spec import _base

    spec = parse_spec(_base(), ".")
    res = run_spec(spec, steps=0, progress=False)
    assert res.result == RESULTS.max_steps_reached and res.report["status"] == "max_steps"
    with pytest.raises(RuntimeError, match="design run 'cantilever'"):
        run_spec(spec, steps=0, progress=False, throw=True)
    with pytest.raises(ValueError, match="starts must be an integer >= 1"):
        run_spec(spec, starts=0)
    prob = _rosen()
    space = D.DesignSpace((D.Param("x/a", -1.0, -2.0, 2.0), D.Param("x/b", 1.5, -2.0, 2.0)))
    with pytest.raises(RuntimeError, match="multistart"):
        D.multistart(lambda sp: D.optimize(prob.with_space(sp), steps=1, progress=False), space, 2, progress=False,
                     throw=True)


def test_correction_result_alias_warns():
    import jaxdeploy.design.gridshell as G

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert G.CorrectionResult is G.LengthCorrection
    assert any(issubclass(w.category, DeprecationWarning) for w in caught)
    assert "converged" in dir(G.LengthCorrection) and "result" in G.LengthCorrection.__annotations__
