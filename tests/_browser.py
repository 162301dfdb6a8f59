"""Chromium (Debian's package) driven by Playwright for the browser tests: skip with the reason
when either is absent (``.ci/run`` installs both and runs these tests explicitly)."""

from __future__ import annotations

import contextlib
import os
import shutil

import pytest

CHROMIUM_PATHS = ("/usr/bin/chromium", "/usr/bin/chromium-browser")
# software WebGL (SwiftShader) in a headless machine without a GPU; root needs --no-sandbox
CHROMIUM_ARGS = ["--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--no-sandbox"]


def chromium_path():
    for p in CHROMIUM_PATHS:
        if os.path.exists(p):
            return p
    return shutil.which("chromium")


def require_browser():
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        pytest.skip("browser test needs Playwright (pip install playwright); .ci/run installs it")
    if chromium_path() is None:
        pytest.skip("browser test needs Chromium (apt-get install chromium); .ci/run installs it")


class Page:
    """One offline page load: ``errors`` (console errors and page exceptions) and ``failed``
    (requests that failed, every one of them outside the file system when offline)."""

    def __init__(self, page):
        self.page, self.errors, self.failed = page, [], []
        page.on("console", lambda m: self.errors.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda e: self.errors.append(str(e)))
        page.on("requestfailed", lambda r: self.failed.append(r.url))


@contextlib.contextmanager
def offline_browser():
    """A headless Chromium context with the network switched off; yields a ``new_page()``
    factory of :class:`Page`."""
    require_browser()
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium_path(), args=CHROMIUM_ARGS)
        try:
            ctx = browser.new_context(offline=True, viewport={"width": 1280, "height": 800})
            yield lambda: Page(ctx.new_page())
        finally:
            browser.close()
