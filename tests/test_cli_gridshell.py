"""``jaxdeploy gridshell``: error paths (fast) and the JSON of the issue (slow)."""

import json

import pytest

from jaxdeploy.apps.cli import main


def test_rejects_bad_options(capsys):
    assert main(["gridshell", "--cells", "1", "--no-plot"]) == 2
    assert "cells" in capsys.readouterr().err
    assert main(["gridshell", "--design", "--iterations", "0", "--no-plot"]) == 2
    assert "iterations" in capsys.readouterr().err
    assert main(["gridshell", "--radius", "-1", "--cells", "2", "--no-plot"]) == 2
    assert "radius" in capsys.readouterr().err
    assert main(["gridshell", "--weight", "-1", "--cells", "2", "--no-plot"]) == 2
    assert "weight" in capsys.readouterr().err


@pytest.mark.slow
def test_json_output(capsys, tmp_path):
    assert main(["gridshell", "--cells", "2", "--json", "--out", str(tmp_path)]) == 0
    out = json.loads(capsys.readouterr().out)
    net, dep = out["net"], out["deployed"]
    for k in ("cells", "step", "n_rods", "n_joints", "n_elements", "axis_half_extent", "diagonal_half_extent",
              "min_crossing_angle_deg", "max_crossing_angle_deg"):
        assert k in net
    for k in ("converged", "stable", "apex_height", "rms_distance", "max_distance", "max_axial_strain",
              "solve_seconds"):
        assert k in dep
    assert dep["converged"] and dep["max_axial_strain"] <= 1e-8
    assert abs(net["step"] - 3.141592653589793 * 0.25 / 4) < 1e-12
    assert len(out["figures"]) == 3 and (tmp_path / "gridshell.json").exists()


@pytest.mark.slow
def test_design_improves_on_the_chebyshev_lengths():
    from jaxdeploy.design.gridshell import correct_lengths
    from jaxdeploy.rods.gridshell import gridshell
    from jaxdeploy.rods.gridshell.nets import chebyshev_net, hemisphere, step_for_cells

    s = hemisphere(0.25)
    net = chebyshev_net(s, step_for_cells(s, 3))
    r = correct_lengths(gridshell(net, s, 0.01), net, s, iterations=4)
    assert r.converged and r.rms_distance_after < 0.8 * r.rms_distance_before
    assert all(b < a for a, b in zip(r.history, r.history[1:]))
    # a Problem run by the shared optimiser (L-BFGS), its outcome a RESULTS member
    from jaxdeploy.results import RESULTS

    assert r.result == RESULTS.successful and r.design.optimizer["method"] == "lbfgs"
    assert r.design.problem["evaluator"]["kind"] == "gridshell" and list(r.design.final["terms"]) == ["distance"]
