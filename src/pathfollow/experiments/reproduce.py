"""Regenerate the paper's evaluation (section IV) beside its published numbers.

Tables III and IV: IWPEI and computation time of Stanley, SMC, MPC and STA on
the handling course (normal driving) and the 120 km/h double lane change
(fierce driving); Table V: Per over the six robustness plants. The abstract's
"reductions" are percentage-point differences of IWPEI (87.1 - 46.6 = 40.5);
both the points and the relative reductions are reported. Nothing here is
tuned to agree with the paper.
"""

from __future__ import annotations

import dataclasses
import time
from typing import Any, Callable

from pathfollow.experiments.case import Case
from pathfollow.experiments.compare import Comparison, compare
from pathfollow.experiments.reproduce_tables import ReproduceTableSet
from pathfollow.experiments.readings import MATCHED_TYRE_READINGS, READINGS, apply_reading  # noqa: F401 - part of this module's API
from pathfollow.experiments.robustness import MASSES_KG, TIRES, robustness
from pathfollow.metrics.registry import view
from pathfollow.sim.config import SimConfig

PAPER_CONTROLLERS = ("stanley", "smc", "mpc", "sta")
# every table and figure also shows the super-twisting controller designed with eq. 14 (issue 10)
REPRODUCE_CONTROLLERS = PAPER_CONTROLLERS + ("sta-rate",)

# published values, percent and milliseconds
PAPER_TABLE3 = {"stanley": (87.1, 70.2), "smc": (72.4, 93.6), "mpc": (57.5, 337.0), "sta": (46.6, 95.0)}
PAPER_TABLE4 = {"stanley": (80.8, 76.0), "smc": (42.3, 94.0), "mpc": (25.1, 314.0), "sta": (18.3, 96.0)}
PAPER_TABLE5 = {"stanley": 29.4, "smc": 29.1, "mpc": 12.7, "sta": 6.8}
PAPER_REDUCTIONS = {
    "handling": {"stanley": 40.5, "smc": 25.8, "mpc": 10.9},
    "dlc-120": {"stanley": 62.5, "smc": 24.0, "mpc": 6.8},
    "per": {"stanley": 22.6, "smc": 22.3, "mpc": 5.9},
}

OPEN_CHOICES = [
    "CarSim's handling course geometry is not public: a synthesized course meeting every figure the paper gives is used (scenario `handling`).",
    "The exact ISO 3888-1 course cannot be driven at 120 km/h with mu = 0.85: `dlc-120` keeps the ISO widths and offset and lengthens the transitions until the reference's peak lateral acceleration is 0.7*mu*g.",
    "IWPEI normalisers (max(|e_trc|, |e_yawrate|) and |delta_f|max) are not given: beside the paper's numbers (iwpei_shared_pct, and the reductions) the largest values over all runs compared are used; the primary iwpei_pct, which ranks runs, uses fixed normalisers of each scenario's reference (its peak yaw rate and eq. 8 steer), the same whatever else is compared.",
    "max(|e_trc|, |e_yawrate|) mixes metres and rad/s; it is taken numerically in SI units.",
    "'Computation time' in Tables III-IV is not defined (total or per step, and on which hardware): we report the total controller compute time of each run and the per-step median and p99.",
    "The abstract's 'reductions' are percentage-point differences of IWPEI and Per, not relative reductions: both are reported.",
    "The STA super-twisting terms are scaled by m/(mu*Cf) like the equivalent control (the reading consistent with eq. 29); `sta-literal` is the formula as printed.",
    "The paper's gains break its own condition k2 = 0.5*lambda2*k1 (2.7 vs 5): the paper's gains are used as published (see `pathfollow gains`).",
    "The sideslip observer (the paper's ref. 44) is not given: a super-twisting observer on the single-track model is used.",
    "The MPC of ref. 37 is not specified in the paper: a nonlinear MPC over previewed path points with a lateral-acceleration penalty, tuned on a separate training path.",
    "The plant is our dual-track model with Table II's tyres, not CarSim: the model mismatch against the design model (Table I) is ours, not the paper's.",
    "Eq. 14's 25 deg/s rate limit makes the paper's SMC and STA (with its gains) unstable: the high-gain sign and |s|^0.5 terms behind a rate-limited actuator give a growing oscillation. Two readings are reported: 'eq14' (both limits, as printed) and 'no-rate-limit' (the +-20 deg angle limit only).",
    "Table II's tyres (27525 N/rad and 5100 N at 5500 N) are soft: peak lateral force near 25 deg of slip. With them the plant's axle stiffnesses (47.2/29.4 kN/rad) differ from Table I's (25.75/34.95) and its understeer gradient is 1.4 deg/g against the design model's 12.9 deg/g: at 120 km/h the plant's steady yaw-rate gain is about five times the design model's.",
    "A third reading, 'matched-tyres', is 'eq14' on plant tyres matched per axle to the design model's mu*Cf and mu*Cr at the static loads (tyre shape and peak kept): it separates what the Table I/II mismatch does from what the rate limit does.",
    "Robustness variants change the mass only (yaw inertia and CG position kept nominal); the scenario the paper used for Figure 15 is not stated, so both scenarios are run.",
]


