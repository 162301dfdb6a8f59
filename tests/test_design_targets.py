"""Target outlines from files (CSV, SVG) and the sampling-density independence of the outline
objective: the same curve from CSV, from SVG and resampled gives the same optimum."""

import os
import sys

import jax
import numpy as np
import pytest

sys.path.insert(0, os.path.dirname(__file__))
from _design_reference import cantilever_outline, cantilever_scene  # noqa: E402

from jaxdeploy.design import objectives as O  # noqa: E402
from jaxdeploy.design.spec import parse_spec  # noqa: E402
from jaxdeploy.design.spec_run import run_spec  # noqa: E402
from jaxdeploy.design.targets import PX_IN_M, load_csv, load_svg, load_target  # noqa: E402

TARGET = cantilever_outline(0.1, 1e-4 + 1e-8 * 5e4, 0.12)
SPAN = float(np.ptp(TARGET, axis=0).max())


def _svg(body, size='width="200mm" height="100mm" viewBox="0 0 200 100"'):
    return f'<svg xmlns="http://www.w3.org/2000/svg" {size}>{body}</svg>'


def _polyline_svg(points_m, unit_m=1e-3, ident="outline", extra=""):
    """Points in m drawn in mm user units (y down), as a polyline."""
    pts = " ".join(f"{x / unit_m:.17g},{-y / unit_m:.17g}" for x, y in points_m)
    return _svg(f'<polyline id="{ident}" points="{pts}" fill="none"/>{extra}')


# -- CSV -------------------------------------------------------------------------------------
def test_csv_header_comments_scale_offset_closed(tmp_path):
    p = tmp_path / "t.csv"
    p.write_text("# traced from a sketch\nx_mm, y_mm\n0, 0\n10, 0\n\n10, 5  # corner\n")
    a = load_csv(p, scale=1e-3, offset=(1.0, 2.0), closed=True)
    np.testing.assert_allclose(a, [[1, 2], [1.01, 2], [1.01, 2.005], [1, 2]])
    np.testing.assert_allclose(load_target(p, scale=1e-3), a[:3] - [1.0, 2.0])


@pytest.mark.parametrize("text,msg", [
    ("x,y\na,b\n0,0\n", "line 2"), ("0,0\n1\n", "line 2"), ("0,0,0\n1,1,1\n", "line 1"),
    ("x,y\n0,0\n", "at least 2 points"), ("0,0\nnan,1\n", "finite"), ("0,0\n0,0\n", "degenerate"),
])
def test_csv_errors_name_the_file_and_line(tmp_path, text, msg):
    p = tmp_path / "bad.csv"
    p.write_text(text)
    with pytest.raises(ValueError, match=msg) as err:
        load_csv(p)
    assert "bad.csv" in str(err.value)


def test_target_file_errors(tmp_path):
    with pytest.raises(ValueError, match="does not exist"):
        load_target(tmp_path / "none.csv")
    (tmp_path / "t.txt").write_text("0,0\n1,1\n")
    with pytest.raises(ValueError, match="must end in one of"):
        load_target(tmp_path / "t.txt")
    with pytest.raises(ValueError, match="scale must be a finite number > 0"):
        load_csv(_write(tmp_path / "ok.csv", "0,0\n1,1\n"), scale=-1.0)


def _write(p, text):
    p.write_text(text)
    return p


# -- SVG -------------------------------------------------------------------------------------
def test_svg_polyline_in_physical_units_matches_csv(tmp_path):
    p = _write(tmp_path / "t.svg", _polyline_svg(TARGET))
    a = load_svg(p)  # 200mm-wide drawing with a 0..200 viewBox: 1 user unit = 1 mm
    np.testing.assert_allclose(a, TARGET, rtol=0, atol=1e-15)


def test_svg_transform_path_curves_polygon_and_ids(tmp_path):
    body = ('<g transform="translate(10,20) scale(2)"><path id="p" d="M 0 0 L 10 0 C 20 0 20 10 10 10"/></g>'
            '<polygon id="tri" points="0,0 10,0 0,10"/>')
    p = _write(tmp_path / "t.svg", _svg(body, 'viewBox="0 0 100 100"'))  # no physical size: px = user units
    a = load_svg(p, element_id="p", scale=1.0, flip_y=False, curve_samples=8)
    np.testing.assert_allclose(a[:2], [[10, 20], [30, 20]], atol=1e-12)  # transform applied to the line
    np.testing.assert_allclose(a[-1], [30, 40], atol=1e-12)  # Bezier end point
    assert a.shape == (2 + 8, 2)
    tri = load_svg(p, element_id="tri", scale=0.001)
    np.testing.assert_allclose(tri, [[0, 0], [0.01, 0], [0, -0.01], [0, 0]], atol=1e-15)  # closed, y up
    with pytest.raises(ValueError, match="id must be given when the drawing has 2"):
        load_svg(p)
    with pytest.raises(ValueError, match="ids are \\['p', 'tri'\\]"):
        load_svg(p, element_id="q")
    two = _write(tmp_path / "two.svg", _svg('<path id="s" d="M 0 0 L 1 0 M 2 0 L 3 0"/>'))
    with pytest.raises(ValueError, match="several subpaths"):
        load_svg(two)
    bad = _write(tmp_path / "bad.svg", "<svg><polyline points=")
    with pytest.raises(ValueError, match="bad.svg"):
        load_svg(bad)
    import svgelements

    assert abs(PX_IN_M * float(svgelements.Length("1mm").value(ppi=96.0)) - 1e-3) < 1e-18
    assert PX_IN_M == pytest.approx(0.0254 / 96, rel=1e-6)


