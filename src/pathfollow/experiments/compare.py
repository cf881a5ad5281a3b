"""Compare controllers on one scenario with shared IWPEI normalisers.

Within one comparison every run is scored with the same normalisers: the
largest max(|e_trc|, |e_yawrate|) and the largest |delta_f| over all runs
compared (docs/paper-notes.md, "IWPEI normalisation").
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any, Callable, Sequence

from pathfollow.experiments.case import Case, RunOutput, run_record, with_controller
from pathfollow.experiments.executor import run_cases
from pathfollow.metrics.registry import view

# the printed table; table.csv adds the "compare-detail" view (metrics/registry.py)
TABLE_COLUMNS = ("controller", *view("compare"))


@dataclasses.dataclass
class Comparison:
    outputs: list[RunOutput]
    rows: list[dict[str, Any]]
    norm_error: float | None
    norm_steer: float | None
    errors: dict[str, str]

    def table(self):
        import pandas as pd

        return pd.DataFrame(self.rows)


def rescore(outputs: Sequence[RunOutput], norm_error: float | None = None, norm_steer: float | None = None) -> tuple[float | None, float | None]:
    """Put every output's IWPEI on normalisers shared by all of them.

    Each run was scored once, in its worker; only the normaliser-dependent
    metrics are rescaled here, from the stored integrals (the trace is not scored again).
    """
    from pathfollow.metrics.iwpei import comparison_normalisers
    from pathfollow.metrics.summary import renormalise

    if norm_error is None or norm_steer is None:
        ne, ns = comparison_normalisers([o.result.columns for o in outputs])
        norm_error = ne if norm_error is None else norm_error
        norm_steer = ns if norm_steer is None else norm_steer
    for o in outputs:
        o.metrics = renormalise(o.metrics, norm_error, norm_steer)
    return norm_error, norm_steer


def table_row(o: RunOutput, extra: dict[str, Any] | None = None) -> dict[str, Any]:
    m = o.metrics
    row = {c: m.get(c) for c in TABLE_COLUMNS}
    row["controller"] = o.case.controller
    for c in view("compare-detail"):
        row[c] = m.get(c)
    if extra:
        row.update(extra)
    return row


def compare(base: Case, controllers: Sequence[str], *, workers: int = 1, on_done: Callable | None = None,
            norm_error: float | None = None, norm_steer: float | None = None, gains: dict[str, dict[str, Any]] | None = None) -> Comparison:
    """``gains``: controller -> parameters (a gains file's tables); a controller without one keeps its defaults."""
    from pathfollow.experiments.case import check_case_fields, check_cases
    from pathfollow.params.base import name_list, positive, worker_count

    check_case_fields(base)
    controllers = name_list("controllers", controllers)
    worker_count("workers", workers)
    for name, value in (("norm_error", norm_error), ("norm_steer", norm_steer)):
        if value is not None:
            positive(name, value)
    cases = check_cases([with_controller(base, name, gains, label=name) for name in controllers], "controllers")
    results = run_cases(cases, workers=workers, on_done=on_done)
    outputs = [r for r in results if isinstance(r, RunOutput)]
    errors = {c.controller: f"{type(r).__name__}: {r}" for c, r in zip(cases, results) if not isinstance(r, RunOutput)}
    ne, ns = rescore(outputs, norm_error, norm_steer) if outputs else (None, None)
    rows = [table_row(o) for o in outputs]
    for name, err in errors.items():
        rows.append({"controller": name, "status": "error", "verdict": "fail", "verdict_reason": "error", "message": err})
    return Comparison(outputs, rows, ne, ns, errors)


def write_comparison(out_dir: Path, comp: Comparison, *, subdir: str = "runs", label: Callable[[RunOutput], str] | None = None,
                     trace_format: str = "csv") -> None:
    """``table.csv``/``.json``/``.md`` and each run's trace (``trace_format``: csv or parquet) and metrics in ``runs/<label>/``."""
    import pandas as pd

    from pathfollow.experiments.run_files import write_run
    from pathfollow.io import write_frame_csv, write_json, write_text

    out_dir = Path(out_dir)
    for o in comp.outputs:
        write_run(out_dir / subdir / (label(o) if label else o.case.controller), o, trace_format=trace_format)
    frame = pd.DataFrame(comp.rows)
    write_frame_csv(out_dir / "table.csv", frame)
    write_json(out_dir / "table.json", {"rows": comp.rows, "iwpei_norm_error": comp.norm_error, "iwpei_norm_steer": comp.norm_steer,
                                        "errors": comp.errors, **(run_record(comp.outputs[0].case) if comp.outputs else {})})
    write_text(out_dir / "table.md", markdown_table(frame))


def markdown_table(frame, digits: int = 4) -> str:
    cols = list(frame.columns)

    def fmt(v):
        if v is None or (isinstance(v, float) and v != v):
            return "-"
        if isinstance(v, float):
            return f"{v:.{digits}g}"
        return str(v)

    lines = ["| " + " | ".join(cols) + " |", "|" + "|".join("---" for _ in cols) + "|"]
    for _, r in frame.iterrows():
        lines.append("| " + " | ".join(fmt(r[c]) for c in cols) + " |")
    return "\n".join(lines) + "\n"
