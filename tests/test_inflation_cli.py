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


def test_deploy_rejects_bad_input(capsys):
    assert main(["deploy", "--tubes", "0", "--json"]) == 2
    assert "--tubes must be an integer >= 1" in capsys.readouterr().err
    assert main(["deploy", "--shell-ratio", "0.5", "--json"]) == 2
    assert "shell_radius must be > the core radius" in capsys.readouterr().err
