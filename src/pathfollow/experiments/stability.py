"""Stability maps: where each controller holds (issue 10).

Per controller, two grids of initial conditions against speed -- initial lateral
offset x speed ("offset", heading aligned) and initial heading error x speed
("heading", on the path) -- each on two roads: a straight and a circle of
``radius_m`` (150 m) driven to the left. Each cell is one closed-loop run of
``duration_s`` at constant speed on the chosen plant and reading of eq. 14 (the
definitions of :mod:`pathfollow.experiments.reproduce`, not restated here).

Circle speeds are kept only where the steady lateral demand fits the plant's
friction with a margin: V^2/R <= friction_margin * mu * g (``circle_speed_limit``);
the margin (0.7, as for ``dlc-120``) leaves room for the transient from the
initial error and for the tyre's peak lying below mu (Tire A: 0.93*mu at Fz0).

Each cell records its status, the settling time within ``band_m`` (5 cm: from
then on |e| stays inside up to the end of the run, :mod:`pathfollow.metrics.settling`),
peak |e|, final |e| and the steer total variation. A cell is **green** when it
passes (:mod:`pathfollow.metrics.verdict`, a recovery case): the run completed, its
steer is in no sustained limit cycle (``oscillation``), it settled within
``green_within_s`` (5 s) -- the issue's "|e| < 5 cm within 5 s" -- and its steer holds
still once settled (no ``chatter``: at most 1 deg/s of steer travel over the last
``duration_s - green_within_s`` seconds). A cell that settles while its steer limit-cycles
at the rate limit, or chatters at 5 Hz at 15 km/h, is not green. The runs go through the sweep machinery, so every
finished cell is committed at once to ``DIR/cases/<key>.json`` and a re-run
computes only what is missing; once every cell is done they are packed into
``DIR/cases.jsonl.gz``, which a re-run reads the same way.

Initial offsets are positive to the left, i.e. towards the inside of the circle;
heading errors positive to the left (turning further away from the path for a
positive offset). Runs end "off-path" at |e| > ``OFF_PATH_M`` (5 m, beyond the
largest offset of the grids) rather than the default 2 m, so that a 2 m offset
cell can show whether it converges.
"""

from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path
from typing import Any, Callable, Sequence

from pathfollow.errors import ValidationError, unknown_name
from pathfollow.experiments.case import Case, validate_case, with_controller
from pathfollow.experiments.readings import apply_reading, check_reading
from pathfollow.metrics.settling import settling_metrics
from pathfollow.metrics.verdict import judge
from pathfollow.params.vehicle import C_CLASS, VehicleParams
from pathfollow.sim.config import SimConfig

GRIDS = ("offset", "heading")
ROADS = ("straight", "circle")
GRAVITY = 9.80665  # m/s^2
OFF_PATH_M = 5.0
MAX_OFFSET_M = 4.0  # below OFF_PATH_M with room to overshoot
MAX_HEADING_DEG = 45.0
STRAIGHT_EXTRA_M = 100.0  # straight length beyond the distance driven in duration_s

FULL_OFFSETS_M = tuple(0.25 * i for i in range(9))  # 0 .. 2 m
FULL_HEADINGS_DEG = tuple(float(i) for i in range(11))  # 0 .. 10 deg
FULL_SPEEDS_KMH = tuple(float(v) for v in range(10, 131, 10))  # 10 .. 130 km/h
QUICK_OFFSETS_M = (0.0, 0.5, 1.0, 2.0)
QUICK_HEADINGS_DEG = (0.0, 2.5, 5.0, 10.0)
QUICK_SPEEDS_KMH = (30.0, 60.0, 90.0, 120.0)

# the target region for sta-rate: 0-1 m / 0-5 deg x 30-120 km/h
TARGET_OFFSET_M = 1.0
TARGET_HEADING_DEG = 5.0
TARGET_SPEEDS_KMH = (30.0, 120.0)

CELL_METRICS = ("settle_time_s", "peak_abs_lateral_error_m", "final_abs_lateral_error_m", "steer_tv_rad", "hold_steer_tv_per_s", "steer_chatter")
TABLE_COLUMNS = (
    "reading", "plant", "controller", "grid", "road", "speed_kmh", "initial_offset_m", "initial_heading_deg",
    "status", "settle_time_s", "settled", "green", "verdict", "verdict_reason", "oscillation", "peak_abs_lateral_error_m",
    "final_abs_lateral_error_m", "steer_tv_rad", "steer_tv_per_s", "hold_steer_tv_per_s", "steer_chatter", "sim_time_s", "key",
)
SUMMARY_COLUMNS = ("reading", "plant", "controller", "grid", "road", "n_cells", "n_completed", "n_green", "green_share", "n_target", "green_share_target")


