"""The identification report, opened in a real browser (headless Chromium).

What a reader sees is checked where they see it: the page loads without a console error
or a blocked request (it is self-contained, with a Content-Security-Policy that forbids
the network), every figure decodes to a nonzero size, every section is there, and at a
1280 px wide window nothing sticks out to the right. A full-page screenshot is saved as
an artefact (its path is printed). Chromium is Debian's package (`.ci/run` installs it);
missing it skips the test on a developer machine and FAILS it on CI (CI set).
"""

from __future__ import annotations

import os
import re
import shutil
from pathlib import Path

import pytest
from test_pipeline import _damage, _subset  # the tests folder

from vibelab import pipeline
from vibelab.rig import EXPERIMENTS

REPO = Path(__file__).resolve().parent.parent
ARTEFACTS = REPO / "reports" / "test-artefacts"
VIEWPORT = {"width": 1280, "height": 900}


def _need(what: str, hint: str):
    if os.environ.get("CI"):
        pytest.fail(f"{what} is missing on CI ({hint})")
    pytest.skip(f"{what} is missing ({hint})")


def _chromium() -> str:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    _need("chromium", "apt-get install -y chromium")


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    """The report of one run of every experiment, by the real identification, with two
    of them damaged so that the failed-runs section has rows."""
    root = tmp_path_factory.mktemp("report")
    camp = _subset(root / "camp", {e: 1 for e in EXPERIMENTS} | {"max_acceleration": 2})
    _damage(camp, "max_acceleration", ("ppf_tuning", "omega_max_rad_s"))
    res = pipeline.identify_campaign(camp, root / "out", jobs=2)
    assert res.exit_code == 3 and len(res.failed) >= 2
    return root / "out" / "report.html"


def test_report_in_headless_chromium(report):
    executable = _chromium()
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        _need("playwright", "pip install -e '.[test]'")
    problems = []
    ARTEFACTS.mkdir(parents=True, exist_ok=True)
    shot = ARTEFACTS / "report_1280.png"
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=executable,
                                    args=["--no-sandbox", "--disable-gpu"])
        try:
            page = browser.new_page(viewport=VIEWPORT)
            page.on("console", lambda m: m.type == "error" and problems.append(m.text))
            page.on("pageerror", lambda e: problems.append(str(e)))
            page.on("requestfailed", lambda r: problems.append(f"request {r.url}"))
            page.goto(report.as_uri(), wait_until="load")
            images = page.evaluate("""async () => Promise.all(
                [...document.images].map(async img => {
                    let decoded = true;
                    try { await img.decode(); } catch (e) { decoded = false; }
                    const r = img.getBoundingClientRect();
                    return {decoded, complete: img.complete, w: img.naturalWidth,
                            h: img.naturalHeight, shown_w: r.width, shown_h: r.height,
                            alt: img.alt};
                }))""")
            ids = page.evaluate("() => [...document.querySelectorAll('section[id]')]"
                                ".map(s => s.id)")
            too_wide = page.evaluate("""(width) => {
                const out = [];
                if (document.documentElement.scrollWidth > width)
                    out.push('document ' + document.documentElement.scrollWidth);
                for (const el of document.body.querySelectorAll('*')) {
                    const r = el.getBoundingClientRect();
                    if (r.width > 0 && r.right > width + 0.5)
                        out.push(el.tagName + ' ' + (el.id || el.className) + ' ' + r.right);
                }
                return out.slice(0, 10);
            }""", VIEWPORT["width"])
            hostile = page.evaluate("() => document.querySelectorAll('script, iframe').length")
            page.screenshot(path=str(shot), full_page=True)
        finally:
            browser.close()
    print(f"\nreport screenshot: {shot}")
    assert not problems, problems
    assert images, "the report has no figure"
    bad = [i for i in images if not (i["decoded"] and i["complete"] and i["w"] > 0
                                     and i["h"] > 0 and i["shown_w"] > 0)]
    assert not bad, bad
    expected = {"summary", "experiments", "failed", "provenance", "history"} | {
        f"exp-{e}" for e in EXPERIMENTS}
    assert expected <= set(ids), sorted(expected - set(ids))
    assert not too_wide, too_wide
    assert hostile == 0  # no script in the page: it formats, it does not run code
    assert shot.stat().st_size > 10_000


#: A4 less the print stylesheet's margins (12 mm top and bottom, 11 mm each side), in CSS
#: pixels (96 per inch): the area one printed page holds.
PAGE_W = round((210 - 22) / 25.4 * 96)
PAGE_H = round((297 - 24) / 25.4 * 96)


def test_report_in_print(report):
    """Printed (Chromium's print media, A4): every system's headline on page 1, no
    figure taller than a page or allowed to break across one, collapsed sections shown;
    and `--pdf` writes an A4 PDF of several pages."""
    executable = _chromium()
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        _need("playwright", "pip install -e '.[test]'")
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=executable,
                                    args=["--no-sandbox", "--disable-gpu"])
        try:
            page = browser.new_page(viewport={"width": PAGE_W, "height": PAGE_H})
            page.emulate_media(media="print")
            page.goto(report.as_uri(), wait_until="load")
            found = page.evaluate("""() => ({
                glance: document.querySelector('table.glance').getBoundingClientRect().bottom,
                rows: document.querySelectorAll('table.glance tbody tr').length,
                first: document.querySelector('.headline').getBoundingClientRect().top,
                figures: [...document.querySelectorAll('figure')].map(f => ({
                    h: f.getBoundingClientRect().height,
                    brk: getComputedStyle(f).breakInside})),
                hidden_runs: [...document.querySelectorAll('details.runs:not([open]) table')]
                    .filter(t => t.getBoundingClientRect().height === 0).length,
                closed: document.querySelectorAll('details.runs:not([open])').length,
            })""")
        finally:
            browser.close()
    assert found["rows"] >= 2 and found["glance"] < PAGE_H  # every system on page 1
    assert found["first"] < PAGE_H  # the first system's headline starts on page 1
    assert found["figures"] and all(f["brk"] == "avoid" and f["h"] < PAGE_H
                                    for f in found["figures"]), found["figures"][:3]
    assert found["closed"] > 0 and found["hidden_runs"] == 0  # collapsed, yet printed

    from vibelab.cli import main

    pdf = report.parent / "report.pdf"
    assert main(["report", str(report.parent), "--pdf", str(pdf)]) == 0
    data = pdf.read_bytes()
    pages = len(re.findall(rb"/Type\s*/Page[^s]", data))
    assert data.startswith(b"%PDF") and pages >= 2
    # A4 is 595 x 842 points
    assert re.search(rb"/MediaBox\s*\[\s*0 0 59[45]\.\d* 84[12]\.\d*", data), \
        re.findall(rb"/MediaBox[^\]]*\]", data)[:2]
