"""Fault matrix: every controller against every fault on one scenario.

Each cell is one run of ``controller x fault`` (the fault with its default
parameters, see :mod:`pathfollow.sim.faults`), plus a ``none`` column with no
fault as the baseline. A cell records the run's status and IWPEI, or that the
run *crashed* (raised instead of ending with a status) -- which is always a
defect: a physical failure must end as ``off-path``/``spun``/``diverged``.

IWPEI values are scored with normalisers shared by all the cells of the matrix
(as in the controller comparison), so a cell compares with any other.

Regenerate the table in the docs with ``pathfollow faults matrix --out docs/fault-matrix.md``:
it writes the rows under ``docs/data/fault-matrix/`` and renders the document from them,
so that ``pathfollow docs --check`` can tell when the committed copy is stale.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import math
from pathlib import Path
from typing import Any, Callable, Sequence

from pathfollow.experiments.case import Case, RunOutput
from pathfollow.experiments.executor import run_cases

BASELINE = "none"
DEFAULT_SCENARIO = "dlc-120"
COMMAND = "python -m pathfollow.experiments.fault_matrix --out docs/fault-matrix.md"


def default_faults() -> list[str]:
    """The matrix columns: the baseline, then every registered fault with its defaults."""
    from pathfollow.sim.faults import FAULTS

    return [BASELINE, *FAULTS]


def matrix_cases(controllers: Sequence[str], faults: Sequence[str], scenario: str = DEFAULT_SCENARIO, base: Case | None = None) -> list[Case]:
    """One case per (controller, fault), controller-major; ``fault`` is a spec or ``none``."""
    base = Case(scenario=scenario) if base is None else dataclasses.replace(base, scenario=scenario)
    cases = []
    for name in controllers:
        for spec in faults:
            specs = () if spec == BASELINE else (spec,)
            cases.append(dataclasses.replace(base, controller=name, faults=specs, label=f"{name}/{spec}"))
    return cases


def _finite_or_none(value: Any) -> float | None:
    try:
        v = float(value)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def fault_matrix(
    controllers: Sequence[str] | None = None,
    faults: Sequence[str] | None = None,
    scenario: str = DEFAULT_SCENARIO,
    workers: int = 2,
    on_done: Callable[[int, Case, object], None] | None = None,
    *,
    base: Case | None = None,
    outputs: list | None = None,
) -> list[dict[str, Any]]:
    """Run the matrix; one row per cell, controller-major, in the order given.

    ``controllers``: default every available registered controller. ``faults``:
    fault specs (``NAME[:PARAM=VALUE,...]``) or ``none``; default
    :func:`default_faults`. ``base``: the case every cell starts from (plant,
    simulation settings, ...); its scenario is replaced by ``scenario``.
    ``on_done(i, case, result)`` is called as each cell finishes (result: a
    RunOutput or the exception). If ``outputs`` is a list, it receives the
    RunOutput (or exception) of every cell, in row order.

    Row keys: controller, fault, status (None if crashed), iwpei,
    max_abs_lateral_error_m, crashed, error, plus message, sim_time_s and
    fault_log for reading the table.
    """
    from pathfollow.controllers.registry import controller_names
    from pathfollow.experiments.case import validate_case
    from pathfollow.experiments.compare import rescore

    from pathfollow.experiments.case import Case, check_case_fields
    from pathfollow.params.base import instance_of, name_list, worker_count

    controllers = list(controller_names() if controllers is None else name_list("controllers", controllers))
    faults = list(default_faults() if faults is None else name_list("faults", faults))
    instance_of("scenario", scenario, str, "a scenario name (str)")
    worker_count("workers", workers)
    if base is not None:
        check_case_fields(instance_of("base", base, Case, "a Case or None"))
    cases = matrix_cases(controllers, faults, scenario, base)
    for case in cases:  # bad names or specs fail here, before any run
        validate_case(case)
    results = run_cases(cases, workers=workers, on_done=on_done)
    ok = [r for r in results if isinstance(r, RunOutput)]
    if ok:
        rescore(ok)
    rows = []
    for case, res in zip(cases, results):
        spec = case.faults[0] if case.faults else BASELINE
        row: dict[str, Any] = {"controller": case.controller, "fault": spec}
        if isinstance(res, RunOutput):
            m = res.metrics
            row.update(status=res.result.status, verdict=m.get("verdict"), verdict_reason=m.get("verdict_reason"),
                       iwpei_pct=_finite_or_none(m.get("iwpei_pct")),
                       iwpei=_finite_or_none(m.get("iwpei")), iwpei_shared_pct=_finite_or_none(m.get("iwpei_shared_pct")),
                       max_abs_lateral_error_m=_finite_or_none(m.get("max_abs_lateral_error_m")),
                       oscillation=bool(m.get("oscillation")), cone_hits=m.get("cone_hits"),
                       crashed=False, error=None, message=res.result.message,
                       sim_time_s=_finite_or_none(res.result.sim_time_s), fault_log=list(res.result.fault_log))
        else:
            row.update(status=None, verdict="fail", verdict_reason="error", iwpei_pct=None, iwpei=None, iwpei_shared_pct=None,
                       max_abs_lateral_error_m=None, oscillation=None, cone_hits=None, crashed=True,
                       error=f"{type(res).__name__}: {res}", message="", sim_time_s=None, fault_log=[])
        rows.append(row)
    if outputs is not None:
        outputs.extend(results)
    return rows


def _cell(row: dict[str, Any]) -> str:
    """``pass / 3.2 %`` (the fixed-normaliser IWPEI of a run that passed) or ``fail (REASON)``."""
    from pathfollow.metrics.verdict import label

    if row.get("crashed") is True or str(row.get("crashed")).lower() == "true":
        return "**CRASH**"
    verdict = label(row)
    if verdict != "pass":
        return verdict
    iw = row.get("iwpei_pct")
    return f"pass / {'-' if iw is None or iw != iw else f'{float(iw):.1f} %'}"


def _escape(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def fault_matrix_markdown(rows: Sequence[dict[str, Any]], *, scenario: str = DEFAULT_SCENARIO, command: str = COMMAND,
                          date: str | None = None, version: str | None = None) -> str:
    from pathfollow import __version__
    from pathfollow.sim.faults import FAULTS

    version = version or __version__
    controllers = list(dict.fromkeys(r["controller"] for r in rows))
    faults = list(dict.fromkeys(r["fault"] for r in rows))
    cell = {(r["controller"], r["fault"]): r for r in rows}
    date = date or _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    lines = [
        "# Fault matrix",
        "",
        f"Generated by `{command}` on scenario `{scenario}` with pathfollow {version}, {date}.",
        "",
        "Rows: controllers; columns: faults with their default parameters (`none`: no fault).",
        "Cell: `pass / IWPEI %` for a run that passed (completed, no sustained steer limit cycle, no cone hit; IWPEI in percent on the "
        "scenario's fixed normalisers, `iwpei_pct`; `-`: not defined), else `fail (REASON)` (the run's status, `oscillation` or "
        "`cones: N`; rows.csv keeps every run's IWPEI).",
        "`CRASH`: the run raised instead of ending with a status (a defect).",
        "",
        "| controller | " + " | ".join(faults) + " |",
        "|---|" + "---|" * len(faults),
    ]
    for c in controllers:
        lines.append(f"| {c} | " + " | ".join(_cell(cell[(c, f)]) if (c, f) in cell else "" for f in faults) + " |")
    lines += ["", "Fault defaults:", ""]
    for f in faults:
        name = f.partition(":")[0]
        if name in FAULTS:
            params = FAULTS[name].params_type()
            vals = ", ".join(f"{fl.name}={getattr(params, fl.name)!r}" for fl in dataclasses.fields(params))
            lines.append(f"- `{f}`: {vals}")
    crashes = [r for r in rows if r.get("crashed")]
    if crashes:
        lines += ["", "Crashes:", ""]
        lines += [f"- `{r['controller']}` x `{r['fault']}`: {_escape(r['error'])}" for r in crashes]
    return "\n".join(lines) + "\n"


def write_fault_matrix_markdown(rows: Sequence[dict[str, Any]], path, *, scenario: str = DEFAULT_SCENARIO, command: str = COMMAND) -> Path:
    """Write the matrix as a markdown table (atomically); returns the path."""
    from pathfollow.io import write_text

    path = Path(path)
    write_text(path, fault_matrix_markdown(rows, scenario=scenario, command=command))
    return path


def matrix_meta(outputs: Sequence[Any], *, scenario: str, command: str) -> dict[str, Any]:
    """What a generated fault-matrix document records beside its rows: command, date, version, shared normalisers."""
    from pathfollow import __version__

    ok = [o for o in outputs if isinstance(o, RunOutput)]
    return {"scenario": scenario, "command": command, "version": __version__,
            "date": _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
            "iwpei_norm_error": ok[0].metrics.get("iwpei_norm_error") if ok else None,
            "iwpei_norm_steer": ok[0].metrics.get("iwpei_norm_steer") if ok else None}


def main(argv: Sequence[str] | None = None) -> int:
    import argparse
    import sys

    ap = argparse.ArgumentParser(prog="python -m pathfollow.experiments.fault_matrix", description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="docs/fault-matrix.md", help="markdown file to write")
    ap.add_argument("--scenario", default=DEFAULT_SCENARIO)
    ap.add_argument("--controllers", default=None, help="comma-separated (default: all registered)")
    ap.add_argument("--faults", default=None, help="comma-separated fault names (default: none + all)")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    controllers = args.controllers.split(",") if args.controllers else None
    faults = args.faults.split(",") if args.faults else None
    total = [0]

    def progress(i, case, res):
        total[0] += 1
        print(f"[{total[0]}] {case.label}: {getattr(getattr(res, 'result', None), 'status', None) or type(res).__name__}", file=sys.stderr, flush=True)

    rows = fault_matrix(controllers, faults, args.scenario, args.workers, progress)
    cmd = "python -m pathfollow.experiments.fault_matrix " + " ".join(argv if argv is not None else sys.argv[1:])
    write_fault_matrix_markdown(rows, args.out, scenario=args.scenario, command=cmd.strip())
    print(args.out)
    return 1 if any(r["crashed"] for r in rows) else 0


if __name__ == "__main__":
    raise SystemExit(main())
