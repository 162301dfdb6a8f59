"""``jaxdeploy deploy``: JSON fields, nulls for tubes that never nucleate, the figure."""

from __future__ import annotations

import json

import numpy as np

from jaxdeploy.apps.cli import main


def test_deploy_json_bare_tubes_has_nulls(capsys):
    assert main(["deploy", "--tubes", "4", "--steps", "1500", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert next(iter(out)) == "schema" and out["schema"] == "jaxdeploy.deploy/1"
    assert set(out) >= {"nucleation_volumes", "order", "synchrony", "final_lengths", "max_volume_error"}
    assert out["order"] == [0]
    assert out["nucleation_volumes"][1:] == [None, None, None]
    assert out["nucleation_volumes"][0] > 0
    assert out["synchrony"] == 0.0
    assert out["max_volume_error"] < 1e-10


def test_deploy_json_shelled_with_fluctuations_and_figure(capsys, tmp_path):
    png = tmp_path / "fig.png"
    code = main(["deploy", "--tubes", "4", "--shell-ratio", "2.4594594594594597", "--fluctuation", "0.15",
                 "--seed", "1", "--steps", "1500", "--json", "--out", str(png)])
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    assert len(out["order"]) == 4 and out["synchrony"] > 0.9
    np.testing.assert_allclose(out["final_lengths"], 0.175, atol=1e-12)
    assert png.exists() and png.stat().st_size > 10_000
    from PIL import Image

    width, height = Image.open(png).size
    assert width > 1.2 * height  # two columns: core-shell beside the bare companion (Fig. 2d)


def test_side_by_side_figure_draws_bare_and_shelled(tmp_path):
    from jaxdeploy.apps.plot.inflation import deployment_figure
    from jaxdeploy.physics.inflation import deployment_model, full_deployment_volume, linear_injection, simulate
    from jaxdeploy.physics.inflation.paper import RADIUS, SHELL_RADIUS, paper_network

    shelled = deployment_model(paper_network(3, SHELL_RADIUS / RADIUS, 0.0))
    inj = linear_injection(1.02 * float(full_deployment_volume(shelled)[0]), 600)
    seqs = {"core-shell": simulate(shelled, inj), "balloon": simulate(deployment_model(paper_network(3, None, 0.0)), inj)}
    _, data = deployment_figure(seqs, tmp_path / "f.png", side_by_side=True)
    assert set(data) == {"core-shell", "balloon"}
    # bare tubes: one balloon takes all the volume; core-shell: every tube reaches its shell length
    assert np.count_nonzero(data["balloon"]["per_tube_cm"][-1] > 1.0) == 1
    assert np.all(data["core-shell"]["per_tube_cm"][-1] > 1.0)


def test_deploy_rejects_bad_input(capsys):
    assert main(["deploy", "--tubes", "0", "--json"]) == 2
    assert "--tubes must be an integer >= 1" in capsys.readouterr().err
    assert main(["deploy", "--shell-ratio", "0.5", "--json"]) == 2
    assert "shell_radius must be > the core radius" in capsys.readouterr().err