@dataclasses.dataclass(frozen=True)
class StabilityGrid:
    """The grid resolution and the judgement of a cell (SI inside except the km/h and deg axes named so)."""

    offsets_m: tuple[float, ...] = FULL_OFFSETS_M
    headings_deg: tuple[float, ...] = FULL_HEADINGS_DEG
    speeds_kmh: tuple[float, ...] = FULL_SPEEDS_KMH
    radius_m: float = 150.0
    duration_s: float = 10.0
    band_m: float = 0.05
    green_within_s: float = 5.0
    friction_margin: float = 0.7

    @classmethod
    def quick(cls, **changes) -> "StabilityGrid":
        return cls(offsets_m=QUICK_OFFSETS_M, headings_deg=QUICK_HEADINGS_DEG, speeds_kmh=QUICK_SPEEDS_KMH).replace(**changes)

    def replace(self, **changes) -> "StabilityGrid":
        return dataclasses.replace(self, **changes)

    def validate(self) -> None:
        """Bad values raise ValidationError naming the CLI option."""
        for option, values, low, high in (("--offsets", self.offsets_m, -MAX_OFFSET_M, MAX_OFFSET_M), ("--headings", self.headings_deg, -MAX_HEADING_DEG, MAX_HEADING_DEG),
                                          ("--speeds-kmh", self.speeds_kmh, 1.0, 250.0)):
            if not values:
                raise ValidationError(option, values, "give at least one value")
            for v in values:
                if not (isinstance(v, (int, float)) and math.isfinite(v) and low <= v <= high):
                    raise ValidationError(option, v, f"each value must be a number in [{low:g}, {high:g}]")
            if len(set(values)) != len(values):
                raise ValidationError(option, list(values), "values must be distinct")
        for option, v, low, high in (("--radius-m", self.radius_m, 10.0, 10000.0), ("--duration-s", self.duration_s, 1.0, 600.0), ("--band-m", self.band_m, 1e-4, 1.0),
                                     ("--green-within-s", self.green_within_s, 0.0, 600.0), ("--friction-margin", self.friction_margin, 0.05, 1.0)):
            if not (isinstance(v, (int, float)) and math.isfinite(v) and low <= v <= high):
                raise ValidationError(option, v, f"must be in [{low:g}, {high:g}]")
        if self.green_within_s >= self.duration_s:
            raise ValidationError("--green-within-s", self.green_within_s, f"must be below --duration-s ({self.duration_s:g}): a cell must show that it stays settled")

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


def circle_speed_limit(radius_m: float, friction: float, margin: float, gravity: float = GRAVITY) -> float:
    """Largest speed (m/s) whose steady lateral demand V^2/R is within margin*mu*g."""
    return math.sqrt(margin * friction * gravity * radius_m)


def road_speeds(road: str, grid: StabilityGrid, friction: float) -> tuple[list[float], list[float]]:
    """(kept, dropped) speeds in km/h for ``road``: the circle keeps those that fit the friction."""
    if road == "straight":
        return list(grid.speeds_kmh), []
    limit_kmh = 3.6 * circle_speed_limit(grid.radius_m, friction, grid.friction_margin)
    kept = [v for v in grid.speeds_kmh if v <= limit_kmh]
    return kept, [v for v in grid.speeds_kmh if v > limit_kmh]


@dataclasses.dataclass(frozen=True)
class Cell:
    controller: str
    grid: str
    road: str
    speed_kmh: float
    offset_m: float
    heading_deg: float
    case: Case


def _road_case(base: Case, road: str, speed_kmh: float, grid: StabilityGrid) -> Case:
    if road == "straight":
        params = {"length_m": speed_kmh / 3.6 * grid.duration_s + STRAIGHT_EXTRA_M, "speed_kmh": speed_kmh}
    else:
        params = {"radius_m": grid.radius_m, "speed_kmh": speed_kmh, "laps": 1}
    return dataclasses.replace(base, scenario=road, scenario_params=params, path_file=None, speed=None)


