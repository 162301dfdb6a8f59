"""The bulging subcommands: JSON schema, SI conversion, figures."""

import json

import pytest

from jaxdeploy.apps.cli import main


def test_bulge_json_schema_and_values(capsys):
    assert main(["bulge", "--jm", "97.2", "--shell-ratio", "2.0", "9.0", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert next(iter(out)) == "schema" and out["schema"] == "jaxdeploy.bulge/1"
    u = out["unconstrained"]
    for key in ("lambda_peak", "p_peak", "p_prop", "drop", "lambda_bulge_hoop", "lambda_bulge_axial", "lambda_unbulged_hoop"):
        assert isinstance(u[key], float), key
    assert u["lambda_bulge_hoop"] == pytest.approx(5.79, abs=0.02)
    assert [s["shell_ratio"] for s in out["shells"]] == [2.0, 9.0]
    for s in out["shells"]:
        assert set(s) >= {"shell_ratio", "p_prop", "drop", "lambda_bulge_axial"}
    assert out["shells"][0]["drop"] < 0.1 * u["drop"]
    assert out["shells"][1]["drop"] == pytest.approx(u["drop"])


@pytest.mark.slow
def test_bulge_si_values(capsys):
    args = ["bulge", "--shell-ratio", "2.46", "--mu", "6e5", "--thickness", "0.3e-3", "--radius", "3.7e-3", "--json"]
    assert main(args) == 0
    out = json.loads(capsys.readouterr().out)
    scale = 6e5 * 0.3e-3 / 3.7e-3
    assert out["unconstrained"]["p_peak_pa"] == pytest.approx(out["unconstrained"]["p_peak"] * scale, rel=1e-12)
    assert out["shells"][0]["p_prop_pa"] == pytest.approx(out["shells"][0]["p_prop"] * scale, rel=1e-12)


def test_neo_hookean_like_json_has_no_nan(capsys):
    assert main(["bulge", "--jm", "5", "--json"]) == 0
    text = capsys.readouterr().out
    assert "NaN" not in text and "Infinity" not in text
    assert json.loads(text)["unconstrained"]["p_prop"] is None  # inf (no instability) -> null


def test_bad_cli_input_is_reported(capsys):
    assert main(["bulge", "--shell-ratio", "0.5", "--json"]) == 2
    assert "shell_ratio" in capsys.readouterr().err


@pytest.mark.slow  # 12 s: figure writing is covered by default in test_inflation_cli.py, test_scenes_wing.py and test_plot_path.py
def test_figures_are_written(tmp_path):
    mc = tmp_path / "mc.png"
    pv = tmp_path / "pv.png"
    assert main(["master-curve", "--out", str(mc), "--points", "9"]) == 0
    assert main(["pv", "--out", str(pv)]) == 0
    assert mc.stat().st_size > 10_000 and pv.stat().st_size > 10_000
