"""Robustness (paper section IV-D, Table V, Figure 15).

Each controller, with its nominal (Table I) design parameters, drives six
plants: mass 1270, 1470 and 1670 kg, each with tyre A and tyre B. Only the
mass changes (yaw inertia and CG position stay nominal: the paper varies
"vehicle mass" alone; docs/paper-notes.md). Per (eq. 51) is computed per
controller over its six IWPEI values, all runs sharing one pair of normalisers.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Callable, Sequence

from pathfollow.experiments.case import MATCHED_TIRE_SUFFIX, Case, RunOutput, with_controller
from pathfollow.experiments.compare import Comparison, rescore, table_row
from pathfollow.experiments.executor import run_cases

MASSES_KG = (1270.0, 1470.0, 1670.0)
TIRES = ("A", "B")


def variant_label(case: Case) -> str:
    return f"{case.controller}/m{int(round(case.vehicle.mass))}-tire{case.tire}"


def robustness_cases(base: Case, controllers: Sequence[str], masses: Sequence[float] = MASSES_KG, tires: Sequence[str] = TIRES,
                     gains: dict[str, dict[str, Any]] | None = None) -> list[Case]:
    cases = []
    for name in controllers:
        for mass in masses:
            for tire in tires:
                if base.tire.endswith(MATCHED_TIRE_SUFFIX) and not tire.endswith(MATCHED_TIRE_SUFFIX):
                    tire = tire + MATCHED_TIRE_SUFFIX  # a matched-tyres base keeps its tyres matched
                c = with_controller(base, name, gains, vehicle=base.vehicle.replace(mass=float(mass)), tire=tire)
                cases.append(dataclasses.replace(c, label=variant_label(c)))
    return cases


def robustness(base: Case, controllers: Sequence[str], *, masses: Sequence[float] = MASSES_KG, tires: Sequence[str] = TIRES,
               workers: int = 1, on_done: Callable | None = None, gains: dict[str, dict[str, Any]] | None = None) -> tuple[Comparison, list[dict[str, Any]]]:
    from pathfollow.metrics.iwpei import per as per_fluctuation

    cases = robustness_cases(base, controllers, masses, tires, gains)
    results = run_cases(cases, workers=workers, on_done=on_done)
    outputs = [r for r in results if isinstance(r, RunOutput)]
    errors = {c.label: f"{type(r).__name__}: {r}" for c, r in zip(cases, results) if not isinstance(r, RunOutput)}
    ne, ns = rescore(outputs) if outputs else (None, None)
    rows = [table_row(o, {"mass_kg": o.case.vehicle.mass, "tire": o.case.tire, "variant": o.case.label}) for o in outputs]
    per_rows = []
    for name in controllers:
        vals = [o.metrics.get("iwpei") for o in outputs if o.case.controller == name]
        finite = [v for v in vals if v is not None]
        statuses = [o.metrics.get("status") for o in outputs if o.case.controller == name]
        per_rows.append({
            "controller": name,
            "per": per_fluctuation(finite) if len(finite) == len(vals) and finite else None,
            "iwpei_min": min(finite) if finite else None,
            "iwpei_max": max(finite) if finite else None,
            "n_variants": len(vals),
            "n_completed": sum(1 for s in statuses if s == "completed"),
        })
    return Comparison(outputs, rows, ne, ns, errors), per_rows
