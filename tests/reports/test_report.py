"""Issue 11 item 8: report.md/.html open with a verdict from the numbers; the HTML is interactive, self-contained
and renders in headless Chromium without a console error (screenshot: tests/artifacts/report.png)."""

from __future__ import annotations

import re
import sys
from pathlib import Path

import pandas as pd
import pytest

sys.path.insert(0, str(Path(__file__).parent))
from chromium import available, check_page  # noqa: E402
from mini_reproduce import mini_reproduce  # noqa: E402

ARTIFACTS = Path(__file__).resolve().parents[1] / "artifacts"


@pytest.fixture(scope="module")
def report_dir(tmp_path_factory):
    from pathfollow.reports.reproduce_report import write_reproduce

    out = tmp_path_factory.mktemp("reproduce")
    write_reproduce(out, mini_reproduce())
    return out


def _best_by_hand(table: pd.DataFrame) -> str:
    """The best run that passes: completed, no limit cycle, no cone hit; ranked on the fixed-normaliser iwpei_pct."""
    ok = table[(table.status == "completed") & (table.oscillation != True) & ~(table.get("cone_hits", pd.Series(0, index=table.index)).fillna(0) > 0)]  # noqa: E712
    return ok.sort_values("iwpei_pct").iloc[0].controller


def test_report_opens_with_a_verdict_drawn_from_the_tables(report_dir):
    md = (report_dir / "report.md").read_text()
    sections = re.findall(r"^## (.+)$", md, re.M)
    assert sections[0] == "Verdict" and sections[1].startswith("Table III") and sections[-1] == "Notes"
    verdict = md.split("## Verdict", 1)[1].split("\n## ", 1)[0]
    lines = [ln for ln in verdict.splitlines() if ln.startswith("- ")]
    assert len(lines) == 3  # handling, dlc-120, robustness: one sentence each
    t3, t4 = pd.read_csv(report_dir / "table3.csv"), pd.read_csv(report_dir / "table4.csv")
    for line, table in zip(lines, (t3, t4)):
        best = _best_by_hand(table)
        iw = table.set_index("controller").loc[best, "iwpei_pct"]
        assert f": {best} is best" in line and f"IWPEI {iw:.3g} %" in line, line
        for _, r in table[(table.status != "completed") & (table.status != "missing")].iterrows():
            assert r.controller in line.split(";", 1)[1], (r.controller, line)
    assert "sta spun" in lines[1] or "and sta spun" in lines[1]  # the paper's STA under eq. 14 on the lane change
    t5 = pd.read_csv(report_dir / "table5.csv")
    full = t5[t5.n_passed == t5.n_variants].sort_values("per_pct")  # passed on every plant
    assert f"{full.iloc[0].controller} varies least (Per {full.iloc[0].per_pct:.3g} %)" in lines[2]
    assert "None can be set against the paper's absolute values" in md  # item 7's note


def test_html_is_self_contained_and_renders_in_headless_chromium(report_dir, tmp_path):
    if not available():
        pytest.skip("chromium not installed (.ci/run installs Debian's chromium)")
    html = (report_dir / "report.html").read_text()
    markup = re.sub(r"<script[^>]*>.*?</script>", "<script></script>", html, flags=re.S)  # plotly.js's own strings are not markup
    assert "<script src" not in html and not re.search(r"""(src|href)\s*=\s*["']?(https?:)?//""", markup)  # no CDN, nothing remote
    assert html.count("<figure class='pf-figure") >= 14 and "pf-plotly" in html
    assert "<code>iwpei_shared_pct</code>" in html and "<strong>eq14, handling course (Table III)</strong>" in html  # markdown rendered
    found = check_page(report_dir / "report.html", tmp_path / "chromium", ARTIFACTS / "report.png")
    assert found["errors"] == [] and not [c for c in found["console"] if "error" in c.lower() or "uncaught" in c.lower()], found
    assert found["plotly"] == "object" and found["requests"] == []  # plotly.js inline; the page asked the network for nothing
    figures = found["figures"]
    assert len(figures) == html.count("<figure class='pf-figure")
    assert all(f["ok"] and f["w"] > 300 for f in figures), [f for f in figures if not f["ok"]]
    assert sum(f["kind"] == "plotly" for f in figures) == 10 and all(f["traces"] >= 3 for f in figures if f["kind"] == "plotly")
    assert found["tables"] == html.count("<table class='sortable'>") and found["scrolling"] >= 2  # the wide tables scroll
    col = found["sorted"]  # the first table after a click on its iwpei_pct header
    values, dashes = [float(v) for v in col if v != "-"], [i for i, v in enumerate(col) if v == "-"]
    assert values == sorted(values) and len(values) >= 2 and dashes and min(dashes) > max(i for i, v in enumerate(col) if v != "-")
    assert (ARTIFACTS / "report.png").stat().st_size > 50_000
