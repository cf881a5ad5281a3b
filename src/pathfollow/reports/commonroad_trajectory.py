"""``pathfollow export RUN_DIR --commonroad FILE``: a finished run as a CommonRoad scenario (commonroad-io).

The car becomes a ``DynamicObstacle`` (type CAR) of a CommonRoad XML scenario whose
``TrajectoryPrediction`` holds the trace sampled at the scenario's time step: the source
scenario's (``timeStepSize``, 0.1 s in CommonRoad's benchmarks) for a run on lanelets, 0.1 s
otherwise, or ``time_step`` (``--time-step S``; ``control``: every trace sample, the control
period). A time step that is a multiple of the control period takes every k-th trace sample
as it is; any other is linear interpolation of the trace (yaw unwrapped). State k is
``time_step`` k (k = 0 the initial state). Each state is an
``STState`` (single-track state): ``position`` the CG (trace x, y), ``orientation`` the
yaw, ``velocity`` the CG speed hypot(vx, vy) (CommonRoad's single-track convention: speed
along the velocity vector, ``slip_angle`` beta giving its direction), ``yaw_rate``,
``slip_angle`` and ``steering_angle`` (the applied road-wheel angle). The shape is the
car's body rectangle (length x width) placed so that the CG (the states' origin) lies where
the front axle distance and front overhang put it (commonroad-io 2026's ``RectObstacleShape``
``origin_x_shift``); commonroad-io 2024 (the one the drivability checker runs with) cannot write
that offset for a dynamic obstacle, so there the rectangle is centred on the CG (0.215 m ahead
of the c-class body's centre).

A run on a CommonRoad lanelet path (``--path scenario.xml --lanelet ...``) keeps the
source scenario's lanelet network and its scenario ID (benchmark ID, so its country: the
traffic signs' IDs are read by the country, and a relabelled file reads its speed limits
back as UNKNOWN signs), so the trajectory is drawn on its map and the file is itself a road
``pathfollow run --path FILE --lanelet ...`` follows with the same limits (a 2018b source's
``<speedLimit>`` elements are written as MAX_SPEED signs). The network is read from the
path recorded in metrics.json (absolute since the CLI resolves it; a relative one is tried
from the current directory, then from the run directory); a lanelet run whose file is gone is
an error, not a trajectory without its map. Any other run gets an empty network labelled
``ZAM_pathfollow-1``. Positions are written with ``DECIMALS`` decimals. commonroad-io's
``CommonRoadFileReader(FILE).open()`` reads the file back (the round-trip test does).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from pathfollow.errors import ValidationError

DECIMALS = 8
OBSTACLE_ID = 1000
DEFAULT_TIME_STEP = 0.1  # s: CommonRoad's benchmark scenarios' step, for a run without a source scenario


def load_run(run_dir: Path) -> tuple[dict[str, np.ndarray], dict]:
    """Trace columns (trace.csv, or trace.parquet) and metrics.json of a run directory."""
    from pathfollow.io import check_input_dir

    from pathfollow.io import read_run_metrics

    run_dir = check_input_dir("RUN_DIR", run_dir)
    metrics = read_run_metrics(run_dir)
    from pathfollow.io import read_trace

    columns = read_trace(run_dir)  # trace.parquet (either format) or trace.csv
    missing = [c for c in ("t", "x", "y", "yaw", "vx", "vy", "yaw_rate", "beta", "steer") if c not in columns]
    n = len(columns["t"]) if "t" in columns else 0
    if missing or n < 2:
        raise ValidationError(f"{run_dir}/trace", missing or n, "needs columns t, x, y, yaw, vx, vy, yaw_rate, beta, steer and two samples")
    return columns, metrics


def _check_uniform(t: np.ndarray, dt: float) -> None:
    steps = np.rint((t - t[0]) / dt).astype(int)
    if np.any(np.abs((t - t[0]) / dt - steps) > 1e-3) or np.any(np.diff(steps) != 1):
        raise ValidationError("trace.t", "non-uniform", f"samples must be every control period ({dt} s)")


def resample(columns: dict[str, np.ndarray], control_dt: float, dt: float) -> dict[str, np.ndarray]:
    """The trace at ``t0 + k*dt`` (k = 0..floor(T/dt)): every k-th sample for a multiple of the control period,
    else linear interpolation (yaw unwrapped first, so a turn past +-pi does not interpolate through 0)."""
    t = np.asarray(columns["t"], dtype=float)
    _check_uniform(t, control_dt)
    ratio = dt / control_dt
    if abs(ratio - round(ratio)) < 1e-9 and round(ratio) >= 1:
        return {k: np.asarray(v)[:: int(round(ratio))] for k, v in columns.items()}
    n = int(math.floor((t[-1] - t[0]) / dt + 1e-9)) + 1
    if n < 2:
        raise ValidationError("--time-step", dt, f"longer than the run ({t[-1] - t[0]:.3f} s): no two states")
    grid = t[0] + dt * np.arange(n)
    out = {}
    for k, v in columns.items():
        v = np.asarray(v)
        if v.dtype.kind in "fiu":
            out[k] = np.interp(grid, t, np.unwrap(v) if k == "yaw" else v)
    out["t"] = grid
    return out


def resolve_path_file(path_file: str, run_dir: Path) -> Path | None:
    """The run's path file: as recorded (absolute since the CLI resolves it), else relative to the run directory."""
    for candidate in (Path(path_file), Path(run_dir) / path_file):
        if candidate.is_file():
            return candidate
    return None


