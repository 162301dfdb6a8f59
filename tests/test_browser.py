"""Browser tests (Chromium, offline, from disk): the gridshell's 3D viewer renders, has no console
error and its slider changes the frame; the docs' theory pages render their equations with no
failed request. Marked ``browser``: they skip without Chromium or Playwright, and ``.ci/run``
installs both and runs them explicitly (``-m browser``)."""

import io

import numpy as np
import pytest

from tests._browser import offline_browser, require_browser

pytestmark = pytest.mark.browser


@pytest.fixture(scope="module")
def viewer(tmp_path_factory):
    require_browser()
    pytest.importorskip("plotly")
    from jaxdeploy.apps.plot.viewer3d import write_viewer
    from jaxdeploy.rods.gridshell import gridshell
    from jaxdeploy.rods.gridshell.cutlist import layout_nodes
    from jaxdeploy.rods.gridshell.nets import chebyshev_net, paraboloid

    s = paraboloid(0.3, 0.15)
    net = chebyshev_net(s, 0.09)
    shell = gridshell(net, s, 0.01)
    X = layout_nodes(shell)
    flat = X * np.array([1.0, 1.0, 0.0])
    path = tmp_path_factory.mktemp("viewer") / "viewer.html"
    write_viewer(path, s, net, shell, [flat, 0.5 * (flat + X), X], labels=["flat", "half", "deployed"])
    return path, X


def test_viewer_renders_offline_and_its_slider_changes_the_frame(viewer):
    from PIL import Image

    path, X = viewer
    with offline_browser() as new_page:
        p = new_page()
        p.page.goto(path.as_uri())
        p.page.wait_for_selector("canvas", timeout=60000)
        p.page.wait_for_timeout(1000)
        gl = p.page.evaluate("""() => [...document.querySelectorAll('canvas')].map(c => [c.width, c.height,
            !!(c.getContext('webgl2') || c.getContext('webgl'))])""")
        assert any(w > 100 and h > 100 and ok for w, h, ok in gl), gl
        box = p.page.locator("canvas").first.bounding_box()
        img = np.asarray(Image.open(io.BytesIO(p.page.screenshot(clip=box))).convert("L"), float)
        assert img.std() > 5.0, "the WebGL canvas is blank"
        state = ("() => { const gd = document.getElementById('gridshell-viewer'); return [gd._fullLayout.sliders[0].active,"
                 " Math.max(...Array.from(gd._fullData[1].z).filter(v => v !== null))]; }")
        active, zmax = p.page.evaluate(state)
        assert active == 0 and abs(zmax) < 1e-12  # the first frame: the flat grid
        rail = p.page.locator("rect.slider-rail-touch-rect").bounding_box()
        p.page.mouse.click(rail["x"] + rail["width"] - 3, rail["y"] + rail["height"] / 2)
        p.page.wait_for_timeout(1000)
        active, zmax = p.page.evaluate(state)
        assert active == 2 and zmax == pytest.approx(X[:, 2].max(), rel=1e-12)  # the last: deployed
        assert p.errors == [] and p.failed == []


THEORY = ("materials-and-tubes", "bulging", "inflation", "rods", "path", "contact", "design", "gridshells")


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    """The docs built with mkdocs (strict) into a temporary folder."""
    require_browser()
    pytest.importorskip("mkdocs")
    import pathlib
    import subprocess
    import sys

    root = pathlib.Path(__file__).resolve().parents[1]
    out = tmp_path_factory.mktemp("site")
    r = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(out)], cwd=root,
                       capture_output=True, text=True, timeout=1200)
    assert r.returncode == 0, r.stderr[-3000:]
    return out


@pytest.mark.slow
@pytest.mark.parametrize("page", THEORY)
def test_theory_pages_render_their_equations_offline(site, page):
    with offline_browser() as new_page:
        p = new_page()
        p.page.goto((site / "theory" / f"{page}.html").as_uri())
        p.page.wait_for_function("() => window.MathJax && MathJax.startup && MathJax.startup.promise", timeout=60000)
        p.page.evaluate("() => MathJax.startup.promise")
        p.page.wait_for_timeout(500)
        n_math, n_done, raw, tex_left = p.page.evaluate("""() => {
            const m = [...document.querySelectorAll('.arithmatex')];
            return [m.length, m.filter(e => e.querySelector('mjx-container svg')).length,
                    m.filter(e => !e.querySelector('mjx-container')).map(e => e.textContent.slice(0, 60)),
                    document.querySelector('article').innerText.includes('\\\\(')];
        }""")
        assert n_done == n_math and not tex_left, raw[:5]  # every equation typeset, no raw TeX left
        assert n_math > 0 or page == "gridshells"  # the gridshell page writes its formulas as code
        assert p.errors == [] and p.failed == []
        # nothing requested from outside the site (fonts, scripts, styles): every resource is a file
        urls = p.page.evaluate("() => performance.getEntriesByType('resource').map(e => e.name)")
        assert all(u.startswith("file://") for u in urls), [u for u in urls if not u.startswith("file://")]


def test_reproduce_report_opens_clean_offline(tmp_path):
    require_browser()
    from jaxdeploy.apps.reproduce import reproduce

    reproduce(tmp_path, quick=True, only=["closed-end"], progress=False)
    with offline_browser() as new_page:
        p = new_page()
        p.page.goto((tmp_path / "report.html").as_uri())
        p.page.wait_for_load_state("load")
        imgs = p.page.evaluate("() => [...document.images].map(i => [i.complete, i.naturalWidth])")
        assert imgs and all(ok and w > 0 for ok, w in imgs), imgs
        assert p.errors == [] and p.failed == []