@dataclasses.dataclass
class ReproduceResult(ReproduceTableSet):
    scenarios: dict[str, Comparison] = dataclasses.field(default_factory=dict)
    robustness: dict[str, tuple[Comparison, list[dict[str, Any]]]] = dataclasses.field(default_factory=dict)
    open_choices: list[str] = dataclasses.field(default_factory=list)
    stability: Any = None  # StabilityResult of the stability maps (issue 10), when asked for


def _pct(v):
    return None if v is None else 100.0 * v


def scenario_table(comp: Comparison, paper: dict[str, tuple[float, float]]) -> list[dict[str, Any]]:
    rows = []
    by_name = {o.case.controller: o for o in comp.outputs}
    names = [o.case.controller for o in comp.outputs] + [n for n in comp.errors if n not in by_name]
    for name in [n for n in PAPER_CONTROLLERS if n not in names] + names:
        o = by_name.get(name)
        m = o.metrics if o else {}
        rows.append({
            "controller": name,
            "status": m.get("status", "error" if name in comp.errors else "missing"),
            "verdict": m.get("verdict", "fail"),
            "verdict_reason": m.get("verdict_reason") if m else ("error" if name in comp.errors else "missing"),
            "iwpei_pct": m.get("iwpei_pct"),  # the primary IWPEI: fixed normalisers of the scenario (metrics/registry.py)
            "iwpei_shared_pct": _pct(m.get("iwpei")),
            "iwpei_own_pct": m.get("iwpei_own_pct"),
            "iwpei_pct_paper": paper.get(name, (None, None))[0],
            "compute_time_total_ms": m.get("step_time_total_ms"),
            "compute_time_median_us": m.get("step_time_median_us"),
            "compute_time_p99_us": m.get("step_time_p99_us"),
            "compute_time_paper_ms": paper.get(name, (None, None))[1],
            **{k: m.get(k) for k in view("paper-table")},
            "iwpei_norm_error": comp.norm_error,
            "iwpei_norm_steer": comp.norm_steer,
        })
    return rows


def reductions_rows(key: str, ours: dict[str, float | None], paper: dict[str, float], subject: str = "sta") -> list[dict[str, Any]]:
    """How far ``subject`` (the paper's STA, or sta-rate beside it) is below each benchmark."""
    rows = []
    sta = ours.get(subject)
    for name, paper_points in paper.items():
        other = ours.get(name)
        points = None if (sta is None or other is None) else other - sta
        rel = None if (sta is None or not other) else 100.0 * (other - sta) / other
        rows.append({"comparison": key, "sta_vs": name, "paper_points": paper_points if subject == "sta" else None, "ours_points": points,
                     "ours_relative_pct": rel, "subject": subject})
    return rows


def _reading_case(reading: str, **kw) -> Case:
    return apply_reading(Case(**kw), reading)


# stability maps (issue 10) of these controllers; an unknown name is an error, never dropped
STABILITY_CONTROLLERS = ("stanley", "smc", "sta", "sta-rate", "lqr", "mpc")


def _robustness_plan(quick: bool) -> tuple[tuple[float, ...], tuple[str, ...]]:
    """(masses, scenarios) of the robustness runs."""
    return ((MASSES_KG[0], MASSES_KG[-1]) if quick else MASSES_KG), (("dlc-120",) if quick else ("dlc-120", "handling"))


def run_count(*, quick: bool = False, controllers=REPRODUCE_CONTROLLERS, readings=tuple(READINGS), stability: bool = True,
              stability_controllers=STABILITY_CONTROLLERS) -> int:
    """How many runs :func:`reproduce` makes (stability cells included): the total of a progress display."""
    masses, robust_scenarios = _robustness_plan(quick)
    per_reading = 2 * len(controllers) + len(robust_scenarios) * len(controllers) * len(masses) * len(TIRES)
    cells = 0
    if stability:
        from pathfollow.experiments.stability import StabilityGrid, stability_cells

        grid = StabilityGrid.quick() if quick else StabilityGrid()
        cells = len({c.case.key() for c in stability_cells(list(stability_controllers), grid)})
    return len(readings) * per_reading + cells