_dist = jax.jit(O.arclength_distance)
_vdist = jax.jit(O.curve_distance)


def test_objective_does_not_depend_on_curve_sampling(tmp_path):
    """A Bezier target sampled at 8 and 64 points per curve, and a polyline with points
    inserted: the objective of one model outline agrees to quadrature accuracy."""
    p = _write(tmp_path / "c.svg", _svg('<path id="c" d="M 0 0 C 30 0 60 20 90 40"/>'))
    coarse = load_svg(p, curve_samples=16)
    fine = load_svg(p, curve_samples=128)
    finest = load_svg(p, curve_samples=1024)
    model = finest[::32] + np.array([0.0, 2e-4])
    a, b, c = (float(_dist(model, t)) for t in (coarse, fine, finest))
    assert abs(b / c - 1) < 5e-3 and abs(b / c - 1) < abs(a / c - 1) / 20  # second order in the sample spacing
    # the same polyline with points inserted on its segments: 20 or 80 per segment, or 400 crowded
    # into its first segment. The arc-length distance converges; the old vertex mean follows the crowd.
    def insert(t, counts):
        parts = [t[:1]]
        for (p, q), n in zip(zip(t[:-1], t[1:]), counts):
            f = np.linspace(0, 1, n + 2)[1:-1]
            parts += [p + f[:, None] * (q - p), q[None]]
        return np.concatenate(parts)

    k = coarse.shape[0] - 1
    t20, t80, crowd = insert(coarse, [20] * k), insert(coarse, [80] * k), insert(coarse, [400] + [20] * (k - 1))
    d20, d80, dc = (float(_dist(model, t)) for t in (t20, t80, crowd))
    v20, vc = (float(_vdist(model, t)) for t in (t20, crowd))
    assert abs(d80 / d20 - 1) < 1e-3 and abs(dc / d20 - 1) < 1e-3
    assert abs(vc / v20 - 1) > 0.05


# -- the same curve from CSV, SVG and resampled gives the same optimum ----------------------
def _run(target):
    spec = {"scene": cantilever_scene(0.12, 8e4, 0.12), "n_segments": 16,
            "parameters": [{"key": "length/a", "lower": 0.02, "upper": 0.5},
                           {"key": "pressure/pa", "lower": 1e3, "upper": 1e6}],
            "objectives": [{"kind": "outline", "target": target}], "optimizer": {"steps": 100}}
    return run_spec(parse_spec(spec, "."), progress=False)


@pytest.fixture(scope="module")
def csv_svg_runs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("targets")
    csv = folder / "t.csv"
    np.savetxt(csv, TARGET, delimiter=",", header="x,y", comments="", fmt="%.17g")
    svg = _write(folder / "t.svg", _polyline_svg(TARGET, unit_m=1e-4, extra='<path id="other" d="M0 0 L 5 5"/>'))
    a = _run({"file": str(csv)})
    # 1 user unit = 1 mm of the drawing = 96/25.4 px, and stands for 1e-4 m
    b = _run({"file": str(svg), "id": "outline", "scale": 1e-4 / (1e-3 / PX_IN_M)})
    return a, b


@pytest.mark.slow
def test_csv_and_svg_targets_give_the_same_optimum(csv_svg_runs):
    a, b = csv_svg_runs
    assert a.status in ("ftol", "gtol") and b.status in ("ftol", "gtol")
    assert abs(a.values["length/a"] - b.values["length/a"]) < 1e-6 * SPAN
    assert abs(a.values["pressure/pa"] / b.values["pressure/pa"] - 1) < 1e-6
    assert np.abs(a.outputs["outline"] - b.outputs["outline"]).max() < 1e-6 * SPAN


@pytest.mark.slow
def test_resampled_target_gives_the_same_optimum(csv_svg_runs):
    a, _ = csv_svg_runs
    rng = np.random.default_rng(1)  # 0-8 points inserted at random in each segment: same curve, 5x denser
    parts = [TARGET[:1]]
    for p, q in zip(TARGET[:-1], TARGET[1:]):
        f = np.sort(rng.uniform(0, 1, rng.integers(0, 9)))
        parts.append(p + f[:, None] * (q - p))
        parts.append(q[None])
    dense = np.concatenate(parts)
    assert dense.shape[0] > 4 * TARGET.shape[0]
    c = _run({"points": dense.tolist()})
    assert c.status in ("ftol", "gtol")
    assert abs(a.values["length/a"] - c.values["length/a"]) < 1e-6 * SPAN
    assert np.abs(a.outputs["outline"] - c.outputs["outline"]).max() < 1e-6 * SPAN
