"""The fair table of ``reproduce --tuned``: files and a report section (call :func:`tuned_section`)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pathfollow.experiments.tuned_table import TABLE_COLUMNS, TUNE_TEST, TUNE_TRAIN, TunedTable


def _cell(score: float, status: str) -> str:
    return f"{100.0 * score:.3g}" if status == "completed" else f"{100.0 * score:.3g} ({status})"


def wide_rows(table: TunedTable) -> list[dict[str, Any]]:
    """One row per reading and controller: each test scenario's score, defaults -> tuned, in percent."""
    out = []
    for key, res in table.results.items():
        row: dict[str, Any] = {"reading": res.reading, "controller": res.controller}
        for r in (r for r in table.rows if r["reading"] == res.reading and r["controller"] == res.controller):
            if r["split"] == "test":
                row[f"{r['scenario']} default"] = _cell(r["score_default"], r["status_default"])
                row[f"{r['scenario']} tuned"] = _cell(r["score_tuned"], r["status_tuned"])
        row["train mean default -> tuned"] = f"{100 * res.summary('train', 'default'):.3g} -> {100 * res.summary('train', 'tuned'):.3g}"
        row["test mean default -> tuned"] = f"{100 * res.summary('test', 'default'):.3g} -> {100 * res.summary('test', 'tuned'):.3g}"
        row["cached"] = "yes" if table.from_cache.get(key) else "no"
        out.append(row)
    return out


def write_tuned(out_dir: Path, table: TunedTable) -> list[Path]:
    """``table_tuned.csv`` and, per reading, ``tuned/<reading>/gains.toml`` (every controller's tuned gains, usable with
    ``--gains``) and ``tuned/<reading>/<controller>/`` (the tuning's own files, as ``pathfollow tune`` writes them)."""
    import pandas as pd

    from pathfollow.experiments.gains_file import write_gains_file
    from pathfollow.experiments.tuning import write_tune
    from pathfollow.io import write_frame_csv

    out_dir = Path(out_dir)
    write_frame_csv(out_dir / "table_tuned.csv", pd.DataFrame(table.rows, columns=list(TABLE_COLUMNS)))
    files = [out_dir / "table_tuned.csv"]
    for reading in dict.fromkeys(r.reading for r in table.results.values()):
        results = [r for r in table.results.values() if r.reading == reading]
        header = [f"tuned by pathfollow reproduce --tuned: reading {reading}, budget {table.budget}, seed {table.seed}, train {','.join(TUNE_TRAIN)}"]
        files.append(write_gains_file(out_dir / "tuned" / reading / "gains.toml", {r.controller: r.tuned for r in results}, header))
        for r in results:
            write_tune(out_dir / "tuned" / reading / r.controller, r)
    return files


def tuned_section(rep, table: TunedTable) -> None:
    """Append the fair table to a :class:`pathfollow.reports.html.Report`."""
    rep.heading("Fair table: every controller tuned with the same budget")
    rep.para(f"The paper compares hand-tuned controllers. Here each controller's gains are tuned by `pathfollow tune` (optuna TPE, seed {table.seed}, "
             f"{table.budget} trials each, its hand-tuned defaults the first) on {' and '.join(TUNE_TRAIN)} and scored on the held-out "
             f"{' and '.join(TUNE_TEST)}, in each reading. Score: IWPEI (eq. 50, %) on fixed normalisers per scenario (E = peak reference yaw rate, "
             "D = peak eq. 8 steer; docs/paper-notes.md 7.1), a failed run scored as the worst case W (status in brackets). "
             "Not comparable with Tables III-IV, whose normalisers are shared within each comparison. Files: table_tuned.csv, tuned/<reading>/.")
    rep.table(wide_rows(table))