def reproduce(*, quick: bool = False, workers: int = 1, controllers=REPRODUCE_CONTROLLERS, readings=tuple(READINGS), on_done: Callable | None = None,
              on_stage: Callable[[str], None] | None = None, stability_dir=None, stability_controllers=STABILITY_CONTROLLERS,
              gains: dict[str, dict[str, Any]] | None = None) -> ReproduceResult:
    """``gains``: controller -> parameters (a gains file's tables) for every run; others keep their defaults."""
    t0 = time.perf_counter()
    from pathfollow.controllers.registry import controller_class

    for name in (*controllers, *(stability_controllers if stability_dir is not None else ())):
        controller_class(name)  # an unknown name fails here, before any run
    sims = {
        "handling": SimConfig(duration=30.0) if quick else SimConfig(),
        "dlc-120": SimConfig(),
    }
    masses, robust_scenarios = _robustness_plan(quick)
    scenarios: dict[str, Comparison] = {}
    robust: dict[str, tuple[Comparison, list[dict[str, Any]]]] = {}
    table3, table4, table5, reductions, timing = [], [], [], [], []
    for reading in readings:
        for name, sim in sims.items():
            if on_stage:
                on_stage(f"[{reading}] {name}: {', '.join(controllers)}")
            comp = compare(_reading_case(reading, scenario=name, sim=sim), controllers, workers=workers, on_done=on_done, gains=gains)
            scenarios[f"{reading}/{name}"] = comp
        for name in robust_scenarios:
            if on_stage:
                on_stage(f"[{reading}] robustness on {name}: {len(controllers)} controllers x {len(masses) * len(TIRES)} plants")
            robust[f"{reading}/{name}"] = robustness(_reading_case(reading, scenario=name, sim=sims[name]), controllers, masses=masses, workers=workers, on_done=on_done, gains=gains)

        t3 = [{"reading": reading, **r} for r in scenario_table(scenarios[f"{reading}/handling"], PAPER_TABLE3)]
        t4 = [{"reading": reading, **r} for r in scenario_table(scenarios[f"{reading}/dlc-120"], PAPER_TABLE4)]
        t5 = []
        for scen in robust_scenarios:
            for r in robust[f"{reading}/{scen}"][1]:
                t5.append({"reading": reading, "scenario": scen, **r, "per_pct_paper": PAPER_TABLE5.get(r["controller"])})
        table3 += t3
        table4 += t4
        table5 += t5
        subjects = [n for n in ("sta", "sta-rate") if n in controllers]
        for subject in subjects:
            reductions += [{"reading": reading, **r} for r in reductions_rows("handling", {r["controller"]: r["iwpei_shared_pct"] for r in t3}, PAPER_REDUCTIONS["handling"], subject)]
            reductions += [{"reading": reading, **r} for r in reductions_rows("dlc-120", {r["controller"]: r["iwpei_shared_pct"] for r in t4}, PAPER_REDUCTIONS["dlc-120"], subject)]
            for scen in robust_scenarios:
                reductions += [{"reading": reading, **r} for r in reductions_rows(f"per ({scen})", {r["controller"]: r["per_pct"] for r in t5 if r["scenario"] == scen}, PAPER_REDUCTIONS["per"], subject)]
        for scen in sims:
            comp = scenarios[f"{reading}/{scen}"]
            sta_med = next((o.metrics.get("step_time_median_us") for o in comp.outputs if o.case.controller == "sta"), None)
            for o in comp.outputs:
                med = o.metrics.get("step_time_median_us")
                timing.append({
                    "reading": reading, "scenario": scen, "controller": o.case.controller, "median_us": med, "p99_us": o.metrics.get("step_time_p99_us"),
                    "max_us": o.metrics.get("step_time_max_us"), "total_ms": o.metrics.get("step_time_total_ms"),
                    "ratio_to_sta": (med / sta_med) if (med and sta_med) else None,
                    "paper_ms": (PAPER_TABLE3 if scen == "handling" else PAPER_TABLE4).get(o.case.controller, (None, None))[1],
                })
    stability = None
    if stability_dir is not None:  # resumable: finished cells are kept under stability_dir
        from pathfollow.experiments.stability import reproduce_stability

        names = tuple(stability_controllers)
        if on_stage:
            on_stage(f"[eq14] stability maps ({'quick' if quick else 'full'} grid): {', '.join(names)}")
        stability = reproduce_stability(stability_dir, names, quick=quick, workers=workers, on_done=on_done, gains=gains)
    return ReproduceResult(table3, table4, table5, reductions, timing, quick, time.perf_counter() - t0, scenarios=scenarios, robustness=robust,
                           open_choices=list(OPEN_CHOICES), stability=stability)
