"""The report page in a real browser: headless Chromium renders the report of a small
validate at 1000 px and a page script writes its checks into the DOM, which
``chromium --dump-dom`` prints.

Checked: no element reaches past the viewport's right edge (tables wrap), every image
loads, every in-page link resolves to an element, and the page stays under
:data:`MAX_HEIGHT_PX`.  The companion test feeds the same checks a page that breaks each
rule, so a check that cannot fail would show there.  Skipped where Chromium is absent.
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess

import pytest

#: The viewport width the page must fit [px].
WIDTH_PX = 1000
#: The tallest page the small validate's report may be at that width [px]: six screens
#: of a 1000 px window for its summary, tables, figures and counts, with the long lists
#: (claims, comparisons without a measurement) folded.
MAX_HEIGHT_PX = 6000
#: The tallest page a twin validate's report may be (its experiment has measurements, so
#: the page adds the validation and uncertainty figures and tables) [px]: ten screens, with
#: every table of more than :data:`slumplab.reports.html.FOLD_ROWS` rows folded.
TWIN_MAX_HEIGHT_PX = 10000

CHECKS = """
<script>
window.addEventListener('load', function () {
  var W = window.innerWidth, bad = [];
  document.querySelectorAll('body *').forEach(function (el) {
    if (el.closest('details:not([open])') && el.tagName !== 'SUMMARY'
        && el.tagName !== 'DETAILS') return;            // folded away: not on the page
    var r = el.getBoundingClientRect();
    if (r.width > 0 && (r.right > W + 0.5 || r.left < -0.5))
      bad.push(el.tagName + (el.id ? '#' + el.id : '') + ' ' + Math.round(r.left) + '..'
               + Math.round(r.right));
  });
  var imgs = Array.prototype.slice.call(document.images);
  var broken = imgs.filter(function (i) { return !(i.complete && i.naturalWidth > 0); })
                   .map(function (i) { return i.alt; });
  var links = Array.prototype.slice.call(document.querySelectorAll('a[href^="#"]'));
  var dangling = links.map(function (a) { return a.getAttribute('href').slice(1); })
                      .filter(function (id) { return !document.getElementById(id); });
  var out = document.createElement('pre');
  out.id = 'slumplab-checks';
  out.textContent = JSON.stringify({width: W, overflow: bad.slice(0, 20),
    n_overflow: bad.length, images: imgs.length, broken: broken, links: links.length,
    dangling: dangling, height: document.documentElement.scrollHeight,
    scroll_width: document.documentElement.scrollWidth});
  document.body.appendChild(out);
});
</script>
"""


def chromium() -> str | None:
    """The Chromium executable on PATH, or None."""
    return shutil.which("chromium") or shutil.which("chromium-browser")


def browser_checks(page_html: str, tmp_path, exe: str) -> dict:
    """Render ``page_html`` at :data:`WIDTH_PX` in headless Chromium and return the checks
    the page script wrote into the DOM."""
    page = tmp_path / "checked.html"
    page.write_text(page_html.replace("</body>", CHECKS + "</body>"), encoding="utf-8")
    cmd = [exe, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
           f"--window-size={WIDTH_PX},900", "--virtual-time-budget=10000",
           f"--user-data-dir={tmp_path / 'profile'}", "--dump-dom", page.as_uri()]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    m = re.search(r'<pre id="slumplab-checks">(.*?)</pre>', proc.stdout, re.S)
    assert m, f"the page script wrote no checks (exit {proc.returncode}): {proc.stderr[-2000:]}"
    return json.loads(m.group(1).replace("&quot;", '"').replace("&lt;", "<")
                      .replace("&gt;", ">").replace("&amp;", "&"))


needs_chromium = pytest.mark.skipif(chromium() is None,
                                    reason="Chromium is not installed (Debian: apt-get "
                                           "install chromium)")


@needs_chromium
def test_the_checks_catch_a_page_that_breaks_each_rule(tmp_path):
    bad = ("<!DOCTYPE html><html><head><meta charset='utf-8'></head><body>"
           "<table><tr>" + "<td>wide_cell_without_breaks_" * 1 + "x" * 400 + "</td></tr></table>"
           "<img alt='missing' src='data:image/png;base64,AAAA'>"
           "<a href='#nowhere'>dangling</a><div style='height:30000px'></div></body></html>")
    c = browser_checks(bad, tmp_path, chromium())
    assert c["width"] == WIDTH_PX
    assert c["n_overflow"] > 0 and c["broken"] == ["missing"] and c["dangling"] == ["nowhere"]
    assert c["height"] > MAX_HEIGHT_PX


@needs_chromium
def test_the_report_of_a_small_validate_reads_at_1000_px(tmp_path):
    from slumplab.reports.cli import main

    out = tmp_path / "out"
    rc = main(["validate", "--resolution", "quick", "--experiments",
               "maeno2013-d100-M0.5-th10", "--tiers", "verification,validation",
               "--uncertainty", "none", "--jobs", "1", "--quiet", "--out", str(out)])
    assert rc == 0
    page = (out / "report.html").read_text(encoding="utf-8")
    c = browser_checks(page, tmp_path, chromium())
    assert c["width"] == WIDTH_PX
    assert c["n_overflow"] == 0, c["overflow"]
    assert c["scroll_width"] <= WIDTH_PX
    assert c["images"] >= 1 and c["broken"] == []
    assert c["links"] >= 5 and c["dangling"] == []       # the table of contents
    assert c["height"] < MAX_HEIGHT_PX, c["height"]


@needs_chromium
def test_a_twin_validate_reads_at_1000_px_and_its_outputs_agree(tmp_path, twin_store):
    # the twin's page has tables of 14 columns and of more than 100 rows
    """A store with one twin experiment (synthetic: the solver's own deposit at 5 mm with
    known noise), validated at ``quick``: the page passes the checks, and the exit code,
    junit.xml and results.json tell the same verdict."""
    import json
    import xml.etree.ElementTree as ET

    from slumplab.reports.cli import main
    from slumplab.twins import Twin

    twin = Twin(exp_id="synthetic-twin-browser", friction="coulomb", delta=30.0, slope=10.0,
                dx=5e-3, order=1, seed=3)
    store = twin_store(twin)
    out = tmp_path / "out"
    rc = main(["validate", "--store", str(store), "--resolution", "quick", "--experiments",
               twin.exp_id, "--tiers", "verification,validation", "--uncertainty", "none",
               "--jobs", "1", "--quiet", "--out", str(out)])
    assert rc in (0, 1)
    results = json.loads((out / "results.json").read_text(encoding="utf-8"))
    assert results["exit_code"] == rc
    measured = [r for r in results["rows"] if r.get("tier") == "validation"
                and r.get("verdict") not in ("not measured", None)]
    assert measured, "the twin's measurements reached no validation row"
    suite = ET.parse(out / "junit.xml").getroot()
    failures = sum(int(s.get("failures", 0)) for s in suite.iter("testsuite")) \
        if suite.tag == "testsuites" else int(suite.get("failures", 0))
    assert (failures > 0) == (rc == 1)
    page = (out / "report.html").read_text(encoding="utf-8")
    c = browser_checks(page, tmp_path, chromium())
    assert c["n_overflow"] == 0, c["overflow"]
    assert c["scroll_width"] <= WIDTH_PX
    assert c["images"] >= 1 and c["broken"] == []
    assert c["links"] >= 5 and c["dangling"] == []
    assert c["height"] < TWIN_MAX_HEIGHT_PX, c["height"]
