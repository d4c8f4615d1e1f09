"""The explorer in a real Chromium (Debian's package, through Playwright) against a real
``shadelab explore`` server on a free loopback port.

The page is driven through its data-testid hooks; a view counts as redrawn when its
``data-version`` goes up (the page stamps it after Plotly or the <img> finished). The
first test also takes the explorer page's screenshot (docs/site/guide/explorer.md): into docs/explore.png when
SHADELAB_UPDATE_SCREENSHOT=1, else into a temporary folder (a test run leaves the
checkout as it was).
"""
import concurrent.futures
import os
import re
import shutil
import signal
import subprocess
import sys

import mitsuba as mi
import numpy as np
import pytest

from checks import REPOSITORY as REPO

FIT_JSON = os.path.join(REPO, "scenes", "materials", "rgl_golden_yellow_lafortune2.json")
SCREENSHOT = os.path.join(REPO, "docs", "explore.png")
UPDATE_SCREENSHOT = os.environ.get("SHADELAB_UPDATE_SCREENSHOT") == "1"
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
TIMEOUT_MS = 30_000

pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="no chromium: `make setup` installs it as root "
                                                          "(apt-get install -y chromium)")


@pytest.fixture(scope="module")
def server():
    """`shadelab explore --port 0 --no-browser FIT_JSON`; stopped with Ctrl-C (SIGINT) after."""
    proc = subprocess.Popen([sys.executable, "-m", "shadelab", "explore", "--no-browser", "--port", "0", FIT_JSON],
                            stderr=subprocess.PIPE, text=True, cwd=REPO)
    lines = []
    for line in proc.stderr:
        lines.append(line)
        match = re.search(r"serving (http://127\.0\.0\.1:\d+/)", line)
        if match:
            break
    else:
        pytest.fail(f"shadelab explore did not start: {''.join(lines)}")
    yield match.group(1)
    proc.send_signal(signal.SIGINT)
    rest = proc.communicate(timeout=30)[1]
    assert proc.returncode == 0, rest
    assert "stopped" in rest and "Traceback" not in rest


@pytest.fixture(scope="module")
def browser():
    from playwright.sync_api import sync_playwright
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
        yield b
        b.close()


class Page:
    """A page with every console error, page error and failed or refused request recorded."""

    def __init__(self, browser, url):
        self.page = browser.new_page(viewport={"width": 1400, "height": 1000})
        self.page.set_default_timeout(TIMEOUT_MS)
        self.problems = []
        self.page.on("console", lambda m: m.type == "error" and self.problems.append(f"console: {m.text}"))
        self.page.on("pageerror", lambda e: self.problems.append(f"page error: {e}"))
        self.page.on("requestfailed", lambda r: self.problems.append(f"failed: {r.url} {r.failure}"))
        self.page.on("response", lambda r: r.status >= 400 and self.problems.append(f"{r.status}: {r.url}"))
        self.page.goto(url)
        self.wait_drawn()

    def version(self, testid):
        return int(self.page.get_attribute(f"[data-testid={testid}]", "data-version") or 0)

    def wait_version(self, testid, above):
        self.page.wait_for_function(
            f"Number(document.querySelector('[data-testid={testid}]').dataset.version || 0) > {above}")

    def wait_drawn(self):
        for testid in ("slice-plot", "lobe-plot", "albedo-plot"):
            self.wait_version(testid, 0)
        self.page.wait_for_selector("[data-testid=sphere-image][data-spp='64']")

    def wait_idle(self):
        """Until every view has drawn the newest state (the page's own bookkeeping)."""
        self.page.wait_for_timeout(50)
        self.page.wait_for_function("window.shadelabExplore.idle()")

    def set_param(self, name, value):
        """Set a parameter's <input> and fire its change event, as a user releasing a slider."""
        self.page.eval_on_selector(f"[data-testid=param-{name}]",
                                   "(el, v) => { el.value = v; el.dispatchEvent(new Event('change')); }",
                                   str(value))

    def slice_y(self):
        return self.page.evaluate("document.querySelector('[data-testid=slice-plot]').data[1].y")


@pytest.fixture(scope="module")
def page(browser, server):
    """One page for the module's tests (a load draws every view: seconds on a busy machine)."""
    p = Page(browser, server)
    yield p
    p.page.close()


