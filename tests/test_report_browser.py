"""The generated reports in a real headless Chromium (Debian ``chromium`` + ``chromedriver``).

Opened from disk (``file://``) with every network feature of the browser off: the test fails on
any console error (SEVERE browser log entry), a broken image, a missing or empty figure, an alert
(a ``<script>`` in a case description must be text, not code), and saves a full-page screenshot
of each report under ``reports/test-artifacts/`` (path printed).

Chromium missing: skipped locally with the reason, failed under CI (``CI`` set), like the yade
marker in conftest.py. Selenium's own driver download is never used: the driver and the browser
are the Debian ones (``/usr/bin/chromedriver``, ``/usr/bin/chromium``).
"""
from __future__ import annotations

import importlib.util
import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
ARTIFACTS = ROOT / "reports" / "test-artifacts"
CHROMIUM = "/usr/bin/chromium"
CHROMEDRIVER = "/usr/bin/chromedriver"
CHROME_ARGS = ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
               "--disable-component-update", "--disable-sync", "--no-first-run",
               "--disable-default-apps", "--disable-extensions", "--disable-quic",
               "--disable-dev-shm-usage", "--window-size=1280,1000")

pytestmark = pytest.mark.browser


def _helpers():
    """tests/test_report.py's builders, loaded by path (works under any pytest import mode)."""
    spec = importlib.util.spec_from_file_location("_report_test_helpers",
                                                  Path(__file__).with_name("test_report.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _browser_missing_reason():
    for path, pkg in ((CHROMIUM, "chromium"), (CHROMEDRIVER, "chromium-driver")):
        if not (os.path.isfile(path) and os.access(path, os.X_OK)):
            return f"{path} not found: install the Debian package {pkg} (make system-deps)"
    try:
        import selenium  # noqa: F401
    except ImportError:
        return "selenium is not installed: pip install -e '.[test]'"
    return None


def _skip_or_fail() -> None:
    reason = _browser_missing_reason()
    if reason is None:
        return
    if os.environ.get("CI"):
        pytest.fail("CI must run the browser test: " + reason)
    pytest.skip(reason)


@pytest.fixture(autouse=True)
def _require_browser(request):
    if request.node.get_closest_marker("browser") is not None:
        _skip_or_fail()


@pytest.fixture(scope="module")
def driver(tmp_path_factory):
    _skip_or_fail()          # set up before the autouse fixture (module scope): same rule here
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    os.environ.setdefault("SE_OFFLINE", "true")    # never let Selenium Manager reach out
    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    for a in CHROME_ARGS:
        opts.add_argument(a)
    opts.add_argument(f"--user-data-dir={tmp_path_factory.mktemp('chromium-profile')}")
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    drv = webdriver.Chrome(service=Service(executable_path=CHROMEDRIVER), options=opts)
    drv.set_page_load_timeout(60)
    yield drv
    drv.quit()


@pytest.fixture(scope="module")
def reports(tmp_path_factory):
    from harness.report import write_reports

    h = _helpers()
    out = tmp_path_factory.mktemp("reports")
    h.synthetic_results(out, tmp_path_factory.mktemp("work"))
    h.missing_results(out)
    index = write_reports(out)
    return {"out": out, "index": index, "helpers": h}


def _open(driver, path: Path) -> list:
    """Load ``path``; returns the browser log entries of that load."""
    driver.get_log("browser")                     # drop what came before
    driver.get(path.resolve().as_uri())
    assert driver.execute_script("return document.readyState") == "complete"
    _no_alert(driver)
    return driver.get_log("browser")


def _no_alert(driver) -> None:
    from selenium.common.exceptions import NoAlertPresentException

    try:
        alert = driver.switch_to.alert
    except NoAlertPresentException:
        return
    text = alert.text
    alert.dismiss()
    pytest.fail(f"the page raised an alert ({text!r}): a script from a case file ran")


def _severe(entries: list) -> list:
    return [e for e in entries if e.get("level") == "SEVERE"]


def _broken_images(driver) -> list:
    return driver.execute_script(
        "return Array.from(document.images).filter(i => !(i.complete && i.naturalWidth > 0))"
        ".map(i => i.closest('figure') ? i.closest('figure').id : i.alt);")


def _screenshot(driver, name: str) -> Path:
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    height = driver.execute_script("return Math.ceil(document.documentElement.scrollHeight)")
    driver.set_window_size(1280, min(max(int(height), 800), 16000))
    path = ARTIFACTS / f"report_{name}.png"
    assert driver.save_screenshot(str(path)), path
    driver.set_window_size(1280, 1000)
    print(f"screenshot: {path}")
    return path


def test_full_report_renders_every_figure(driver, reports):
    from selenium.webdriver.common.by import By
    from harness.report import FIGURE_IDS

    h = reports["helpers"]
    page = reports["out"] / h.SYNTHETIC / "report.html"
    log = _open(driver, page)
    assert not _severe(log), _severe(log)
    assert not _broken_images(driver)
    for fid in FIGURE_IDS + ("fig-divergence",):
        fig = driver.find_element(By.ID, fid)
        imgs = fig.find_elements(By.TAG_NAME, "img")
        assert imgs, f"{fid} has no image"
        size = driver.execute_script("return [arguments[0].naturalWidth, arguments[0].naturalHeight,"
                                     " arguments[0].getBoundingClientRect().width]", imgs[0])
        assert size[0] > 100 and size[1] > 100 and size[2] > 100, (fid, size)
        assert fig.find_element(By.TAG_NAME, "figcaption").text.strip()
    # the description's <script> is text on the page, and no script element exists
    desc = driver.find_element(By.ID, "case-description")
    assert desc.is_displayed() and h.SCRIPT in desc.text
    assert driver.execute_script("return document.scripts.length") == 0
    assert h.SCRIPT in driver.find_element(By.ID, "case-text").text
    # verdicts read without colour
    table = driver.find_element(By.ID, "checks-table").text
    assert "PASS" in table and "FAIL" in table and "NOT COMPUTED" in table
    shot = _screenshot(driver, h.SYNTHETIC)
    assert shot.stat().st_size > 50_000


def test_report_with_missing_figures_says_so(driver, reports):
    from selenium.webdriver.common.by import By
    from harness.report import FIGURE_IDS

    h = reports["helpers"]
    log = _open(driver, reports["out"] / h.MISSING / "report.html")
    assert not _severe(log), _severe(log)
    assert not _broken_images(driver)
    for fid in FIGURE_IDS:
        fig = driver.find_element(By.ID, fid)
        assert fig.get_attribute("data-status") == "missing"
        assert "not available" in fig.text and fig.is_displayed()
    _screenshot(driver, h.MISSING)


def test_index_links_open(driver, reports):
    from selenium.webdriver.common.by import By

    h = reports["helpers"]
    log = _open(driver, reports["index"])
    assert not _severe(log), _severe(log)
    rows = driver.find_elements(By.CSS_SELECTOR, "#cases tbody tr")
    assert {r.get_attribute("data-case") for r in rows} == {h.SYNTHETIC, h.MISSING}
    assert h.SCRIPT in driver.find_element(By.ID, "cases").text
    _screenshot(driver, "index")
    link = driver.find_element(By.LINK_TEXT, h.SYNTHETIC)
    link.click()
    _no_alert(driver)
    assert driver.find_element(By.ID, "case-name").text == h.SYNTHETIC
    assert not _severe(driver.get_log("browser"))


@pytest.mark.parametrize("case", ["paper_4000", "paper_yade_2000"])
def test_committed_paper_report_states_each_observable(driver, case):
    """The committed reports/paper reports open cleanly and say, per observable, whether the paper
    is reproduced and why (harness.paper_results, findings.yaml)."""
    import json

    from selenium.webdriver.common.by import By
    from harness.report import FIGURE_IDS

    page = ROOT / "reports" / "paper" / case / "report.html"
    log = _open(driver, page)
    assert not _severe(log), _severe(log)
    assert not _broken_images(driver)
    assert all(driver.find_element(By.ID, fid).get_attribute("data-status") == "ok"
               for fid in FIGURE_IDS)
    items = driver.find_elements(By.CSS_SELECTOR, "#paper-statements li")
    comparison = json.loads((page.parent / "comparison.json").read_text())
    observables = {c["observable"] for c in comparison["checks"] if c["against"] == "paper"}
    assert {li.get_attribute("data-observable") for li in items} == observables
    for li in items:
        assert li.is_displayed() and "Why:" in li.text and "measured:" in li.text
        assert li.get_attribute("data-verdict") in ("reproduced", "not reproduced", "partly reproduced")
    _screenshot(driver, case)


def test_knobs_page_draws_every_front(driver, tmp_path):
    """The all-knobs page of a family of two sweeps (tests/test_knobs.py's builder) opens
    cleanly, draws one front per observable as an inline SVG and shows its cheapest-setting
    table."""
    from selenium.webdriver.common.by import By

    from harness.models import load_result
    from harness.report.knobs_report import write_knobs_report

    spec = importlib.util.spec_from_file_location("_knobs_test_helpers",
                                                  Path(__file__).with_name("test_knobs.py"))
    knobs = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(knobs)
    knobs._family(tmp_path)
    sweeps = [load_result(p, "sweep") for p in sorted(tmp_path.glob("sweeps/*/sweep.json"))]
    page = write_knobs_report(tmp_path / "sweeps", sweeps)
    log = _open(driver, page)
    assert not _severe(log), _severe(log)
    fronts = driver.find_elements(By.CSS_SELECTOR, "figure.front")
    assert [f.get_attribute("id") for f in fronts] == ["knobs-front-h1-solid_fraction"]
    svg = fronts[0].find_element(By.TAG_NAME, "svg")
    assert svg.is_displayed() and svg.size["width"] > 100 and svg.size["height"] > 100
    rows = driver.find_elements(By.CSS_SELECTOR, "#knobs-cheapest tbody tr")
    assert len(rows) == 3 and all(r.is_displayed() for r in rows)
    added = driver.find_elements(By.CSS_SELECTOR, "#knobs-added tbody tr td")
    assert [c.text for c in added][:1] == ["solid_fraction"] and len(added) == 4
    _screenshot(driver, "knobs")
