"""The scorecard of ``pathfollow certify``: ``scorecard.md``, ``scorecard.html`` and ``scorecard.json``, and ``docs/certify.md``.

One renderer for all of them (:class:`pathfollow.reports.html.Report`, as the reproduce report):
the controllers side by side (pass share overall and per axis, the margins, compute time), the
gain conditions, then one table of cells per controller with its verdict as a person reads it
(``pass``, ``fail (cones: 3)``...), max |e|, cone hits, steer TV and the share of time at the
rate limit. The HTML adds an interactive bar chart of the pass share per axis. ``docs/certify.md``
is rendered from ``docs/data/certify/`` (``cells.csv`` and ``meta.json``) by the same code, with
the summary computed again from the cells, so ``pathfollow docs --check`` catches a stale copy.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

from pathfollow.reports.html import Report, fmt

CELL_COLUMNS = ("axis", "cell", "verdict", "peak error (m)", "cones", "steer TV (rad/s)", "at rate limit", "IWPEI (%)", "settle (s)")


def _share_text(entry: dict[str, Any]) -> str:
    if not entry or not entry.get("n_cells"):
        return "-"
    return f"{entry['n_pass']}/{entry['n_cells']} ({100.0 * entry['pass_share']:.0f} %)"


def _margin_text(m: dict[str, Any]) -> str:
    return "none passes" if m.get("value") is None else f"{m['value']:g} {m.get('unit', '')}".strip()


def summary_rows(card: dict[str, Any]) -> list[dict[str, Any]]:
    """The side-by-side table: one row per figure, one column per controller."""
    per = card["controllers"]
    names = list(per)
    first = per[names[0]] if names else {"axes": {}, "margins": {}}
    rows = [{"figure": "pass share, all cells", **{n: _share_text(per[n]) for n in names}}]
    for axis, entry in first["axes"].items():
        rows.append({"figure": f"{axis}: {entry['title']}", **{n: _share_text(per[n]["axes"].get(axis, {})) for n in names}})
    for margin, entry in first["margins"].items():
        rows.append({"figure": f"margin: {entry['title']}", **{n: _margin_text(per[n]["margins"][margin]) for n in names}})
    rows.append({"figure": "step time median (us)", **{n: per[n].get("step_time_median_us") for n in names}})
    rows.append({"figure": "step time p99, largest cell (us)", **{n: per[n].get("step_time_p99_us") for n in names}})
    return rows


def _cell_row(r: dict[str, Any]) -> dict[str, Any]:
    return {"axis": r["axis"], "cell": r["cell"], "verdict": r["label"], "peak error (m)": r.get("max_abs_lateral_error_m"), "cones": r.get("cone_hits"),
            "steer TV (rad/s)": r.get("steer_tv_per_s"), "at rate limit": r.get("share_at_rate_limit"), "IWPEI (%)": r.get("iwpei_pct"),
            "settle (s)": r.get("settle_time_s")}


def scorecard_report(card: dict[str, Any], *, title: str | None = None, intro: Sequence[str] = (), figure: bool = True) -> Report:
    b = card["battery"]
    names = list(card["controllers"])
    rep = Report(title or f"Scorecard: battery {b['name']} v{b['version']} ({b['source']}{', quick' if b['quick'] else ''}), reading {card['reading']}, plant {card['plant']}")
    for text in intro:
        rep.para(text)
    rep.para("A cell passes when its run completed, its steer is in no sustained limit cycle (`oscillation`), it touched no cone and, for a recovery "
             "cell, |e| stayed within its band from the settle time on and the steer held still there (no `chatter`; `pathfollow.metrics.verdict`). A margin is the largest value of its "
             "dimension whose cells (and, for latency, lag and speed, every smaller value's) all pass; the controller's design data stay "
             "nominal in every cell.")
    rep.heading("Side by side")
    rep.table(summary_rows(card), ["figure", *names])
    rep.heading("Gain conditions")
    items = []
    for n in names:
        cond = card["controllers"][n].get("gain_conditions")
        items.append(f"`{n}`: " + ("no gain conditions for this law" if not cond else
                                   ", ".join(f"{k} {'holds' if v else 'fails'}" for k, v in cond.items())))
    rep.bullets(items)
    if card.get("dropped"):
        rep.heading("Cells left out by a group's rule")
        rep.bullets(card["dropped"])
    if figure:  # the HTML's bar chart (the Markdown only names it)
        import plotly.graph_objects as go

        fig = go.Figure()
        for n in names:
            axes = card["controllers"][n]["axes"]
            fig.add_trace(go.Bar(name=n, x=list(axes), y=[100.0 * (a["pass_share"] or 0.0) for a in axes.values()]))
        fig.update_layout(barmode="group", title="pass share per axis", yaxis_title="cells passed (%)", template="plotly_white", height=420)
        rep.plotly(fig, "pass share per axis and controller")
    for n in names:
        rep.heading(f"Cells: {n}")
        rep.table([_cell_row(r) for r in card["cells"] if r["controller"] == n], CELL_COLUMNS)
    return rep


def write_scorecard(out_dir: Path, card: dict[str, Any]) -> list[Path]:
    """``scorecard.json``, ``scorecard.md`` and ``scorecard.html`` in ``out_dir``."""
    from pathfollow.io import write_json, write_text

    out_dir = Path(out_dir)
    paths = [out_dir / "scorecard.json", out_dir / "scorecard.md", out_dir / "scorecard.html"]
    write_json(paths[0], card)
    write_text(paths[1], scorecard_report(card, figure=False).markdown() + "\n")
    write_text(paths[2], scorecard_report(card).html())
    return paths


# ---------------------------------------------------------------- docs/certify.md
def write_certify_data(card: dict[str, Any], data: Path, meta: dict[str, Any]) -> None:
    """A certify run's cells and settings under docs/data/certify/ (what docs/certify.md is rendered from)."""
    from pathfollow.experiments.certify import ROW_COLUMNS
    from pathfollow.io import write_json
    from pathfollow.reports.table_files import write_rows

    write_rows(Path(data) / "cells.csv", card["cells"], ROW_COLUMNS)
    keep = {k: v for k, v in card.items() if k not in ("cells", "controllers")}
    keep["gain_conditions"] = {n: c.get("gain_conditions") for n, c in card["controllers"].items()}
    keep["cell_wall_s"] = {n: c.get("cell_wall_s") for n, c in card["controllers"].items()}
    write_json(Path(data) / "meta.json", {**keep, **meta})