def test_page_loads_with_no_console_errors_and_no_failed_requests(page, tmp_path):
    """Runs first: the checks of the fresh page, then the explorer page's screenshot."""
    models = page.page.eval_on_selector("[data-testid=model-select]", "s => [...s.options].map(o => o.value)")
    assert {"phong", "blinnphong", "lafortune", "disney", "principled",
            "fitted: rgl_golden_yellow_lafortune2"} <= set(models)
    assert page.page.locator("[data-testid^=param-]").count() >= 3
    src = page.page.get_attribute("[data-testid=sphere-image]", "src")
    assert src.startswith("blob:")
    # Every script and style came from the app itself (no CDN).
    hosts = page.page.evaluate("[...document.querySelectorAll('script[src], link[href]')]"
                               ".map(e => new URL(e.src || e.href).host)")
    assert set(hosts) == {page.page.evaluate("location.host")}
    # The explorer page's screenshot: the fitted Lafortune with disney overlaid.
    page.page.select_option("[data-testid=model-select]", "fitted: rgl_golden_yellow_lafortune2")
    page.page.select_option("[data-testid=compare-select]", "disney")
    page.wait_idle()
    shot = SCREENSHOT if UPDATE_SCREENSHOT else str(tmp_path / "explore.png")
    page.page.screenshot(path=shot)
    assert os.path.getsize(shot) > 10_000
    assert page.problems == []
    page.page.select_option("[data-testid=compare-select]", "")
    page.wait_idle()


def test_changing_a_parameter_redraws_the_plot_and_the_sphere(page):
    page.page.select_option("[data-testid=model-select]", "phong")
    page.wait_idle()
    plot, sphere = page.version("slice-plot"), page.version("sphere-image")
    before = page.slice_y()
    old_src = page.page.get_attribute("[data-testid=sphere-image]", "src")
    page.set_param("exponent", 300)
    page.wait_version("slice-plot", plot)
    page.wait_version("sphere-image", sphere)
    page.page.wait_for_selector("[data-testid=sphere-image][data-spp='64']")
    after = page.slice_y()
    assert max(after) > 3 * max(before)            # a sharper, higher peak
    assert page.page.get_attribute("[data-testid=sphere-image]", "src") != old_src
    assert page.problems == []


def test_exported_xml_loads_in_mitsuba_with_the_values_set(page):
    page.page.select_option("[data-testid=model-select]", "disney")
    page.wait_idle()
    page.set_param("roughness", 0.25)
    page.set_param("metallic", 0.75)
    page.page.click("[data-testid=export-xml]")
    page.page.wait_for_function("document.querySelector('[data-testid=xml-output]').value.includes('roughness')")
    xml = page.page.input_value("[data-testid=xml-output]")
    params = mi.traverse(mi.load_string(xml.replace("<bsdf", '<bsdf version="3.0.0"', 1)))
    assert np.ravel(params["roughness.value"])[0] == pytest.approx(0.25)
    assert np.ravel(params["metallic.value"])[0] == pytest.approx(0.75)
    assert page.problems == []


def test_other_tabs_draw_their_views(page):
    for tab, testids in (("lights", ("spot-plot", "ies-plot")),
                         ("shading", ("shading-flat", "shading-gouraud", "shading-pixel"))):
        page.page.click(f"#tabs button[data-tab={tab}]")
        for testid in testids:
            page.wait_version(testid, 0)
    page.page.select_option("[data-testid=compare-select]", "principled")
    page.page.click("#tabs button[data-tab=compare]")
    for testid in ("compare-plot", "compare-a", "compare-b", "compare-diff"):
        page.wait_version(testid, 0)
    assert page.problems == []


def test_four_concurrent_clients_are_served(server):
    import httpx

    def client(k):
        with httpx.Client(base_url=server, timeout=60) as c:
            out = []
            for step in range(3):
                params = {"exponent": 10.0 + 20 * k + step}
                s = c.post("/api/slice", json={"model": "phong", "params": params, "n": 64})
                img = c.post("/api/sphere", json={"model": "phong", "params": params, "width": 64, "spp": 4})
                out.append((s.status_code, img.status_code, s.json()["f"], params))
            return out

    with concurrent.futures.ThreadPoolExecutor(4) as pool:
        results = list(pool.map(client, range(4)))
    with httpx.Client(base_url=server, timeout=60) as c:
        for out in results:
            for slice_status, image_status, f, params in out:
                assert (slice_status, image_status) == (200, 200)
                again = c.post("/api/slice", json={"model": "phong", "params": params, "n": 64}).json()["f"]
                assert f == again                  # nobody got another client's values
