"""Issue 11 item 11: docs/reproduce-results.md and docs/fault-matrix.md are generated from docs/data/ and cannot go stale."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pandas as pd
import pytest

from pathfollow.cli import main

DOCS = Path(__file__).resolve().parents[2] / "docs"


def test_committed_documents_match_what_the_code_renders(capsys):
    assert main(["docs", "--check", "--docs", str(DOCS)]) == 0, capsys.readouterr().err
    for name in ("reproduce-results.md", "fault-matrix.md"):
        assert "pathfollow docs --write" in (DOCS / name).read_text()


@pytest.fixture()
def docs_copy(tmp_path):
    dst = tmp_path / "docs"
    shutil.copytree(DOCS / "data", dst / "data")
    for name in ("reproduce-results.md", "fault-matrix.md"):
        shutil.copy(DOCS / name, dst / name)
    return dst


def test_a_hand_edit_or_changed_data_is_caught_and_write_repairs_it(docs_copy, capsys):
    doc = docs_copy / "fault-matrix.md"
    doc.write_text(doc.read_text().replace("pass / ", "pass /  ", 1))  # a hand edit
    assert main(["docs", "--docs", str(docs_copy)]) == 1
    err = capsys.readouterr().err
    assert "stale:" in err and "fault-matrix.md" in err and "reproduce-results.md" not in err
    rows = pd.read_csv(docs_copy / "data" / "fault-matrix" / "rows.csv")
    assert main(["docs", "--write", "--docs", str(docs_copy)]) == 0 and main(["docs", "--check", "--docs", str(docs_copy)]) == 0
    # new numbers in the data: the committed document is now stale, and the cell shows the new number in percent
    rows.loc[(rows.controller == "sta-rate") & (rows.fault == "none"), "iwpei_pct"] = 12.3456
    rows.to_csv(docs_copy / "data" / "fault-matrix" / "rows.csv", index=False)
    assert main(["docs", "--docs", str(docs_copy)]) == 1
    assert main(["docs", "--write", "--docs", str(docs_copy)]) == 0
    line = next(ln for ln in doc.read_text().splitlines() if ln.startswith("| sta-rate |"))
    assert line.split(" | ")[1] == "pass / 12.3 %"


def test_reproduce_document_opens_with_the_verdict_of_its_tables(docs_copy):
    from pathfollow.reports.report_body import ReproduceTables, verdict

    text = (docs_copy / "reproduce-results.md").read_text()
    tables = ReproduceTables.read(docs_copy / "data" / "reproduce-results")
    assert not tables.quick  # the committed numbers are a full run's
    first = text.split("## Verdict", 1)[1].split("\n## ", 1)[0]
    assert [ln[2:] for ln in first.splitlines() if ln.startswith("- ")] == verdict(tables)
    t3 = pd.read_csv(docs_copy / "data" / "reproduce-results" / "table3.csv")
    passed = t3[(t3.reading == "eq14") & (t3.status == "completed") & (t3.oscillation != True)]  # noqa: E712 - handling has no cones
    assert (passed.verdict == "pass").all() and (t3[(t3.reading == "eq14") & (t3.verdict == "pass")].index == passed.index).all()
    assert f"{passed.sort_values('iwpei_pct').iloc[0].controller} is best" in verdict(tables)[0]


def test_docs_input_errors_exit_2(tmp_path):
    assert main(["docs", "--docs", str(tmp_path / "none")]) == 2
    assert main(["docs", "--write", "--from-reproduce", str(tmp_path), "--docs", str(tmp_path)]) == 2
    assert main(["docs", "--from-reproduce", str(tmp_path)]) == 2


@pytest.mark.slow
def test_committed_numbers_are_what_the_code_computes_now():
    """A few committed cells run again (controllers without a solver: deterministic) on the committed normalisers."""
    from pathfollow.experiments.case import run_case
    from pathfollow.experiments.fault_matrix import matrix_cases
    from pathfollow.experiments.reproduce import _reading_case
    from pathfollow.metrics.summary import renormalise

    data = DOCS / "data"
    meta = json.loads((data / "fault-matrix" / "meta.json").read_text())
    rows = pd.read_csv(data / "fault-matrix" / "rows.csv").set_index(["controller", "fault"])
    for case in matrix_cases(["sta-rate", "stanley"], ["none", "delay"], meta["scenario"]):
        m = renormalise(run_case(case).metrics, meta["iwpei_norm_error"], meta["iwpei_norm_steer"])
        want = rows.loc[(case.controller, case.faults[0] if case.faults else "none")]
        assert m["status"] == want.status and m["iwpei_shared_pct"] == pytest.approx(want.iwpei_shared_pct, rel=1e-7), case.label
        assert m["verdict"] == want.verdict and m["iwpei_pct"] == pytest.approx(want.iwpei_pct, rel=1e-7), case.label
    t4 = pd.read_csv(data / "reproduce-results" / "table4.csv")
    want = t4[(t4.reading == "eq14") & (t4.controller == "sta-rate")].iloc[0]
    o = run_case(_reading_case("eq14", scenario="dlc-120", controller="sta-rate"))
    m = renormalise(o.metrics, want.iwpei_norm_error, want.iwpei_norm_steer)
    assert m["status"] == want.status and m["iwpei_shared_pct"] == pytest.approx(want.iwpei_shared_pct, rel=1e-7)
    assert m["verdict"] == want.verdict and m["iwpei_pct"] == pytest.approx(want.iwpei_pct, rel=1e-7)
    assert m["max_abs_lateral_error_m"] == pytest.approx(want.max_abs_lateral_error_m, rel=1e-7)
