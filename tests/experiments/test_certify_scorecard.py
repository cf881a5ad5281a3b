"""Scorecard aggregation from made-up cell rows: pass shares and margins checked by hand."""

from pathfollow.experiments.certify import cell_row, margin_value, summarise, Cell
from pathfollow.experiments.certify_battery import battery_from_data
from pathfollow.experiments.case import Case

BATTERY = battery_from_data({
    "battery": {"name": "t", "version": 1},
    "axes": {"latency": {"title": "lat", "cells": [{"scenarios": ["straight"], "latency_ms": [0, 10, 20, 30]}]},
             "car": {"title": "car", "cells": [{"scenarios": ["straight"], "masses_kg": [1000, 1500, 2000]}]}},
    "margins": {"latency": {"title": "largest latency", "axes": ["latency"], "by": "latency_ms", "unit": "ms"},
                "lag0": {"title": "latency at 0 lag", "axes": ["latency"], "by": "latency_ms", "where": {"faults": ""}},
                "heaviest": {"title": "heaviest car", "axes": ["car"], "by": "mass_kg", "rule": "max", "unit": "kg"}},
}, "t.toml")


def row(controller, axis, verdict, **values):
    return {"controller": controller, "axis": axis, "verdict": verdict, "faults": None, "step_time_median_us": values.pop("med", None),
            "step_time_p99_us": values.pop("p99", None), "wall_s": 1.0, **values}


ROWS = [
    # a: latency 0, 10 pass on both courses, 20 fails on one, 30 passes: every-below stops at 10
    *[row("a", "latency", "pass", latency_ms=v, med=m, p99=p) for v, m, p in ((0, 1.0, 5.0), (10, 2.0, 6.0), (20, 3.0, 9.0), (30, 4.0, 7.0))],
    row("a", "latency", "pass", latency_ms=0), row("a", "latency", "pass", latency_ms=10), row("a", "latency", "fail", latency_ms=20),
    row("a", "latency", "pass", latency_ms=30),
    # a's cars: 1000 and 2000 pass, 1500 fails -> heaviest (max rule) 2000
    row("a", "car", "pass", mass_kg=1000), row("a", "car", "fail", mass_kg=1500), row("a", "car", "pass", mass_kg=2000),
    # b: latency 0 fails: no latency margin; no car passes
    row("b", "latency", "fail", latency_ms=0), row("b", "latency", "pass", latency_ms=10),
    row("b", "car", "fail", mass_kg=1000), row("b", "car", "fail", mass_kg=2000),
]


def test_pass_shares_and_margins_by_hand():
    card = summarise(BATTERY, ROWS)
    a, b = card["a"], card["b"]
    assert (a["n_cells"], a["n_pass"]) == (11, 9) and abs(a["pass_share"] - 9 / 11) < 1e-12
    assert a["axes"]["latency"] == {"title": "lat", "n_cells": 8, "n_pass": 7, "pass_share": 7 / 8}
    assert a["axes"]["car"]["n_pass"] == 2 and a["axes"]["car"]["n_cells"] == 3
    assert a["margins"]["latency"]["value"] == 10.0 and a["margins"]["lag0"]["value"] == 10.0
    assert a["margins"]["heaviest"] == {"title": "heaviest car", "value": 2000.0, "unit": "kg", "by": "mass_kg"}
    assert a["step_time_median_us"] == 2.5 and a["step_time_p99_us"] == 9.0  # median of 1,2,3,4; the largest p99
    assert (b["n_cells"], b["n_pass"]) == (4, 1)
    assert b["margins"]["latency"]["value"] is None and b["margins"]["heaviest"]["value"] is None
    assert b["step_time_median_us"] is None
    assert a["cell_wall_s"] == 11.0


def test_margin_filters_and_the_every_below_rule():
    m = BATTERY.margins[1]  # where faults = "": a faulted cell is not in it
    rows = [row("a", "latency", "pass", latency_ms=0), {**row("a", "latency", "fail", latency_ms=0), "faults": "split-mu"},
            row("a", "latency", "pass", latency_ms=30)]
    assert margin_value(rows, m) == 30.0
    assert margin_value([{**r, "faults": ""} for r in rows], m) is None  # now the failed cell counts, at 0


def test_a_recovery_cell_fails_when_it_settles_late():
    cell = Cell("a", "recovery", "axes.r.cells[0]", (("scenario", "straight"),), Case(scenario="straight", controller="stanley", label="stanley straight"), (0.05, 5.0, 5.0))
    late = cell_row(cell, {"status": "completed", "oscillation": False, "cone_hits": None, "settle_time_s": 5.5})
    ok = cell_row(cell, {"status": "completed", "oscillation": False, "cone_hits": None, "settle_time_s": 4.9})
    never = cell_row(cell, {"status": "completed", "oscillation": False, "settle_time_s": None})
    chatter = cell_row(cell, {"status": "completed", "oscillation": False, "settle_time_s": 1.0, "steer_chatter": True, "hold_steer_tv_per_s": 0.05})
    assert (chatter["label"], chatter["hold_steer_tv_per_s"]) == ("fail (chatter)", 0.05)
    assert (late["verdict"], late["label"]) == ("fail", "fail (not settled)")
    assert (ok["verdict"], ok["label"], ok["cell"]) == ("pass", "pass", "straight")
    assert never["verdict_reason"] == "not settled"
    cones = cell_row(dataclass_replace(cell), {"status": "completed", "oscillation": False, "cone_hits": 3})
    assert cones["label"] == "fail (cones: 3)"


def dataclass_replace(cell):
    import dataclasses

    return dataclasses.replace(cell, recovery=None)


def test_docs_certify_is_rendered_from_its_cells(tmp_path):
    """docs/certify.md is what the code renders from docs/data/certify/, and its summary is computed again from the cells."""
    import csv
    import shutil
    from pathlib import Path

    from pathfollow.reports.scorecard import render_certify_doc

    docs = Path(__file__).resolve().parents[2] / "docs"
    assert render_certify_doc(docs / "data" / "certify") == (docs / "certify.md").read_text()
    data = tmp_path / "docs" / "data" / "certify"
    shutil.copytree(docs / "data" / "certify", data)
    with open(data / "cells.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    mine = [r for r in rows if r["controller"] == "sta-rate"]
    n, k = len(mine), sum(r["verdict"] == "pass" for r in mine)
    first = next(r for r in mine if r["verdict"] == "pass")
    first["verdict"], first["label"] = "fail", "fail (oscillation)"
    with open(data / "cells.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    line = next(ln for ln in render_certify_doc(data).splitlines() if ln.startswith("| pass share, all cells |"))
    names = [ln for ln in render_certify_doc(data).splitlines() if ln.startswith("| figure |")][0].strip("| ").split(" | ")
    assert line.strip("| ").split(" | ")[names.index("sta-rate")] == f"{k - 1}/{n} ({100 * (k - 1) / n:.0f} %)"