def stability_cells(controllers: Sequence[str], grid: StabilityGrid, *, plant: str = "dual-track", reading: str = "eq14", vehicle: VehicleParams = C_CLASS,
                    tire: str = "A", gains: dict[str, dict[str, Any]] | None = None, plant_kernel: str = "scalar") -> list[Cell]:
    """Every cell of every map, as explicit cases (validated before any run); ``plant_kernel`` is ``sim.plant_kernel``."""
    grid.validate()
    check_reading(reading)
    # loop "auto": the controllers with a compiled law run compiled (the same cells bit for bit; a map
    # reads no computation time)
    sim = SimConfig(duration=grid.duration_s, max_lateral_error=OFF_PATH_M, loop="auto", plant_kernel=plant_kernel)
    base = apply_reading(Case(controller=controllers[0], plant=plant, vehicle=vehicle, tire=tire, sim=sim), reading)
    cells = []
    for controller in controllers:
        for grid_name in GRIDS:
            axis = grid.offsets_m if grid_name == "offset" else grid.headings_deg
            for road in ROADS:
                for speed in road_speeds(road, grid, vehicle.friction)[0]:
                    for value in axis:
                        offset, heading = (value, 0.0) if grid_name == "offset" else (0.0, value)
                        case = _road_case(with_controller(base, controller, gains), road, speed, grid)
                        case = dataclasses.replace(case, sim=case.sim.replace(initial_offset=offset, initial_heading=math.radians(heading)),
                                                   label=f"{controller} {road} v={speed:g}km/h e0={offset:g}m psi0={heading:g}deg band={grid.band_m:g}m")
                        cells.append(Cell(controller, grid_name, road, speed, offset, heading, case))
    for name in controllers:
        validate_case(with_controller(base, name, gains))
    return cells


def check_controllers(names: Sequence[str]) -> list[str]:
    """Registered, available controller names (the registry's list, checked explicitly)."""
    from pathfollow.controllers.registry import controller_names

    known = controller_names()
    names = [n.strip() for n in names if n.strip()]
    if not names:
        raise ValidationError("--controllers", names, "give a comma-separated list of controller names")
    for n in names:
        if n not in known:
            raise unknown_name("--controllers", n, "or unavailable controller", known)
    if len(set(names)) != len(names):
        raise ValidationError("--controllers", names, "names must be distinct")
    return names


@dataclasses.dataclass
class StabilityResult:
    table: list[dict[str, Any]]  # one row per cell, TABLE_COLUMNS
    summary: list[dict[str, Any]]  # one row per controller, grid and road (and road "both")
    grid: StabilityGrid
    reading: str
    plant: str
    dropped_circle_speeds_kmh: list[float]
    circle_speed_limit_kmh: float
    n_computed: int
    wall_time_s: float


def cell_verdict(record: dict[str, Any], grid: StabilityGrid) -> tuple[str, str | None]:
    """A cell's verdict: a recovery case, which must also settle within ``grid.green_within_s``."""
    settle = record.get("settle_time_s")
    in_time = record.get("status") == "completed" and settle is not None and settle == settle and settle <= grid.green_within_s
    return judge(record, settled=in_time)


def _cell_figures(grid: StabilityGrid) -> Callable[[Any], dict[str, Any]]:
    def figures(output) -> dict[str, Any]:
        c = output.result.columns
        out: dict[str, Any] = settling_metrics(c["t"], c["lateral_error"], c["steer"], grid.band_m, hold_s=grid.duration_s - grid.green_within_s)
        out["verdict"], out["verdict_reason"] = cell_verdict({**output.metrics, **out}, grid)
        return out

    return figures


def cell_row(cell: Cell, record: dict[str, Any], grid: StabilityGrid, reading: str, plant: str) -> dict[str, Any]:
    status = record.get("status")
    settle = record.get("settle_time_s")
    settled = status == "completed" and settle is not None and settle == settle
    verdict, reason = cell_verdict(record, grid)
    return {
        "reading": reading, "plant": plant, "controller": cell.controller, "grid": cell.grid, "road": cell.road, "speed_kmh": cell.speed_kmh,
        "initial_offset_m": cell.offset_m, "initial_heading_deg": cell.heading_deg, "status": status,
        "settle_time_s": settle if settled else None, "settled": settled, "green": verdict == "pass", "verdict": verdict, "verdict_reason": reason,
        "oscillation": bool(record.get("oscillation")),
        **{m: record.get(m) for m in ("peak_abs_lateral_error_m", "final_abs_lateral_error_m", "steer_tv_rad", "steer_tv_per_s", "hold_steer_tv_per_s",
                                       "steer_chatter", "sim_time_s")},
        "key": cell.case.key(),
    }


def _in_target(row: dict[str, Any]) -> bool:
    lo, hi = TARGET_SPEEDS_KMH
    if not lo <= row["speed_kmh"] <= hi:
        return False
    if row["grid"] == "offset":
        return abs(row["initial_offset_m"]) <= TARGET_OFFSET_M
    return abs(row["initial_heading_deg"]) <= TARGET_HEADING_DEG