def source_scenario(config: dict, run_dir: Path):
    """The lanelet network and header of the run's CommonRoad path file, (None, None) for other runs."""
    path_file = config.get("path_file")
    if not (path_file and config.get("lanelets")):
        return None, None
    found = resolve_path_file(path_file, run_dir)
    if found is None:
        raise ValidationError(f"{run_dir}/metrics.json: config.path_file", path_file,
                              "the run's CommonRoad road network is not there (moved, or a relative --path from another directory)")
    from pathfollow.paths.commonroad import read_header, read_lanelet_network

    return read_lanelet_network(found), read_header(found)


def _body_shape(length: float, width: float, front: float):
    """The body rectangle about the CG: its centre lies ``0.5*length - front`` behind the CG."""
    try:  # commonroad-io >= 2025
        from commonroad.geometry.obstacle_shapes.rect_obstacle_shape import RectObstacleShape
    except ModuleNotFoundError:  # commonroad-io 2024 (the drivability checker's)
        from commonroad.geometry.shape import Rectangle

        # 2024's XML writer drops a dynamic obstacle's rectangle centre: the body is centred on the CG in the file
        return Rectangle(length=length, width=width)
    return RectObstacleShape(width=width, length=length, origin_x_shift=0.5 * length - front)


def trajectory_obstacle(columns: dict[str, np.ndarray], vehicle: dict, dt: float):
    """The car as a CommonRoad DynamicObstacle with one STState per sample of ``columns`` (every ``dt``)."""
    from commonroad.prediction.prediction import TrajectoryPrediction
    from commonroad.scenario.obstacle import DynamicObstacle, ObstacleType
    from commonroad.scenario.state import InitialState, STState
    from commonroad.scenario.trajectory import Trajectory

    _check_uniform(np.asarray(columns["t"], dtype=float), dt)
    n = len(columns["t"])
    speed = np.hypot(columns["vx"], columns["vy"])

    def values(k: int) -> dict:
        return {"position": np.array([columns["x"][k], columns["y"][k]]), "orientation": float(columns["yaw"][k]), "velocity": float(speed[k]),
                "yaw_rate": float(columns["yaw_rate"][k]), "slip_angle": float(columns["beta"][k]), "time_step": k}

    states = [STState(steering_angle=float(columns["steer"][k]), **values(k)) for k in range(1, n)]
    initial = InitialState(acceleration=0.0, **values(0))
    length, width = float(vehicle["length"]), float(vehicle["width"])
    shape = _body_shape(length, width, float(vehicle["cg_to_front_axle"]) + float(vehicle["front_overhang"]))
    return DynamicObstacle(OBSTACLE_ID, ObstacleType.CAR, shape, initial, TrajectoryPrediction(Trajectory(1, states), shape))