def render_certify_doc(data: Path) -> str:
    from pathfollow.experiments.certify import scorecard_data
    from pathfollow.experiments.certify_battery import battery_from_data
    from pathfollow.reports.table_files import read_meta, read_rows

    meta = read_meta(Path(data))
    b = meta["battery"]
    battery = battery_from_data(b["data"], b["source"])
    rows = read_rows(Path(data) / "cells.csv")
    card = scorecard_data(battery, rows, reading=meta["reading"], plant=meta["plant"], quick=b["quick"], dropped=meta.get("dropped", ()),
                          gain_conditions=meta.get("gain_conditions"))
    walls = meta.get("cell_wall_s") or {}
    intro = [f"Generated by `{meta.get('command', 'pathfollow certify')}` ({meta.get('date', '?')}, pathfollow {meta.get('pathfollow_version', '?')}); "
             "`pathfollow docs --write --from-certify DIR` copies a run's cells here. The battery's wall time per controller: "
             "`python benchmarks/bench_certify.py`."]
    if walls:
        intro.append("Wall time of each controller's cells, summed (s; the cells ran side by side on the run's workers): "
                     + ", ".join(f"{n} {fmt(w, 3)}" for n, w in walls.items()) + ".")
    rep = scorecard_report(card, title=f"Certification scorecards (battery {battery.name} v{battery.version}, reading {meta['reading']}, plant {meta['plant']})",
                           intro=intro, figure=False)
    rel = Path(data).as_posix().split("docs/", 1)[-1]
    return rep.markdown() + f"\n\n<!-- generated from docs/{rel} by `pathfollow docs --write`; `pathfollow docs --check` fails when this copy differs -->\n"


def import_certify(results_dir: Path, docs_dir: Path) -> Path:
    """Copy a certify run's cells (``DIR/scorecard.json``) into docs/data/certify/; the data folder is returned."""
    import datetime
    import json

    from pathfollow.errors import ValidationError

    src = Path(results_dir) / "scorecard.json"
    if not src.is_file():
        raise ValidationError("--from-certify", str(results_dir), "is not a `pathfollow certify` output (no scorecard.json)")
    card = json.loads(src.read_text())
    data = Path(docs_dir) / "data" / "certify"
    write_certify_data(card, data, {"command": card.get("command", "pathfollow certify"), "date": datetime.date.today().isoformat()})
    return data