def summarise(table: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Green share per controller, grid and road (and both roads), overall and over the target region."""
    groups: dict[tuple, list[dict[str, Any]]] = {}
    for row in table:
        for road in (row["road"], "both"):
            groups.setdefault((row["reading"], row["plant"], row["controller"], row["grid"], road), []).append(row)
    out = []
    for (reading, plant, controller, grid, road), rows in groups.items():
        target = [r for r in rows if _in_target(r)]
        n_green = sum(r["green"] for r in rows)
        out.append({
            "reading": reading, "plant": plant, "controller": controller, "grid": grid, "road": road, "n_cells": len(rows),
            "n_completed": sum(r["status"] == "completed" for r in rows), "n_green": n_green, "green_share": n_green / len(rows),
            "n_target": len(target), "green_share_target": (sum(r["green"] for r in target) / len(target)) if target else None,
        })
    order = {"straight": 0, "circle": 1, "both": 2}
    first = {name: i for i, name in reversed(list(enumerate(r["controller"] for r in table)))}  # controllers in the order given
    return sorted(out, key=lambda r: (r["reading"], r["plant"], first[r["controller"]], GRIDS.index(r["grid"]), order[r["road"]]))


def run_stability(out_dir: Path, controllers: Sequence[str], grid: StabilityGrid | None = None, *, plant: str = "dual-track", reading: str = "eq14",
                  vehicle: VehicleParams = C_CLASS, tire: str = "A", workers: int = 1, on_done: Callable | None = None,
                  gains: dict[str, dict[str, Any]] | None = None, plant_kernel: str = "scalar") -> StabilityResult:
    """Run (or resume) every map and write ``stability.csv``, ``summary.csv`` and ``config.json`` in ``out_dir``."""
    import pandas as pd

    from pathfollow.experiments.case import run_record
    from pathfollow.experiments.sweep import run_sweep
    from pathfollow.io import write_frame_csv, write_json

    t0 = time.perf_counter()
    grid = grid or StabilityGrid()
    controllers = check_controllers(controllers)
    cells = stability_cells(controllers, grid, plant=plant, reading=reading, vehicle=vehicle, tire=tire, gains=gains, plant_kernel=plant_kernel)
    out_dir = Path(out_dir)
    computed = []

    def done(i, case, res):
        computed.append(case.key())
        if on_done:
            on_done(i, case, res)

    # thousands of small cells: packed into cases.jsonl.gz once all are done, results.parquet only
    # (stability.csv is the table people read); keeps a full reproduce's folder small (issue 11 item 12)
    rows = run_sweep(out_dir, [c.case for c in cells], workers=workers, on_done=done, metrics_of=_cell_figures(grid), extra_metrics=CELL_METRICS,
                     pack=True, csv=False)
    records: dict[str, dict[str, Any]] = {}
    for r in rows:
        records.setdefault(r["key"], {})[r["metric"]] = r["value"]
    table = [cell_row(c, records[c.case.key()], grid, reading, plant) for c in cells]
    summary = summarise(table)
    write_frame_csv(out_dir / "stability.csv", pd.DataFrame(table, columns=list(TABLE_COLUMNS)))
    write_frame_csv(out_dir / "summary.csv", pd.DataFrame(summary, columns=list(SUMMARY_COLUMNS)))
    kept, dropped = road_speeds("circle", grid, vehicle.friction)
    limit_kmh = 3.6 * circle_speed_limit(grid.radius_m, vehicle.friction, grid.friction_margin)
    write_json(out_dir / "config.json", {
        "controllers": list(controllers), "grid": grid.to_dict(), "plant": plant, "reading": reading, "tire": tire, "friction": vehicle.friction,
        "circle_speed_limit_kmh": limit_kmh, "dropped_circle_speeds_kmh": dropped, "off_path_m": OFF_PATH_M, "n_cells": len(cells),
        **run_record(cells[0].case),
    })
    return StabilityResult(table, summary, grid, reading, plant, dropped, limit_kmh, len(computed), time.perf_counter() - t0)


def reproduce_stability(out_dir: Path, controllers: Sequence[str], *, quick: bool = False, workers: int = 1, on_done: Callable | None = None,
                        gains: dict[str, dict[str, Any]] | None = None, plant_kernel: str = "scalar") -> StabilityResult:
    """The maps ``reproduce`` includes: dual-track plant, reading eq14, the full grid (coarse with ``quick``)."""
    grid = StabilityGrid.quick() if quick else StabilityGrid()
    return run_stability(out_dir, controllers, grid, plant="dual-track", reading="eq14", workers=workers, on_done=on_done, gains=gains)