def _time_step(time_step, header: dict | None, control_dt: float) -> float:
    if time_step is None:
        dt = header["time_step"] if header is not None else DEFAULT_TIME_STEP
        if not (math.isfinite(dt) and dt > 0):
            raise ValidationError("timeStepSize", dt, "the source scenario's time step must be > 0 s")
        return dt
    if str(time_step).lower() == "control":
        return control_dt
    try:
        dt = float(time_step)
    except ValueError:
        raise ValidationError("--time-step", time_step, "must be a time step in s or 'control' (the control period)") from None
    if not (math.isfinite(dt) and dt > 0):
        raise ValidationError("--time-step", time_step, "must be > 0 s")
    return dt


def export_commonroad(run_dir: Path, out: Path, time_step: float | str | None = None) -> Path:
    """Write the run of ``run_dir`` as a CommonRoad XML scenario ``out``; returns ``out``. ``time_step``: the
    scenario's (s, or ``"control"``); None: the source scenario's, 0.1 s without one."""
    from commonroad.common.file_writer import CommonRoadFileWriter, OverwriteExistingFile
    from commonroad.common.util import FileFormat
    from commonroad.planning.planning_problem import PlanningProblemSet
    from commonroad.scenario.scenario import Scenario, ScenarioID

    out = Path(out)
    if out.suffix.lower() != ".xml":
        raise ValidationError("--commonroad", str(out), "must name a .xml file (CommonRoad XML)")
    columns, metrics = load_run(run_dir)
    config = metrics.get("config", {})
    dt = float(config.get("sim", {}).get("control_dt", 0.0))
    if not (math.isfinite(dt) and dt > 0):
        raise ValidationError(f"{run_dir}/metrics.json", dt, "config.sim.control_dt must be > 0")
    vehicle = config.get("vehicle") or {}
    if not all(k in vehicle for k in ("length", "width", "cg_to_front_axle", "front_overhang")):
        from pathfollow.params.vehicle import C_CLASS

        vehicle = {**C_CLASS.to_dict(), **vehicle}
    network, header = source_scenario(config, Path(run_dir))
    step = _time_step(time_step, header, dt)
    states = resample(columns, dt, step)
    if len(states["t"]) < 2:
        raise ValidationError("--time-step", step, f"longer than the run ({columns['t'][-1] - columns['t'][0]:.3f} s): no two states")
    if header is not None and header["benchmark_id"]:
        scenario_id = ScenarioID.from_benchmark_id(header["benchmark_id"], header["version"])
    else:
        scenario_id = ScenarioID(country_id="ZAM", map_name="pathfollow", map_id=1)
    scenario = Scenario(step, scenario_id)
    if network is not None:
        scenario.replace_lanelet_network(network)
    scenario.add_objects(trajectory_obstacle(states, vehicle, step))
    out.parent.mkdir(parents=True, exist_ok=True)
    source = f"pathfollow {metrics.get('version', '')} run {Path(run_dir).name} ({config.get('controller', '?')}, status {metrics.get('status', '?')})"
    writer = CommonRoadFileWriter(scenario, PlanningProblemSet(), author="pathfollow", affiliation="pathfollow", source=source, tags=set(),
                                  decimal_precision=DECIMALS, file_format=FileFormat.XML)
    tmp = out.with_name(out.name + ".part.xml")
    writer.write_to_file(str(tmp), OverwriteExistingFile.ALWAYS)
    tmp.replace(out)
    return out
