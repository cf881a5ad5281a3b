"""A small ReproduceResult built from real runs (seconds, not minutes) for the report tests."""

from __future__ import annotations

from pathfollow.experiments.compare import compare
from pathfollow.experiments.reproduce import (OPEN_CHOICES, PAPER_TABLE3, PAPER_TABLE4, PAPER_TABLE5, ReproduceResult, _reading_case,
                                              scenario_table)
from pathfollow.experiments.robustness import robustness
from pathfollow.sim.config import SimConfig

CONTROLLERS = ("stanley", "sta", "sta-rate")


def mini_reproduce() -> ReproduceResult:
    """eq14 only: handling cut to 8 s, dlc-120 whole (sta spins there), robustness on dlc-120 over two masses with tyre A."""
    sims = {"handling": SimConfig(duration=8.0, initial_offset=0.5), "dlc-120": SimConfig()}
    scenarios = {f"eq14/{name}": compare(_reading_case("eq14", scenario=name, sim=sim), CONTROLLERS) for name, sim in sims.items()}
    comp, per_rows = robustness(_reading_case("eq14", scenario="dlc-120", sim=sims["dlc-120"]), CONTROLLERS, masses=(1270.0, 1670.0), tires=("A",))
    t3 = [{"reading": "eq14", **r} for r in scenario_table(scenarios["eq14/handling"], PAPER_TABLE3)]
    t4 = [{"reading": "eq14", **r} for r in scenario_table(scenarios["eq14/dlc-120"], PAPER_TABLE4)]
    t5 = [{"reading": "eq14", "scenario": "dlc-120", **r, "per_pct_paper": PAPER_TABLE5.get(r["controller"])} for r in per_rows]
    timing = [{"reading": "eq14", "scenario": name.split("/")[1], "controller": o.case.controller, "median_us": o.metrics["step_time_median_us"],
               "total_ms": o.metrics["step_time_total_ms"], "paper_ms": (PAPER_TABLE3 if "handling" in name else PAPER_TABLE4).get(o.case.controller, (None, None))[1]}
              for name, c in scenarios.items() for o in c.outputs]
    return ReproduceResult(t3, t4, t5, [], timing, True, 1.0, scenarios=scenarios, robustness={"eq14/dlc-120": (comp, per_rows)},
                           open_choices=list(OPEN_CHOICES))
