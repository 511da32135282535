"""The reports in a real browser: Debian's chromium, headless, driven by Playwright.

Each report of every kind of output set loads with no console error and no request beyond the
file itself, every image decodes, and every number of its tables reads back as the value in the
JSON file it names. Each replay (the Panda's run, the comparison on the Panda, the two-link run)
renders a frame that is not blank, and the frames at the first and the last sample differ.

Chromium is started by the test with a fresh profile and stopped by it; every wait is bounded.
The tests skip, saying why, only where /usr/bin/chromium is absent (``.ci/run`` installs it).
"""

from __future__ import annotations

import base64
import io
import json
import math
import os
import shutil

import _report_sets
import numpy as np
import pytest

CHROMIUM = shutil.which("chromium") or ("/usr/bin/chromium" if os.path.exists("/usr/bin/chromium") else None)
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         # WebGL without a GPU: Chromium renders it with SwiftShader only when asked to
         "--enable-unsafe-swiftshader", "--use-angle=swiftshader"]
TIMEOUT_MS = 60_000

pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="chromium is not installed (apt-get install chromium)")


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        context = p.chromium.launch_persistent_context(
            str(tmp_path_factory.mktemp("chromium-profile")), executable_path=CHROMIUM, headless=True, args=FLAGS,
            timeout=TIMEOUT_MS, viewport={"width": 1200, "height": 900})
        context.set_default_timeout(TIMEOUT_MS)
        try:
            yield context
        finally:
            context.close()


@pytest.fixture(scope="module")
def sets(tmp_path_factory):
    return _report_sets.sets(tmp_path_factory.getbasetemp() / "report-sets")


def open_page(context, path):
    """Open ``path``; returns the page and the lists of console errors and of other requests."""
    page = context.new_page()
    url = path.resolve().as_uri()
    errors, requests = [], []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(str(e)))

    def gate(route):
        if route.request.url == url:
            route.continue_()
        else:
            requests.append(route.request.url)
            route.abort()

    page.route("**/*", gate)
    page.on("request", lambda r: requests.append(r.url) if r.url != url and not r.url.startswith("data:") else None)
    page.goto(url, wait_until="load")
    return page, errors, requests


@pytest.mark.parametrize("kind", list(_report_sets.WRITERS))
def test_report_loads_offline_and_its_tables_equal_the_json(browser, sets, kind):
    folder = sets[kind]
    page, errors, requests = open_page(browser, folder / "report.html")
    try:
        images = page.eval_on_selector_all("img", "els => els.map(e => [e.complete, e.naturalWidth, e.naturalHeight])")
        cells = page.eval_on_selector_all("td[data-src]", "els => els.map(e => [e.dataset.src, e.dataset.path, e.textContent])")
        links = page.eval_on_selector_all("ul.files a", "els => els.map(e => e.getAttribute('href'))")
    finally:
        page.close()
    assert errors == [] and requests == []
    pngs = sorted(p.name for p in folder.glob("*.png"))
    assert len(images) == len(pngs) > 0
    assert all(done and w > 0 and h > 0 for done, w, h in images)
    assert len(cells) >= 8
    files = {}
    for src, path, text in cells:
        data = files.setdefault(src, json.loads((folder / src).read_text()))
        value = data
        for part in path.split("/"):
            value = value[int(part)] if isinstance(value, list) else value[part]
        assert isinstance(value, (int, float)), (src, path, value)
        shown = float(text)
        # the page shows 4 significant digits: a relative error of at most 5e-4
        assert math.isclose(shown, value, rel_tol=5.1e-4, abs_tol=1e-300), (src, path, text, value)
    assert set(links) >= set(pngs) | {f.name for f in folder.glob("*.json")}
    assert all((folder / link).is_file() for link in links)


def _canvas(page):
    url = page.evaluate("document.getElementById('view').toDataURL('image/png')")
    import matplotlib.image

    rgb = matplotlib.image.imread(io.BytesIO(base64.b64decode(url.split(",", 1)[1])), format="png")[..., :3]
    return np.asarray(rgb, dtype=float)


@pytest.mark.parametrize("kind", ["panda", "compare", "simulate"])
def test_replay_renders_and_the_arm_moves(browser, sets, kind):
    page, errors, requests = open_page(browser, sets[kind] / "replay.html")
    try:
        page.wait_for_function("window.replay && window.replay.ready")
        frames = page.evaluate("replay.frames")
        page.evaluate("replay.show(0)")
        first = _canvas(page)
        page.evaluate("replay.show(replay.frames - 1)")
        last = _canvas(page)
        arms = page.eval_on_selector_all("#arms label", "els => els.map(e => e.textContent)")
    finally:
        page.close()
    assert errors == [] and requests == []
    assert frames >= 2
    background = np.all(first > 0.99, axis=-1)  # the clear colour is white
    assert background.mean() < 0.99, "the first frame is blank"
    assert (~background).mean() > 0.01
    changed = np.any(np.abs(first - last) > 0.05, axis=-1).mean()
    assert changed > 0.002, f"the first and the last frame differ in only {changed:.2%} of the pixels"
    if kind == "compare":
        assert arms == ["fcfsmc", "nftsmc", "pd-gravity", "reference q_d"]
    else:
        assert arms[-1] == "reference q_d" and len(arms) == 2
