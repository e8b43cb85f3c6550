"""The reproduction report and a run report, opened in a real (headless) Chromium.

The browser is the machine's Chromium and ChromeDriver (Debian packages ``chromium``
and ``chromium-driver``; ``.ci/run`` installs them when missing), driven through
Selenium with both paths given, so nothing is downloaded at run time. Without them
the tests skip, unless ``ADAPTRACK_REQUIRE_BROWSER=1`` (set by ``.ci/run``) makes the
absence a failure.
"""

from __future__ import annotations

import base64
import json
import os
import re
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

import pytest

from adaptrack.report import reproduce

#: Largest embedded figure (bytes of PNG): a full reproduction has about 100
#: figures, so this keeps report.html under about 6 MB (it was 10 MB with RGBA PNGs).
FIGURE_BUDGET = 60_000

_BROWSER = shutil.which("chromium") or shutil.which("chromium-browser")
_DRIVER = shutil.which("chromedriver")


def _need_browser() -> None:
    if _BROWSER and _DRIVER:
        return
    missing = "chromium" if not _BROWSER else "chromedriver"
    if os.environ.get("ADAPTRACK_REQUIRE_BROWSER") == "1":
        pytest.fail(f"{missing} is not installed (apt-get install chromium chromium-driver)")
    pytest.skip(f"{missing} is not installed (apt-get install chromium chromium-driver)")


@pytest.fixture(scope="module")
def reproduction(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("reproduction")
    reproduce(out, quick=True, scenarios=["ex3_8_1", "sec4_2_5"])
    return out


@pytest.fixture(scope="module")
def browser() -> Iterator[object]:
    _need_browser()
    webdriver = pytest.importorskip("selenium.webdriver")
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = str(_BROWSER)
    for arg in (
        "--headless=new",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--window-size=1280,1600",
        f"--user-data-dir={tempfile.mkdtemp(prefix='adaptrack-chromium-')}",
    ):
        options.add_argument(arg)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(str(_DRIVER)), options=options)
    try:
        yield driver
    finally:
        driver.quit()


def _open(driver, page: Path) -> None:
    driver.get(page.resolve().as_uri())
    driver.get_log("browser")  # drop what an earlier page left


def _console_errors(driver) -> list[str]:
    return [e["message"] for e in driver.get_log("browser") if e["level"] == "SEVERE"]


_IMAGES = """
return Array.from(document.images).map(function (img) {
  var box = img.getBoundingClientRect();
  return [img.alt, img.complete && img.naturalWidth > 0, box.width > 0 && box.height > 0];
});
"""

_BROKEN_LINKS = """
return Array.from(document.querySelectorAll('a[href^="#"]'))
  .map(function (a) { return decodeURIComponent(a.getAttribute("href").slice(1)); })
  .filter(function (id) { return !document.getElementById(id); });
"""

_SUMMARY = """
return Array.from(document.querySelectorAll("tr[data-role]")).map(function (tr) {
  return [tr.cells[0].textContent, tr.cells[1].textContent, tr.getAttribute("data-verdict"),
          tr.cells[3].textContent];
});
"""


def _shown(driver, selector: str) -> list[bool]:
    script = (
        "return Array.from(document.querySelectorAll(arguments[0]))"
        ".map(function (e) { return e.offsetParent !== null; });"
    )
    return driver.execute_script(script, selector)


def test_reproduction_report_in_chromium(browser, reproduction: Path):
    driver = browser
    _open(driver, reproduction / "report.html")
    assert _console_errors(driver) == []

    images = driver.execute_script(_IMAGES)
    assert images, "the report has no figures"
    assert [alt for alt, decoded, _ in images if not decoded] == []
    assert [alt for alt, _, visible in images if not visible] == []
    assert driver.execute_script(_BROKEN_LINKS) == []

    # one summary row per claims.json record, with the same verdict
    records = json.loads((reproduction / "claims.json").read_text())
    rows = driver.execute_script(_SUMMARY)
    assert sorted((s, c, v) for s, c, v, _ in rows) == sorted(
        (r["scenario"], r["claim"], r["verdict"]) for r in records
    )
    assert all(v == shown for _, _, v, shown in rows)

    # the verdict filter hides exactly the rows of the unticked verdict, everywhere
    verdicts = {v for _, _, v, _ in rows}
    hidden = sorted(verdicts)[0]
    box = driver.find_element("css selector", f'input[data-verdict-filter="{hidden}"]')
    box.click()
    assert not any(_shown(driver, f'tr[data-verdict="{hidden}"]'))
    others = [f'tr[data-verdict="{v}"]' for v in verdicts - {hidden}]
    assert all(all(_shown(driver, sel)) for sel in others)
    box.click()
    assert all(_shown(driver, f'tr[data-verdict="{hidden}"]'))

    # a link into a collapsed scenario opens it
    driver.execute_script("document.querySelectorAll('details.scenario')[0].open = false;")
    first_claim = driver.find_element("css selector", 'tr[data-role] a[href^="#claim-"]')
    target = first_claim.get_attribute("href").split("#", 1)[1]
    assert not driver.find_element("id", target).is_displayed()
    first_claim.click()
    assert driver.find_element("id", target).is_displayed()

    # a metrics table sorts by a numeric column
    table = driver.find_element("css selector", "section.scenario table.sortable")
    header = table.find_elements("css selector", "thead th")
    column = [h.text for h in header].index("RMS e1")
    header[column].click()
    cells = [
        r.find_elements("css selector", "td")[column].text
        for r in table.find_elements("css selector", "tbody tr")
    ]
    numbers = [float(c) for c in cells if re.fullmatch(r"[-+0-9.e]+", c)]
    assert numbers == sorted(numbers)

    driver.save_screenshot(str(reproduction / "report.png"))
    assert (reproduction / "report.png").stat().st_size > 0
    assert _console_errors(driver) == []


def test_run_report_in_chromium(browser, reproduction: Path):
    driver = browser
    folder = reproduction / "ex3_8_1"
    _open(driver, folder / "report.html")
    assert _console_errors(driver) == []
    images = driver.execute_script(_IMAGES)
    assert images and all(decoded and visible for _, decoded, visible in images)
    assert driver.execute_script(_BROKEN_LINKS) == []
    claims = json.loads((folder / "claims.json").read_text())
    rows = driver.execute_script(
        "return Array.from(document.querySelectorAll('tr[data-verdict]'))"
        ".map(function (tr) { return tr.getAttribute('data-verdict'); });"
    )
    assert sorted(rows) == sorted(c["verdict"] for c in claims)
    driver.save_screenshot(str(folder / "screenshot.png"))
    assert (folder / "screenshot.png").stat().st_size > 0


def test_report_is_self_contained_and_small(reproduction: Path):
    page = (reproduction / "report.html").read_text(encoding="utf-8")
    # nothing fetched from the network or another file: no src/href to anything but
    # data URIs and in-page anchors (the plants.md/json links are to files beside it)
    refs = re.findall(r'(?:src|href)="([^"]*)"', page)
    outside = [r for r in refs if not r.startswith(("data:", "#", "plants."))]
    assert outside == []
    assert "<script src" not in page
    pngs = [base64.b64decode(b) for b in re.findall(r"data:image/png;base64,([^\"]+)", page)]
    assert pngs
    assert max(len(p) for p in pngs) <= FIGURE_BUDGET
    # the summary gives one heading per role, the thesis's first
    roles = re.findall(r'<h3 id="summary-(\w+)"', page)
    assert roles == ["thesis", "adaptrack", "variant"]
