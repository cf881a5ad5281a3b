"""``pathfollow export RUN_DIR --commonroad FILE``: a finished run as a CommonRoad scenario (commonroad-io).

The car becomes a ``DynamicObstacle`` (type CAR) of a CommonRoad XML scenario whose
``TrajectoryPrediction`` holds every trace sample: the scenario's time step is the run's
control period, sample k is ``time_step`` k (k = 0 the initial state). Each state is an
``STState`` (single-track state): ``position`` the CG (trace x, y), ``orientation`` the
yaw, ``velocity`` the CG speed hypot(vx, vy) (CommonRoad's single-track convention: speed
along the velocity vector, ``slip_angle`` beta giving its direction), ``yaw_rate``,
``slip_angle`` and ``steering_angle`` (the applied road-wheel angle). The shape is the
car's body rectangle (length x width, ``RectObstacleShape``) whose ``origin_x_shift`` puts
the CG (the states' origin) where the front axle distance and front overhang place it, so
the occupancy is the real body's.

A run on a CommonRoad lanelet path (``--path scenario.xml --lanelet ...``) keeps the
source scenario's lanelet network, so the trajectory is drawn on its map; any other run
gets an empty network. Positions are written with ``DECIMALS`` decimals. commonroad-io's
``CommonRoadFileReader(FILE).open()`` reads the file back (the round-trip test does).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from pathfollow.errors import ValidationError

DECIMALS = 8
OBSTACLE_ID = 1000


def load_run(run_dir: Path) -> tuple[dict[str, np.ndarray], dict]:
    """Trace columns (trace.csv, or trace.parquet) and metrics.json of a run directory."""
    from pathfollow.io import check_input_dir

    run_dir = check_input_dir("RUN_DIR", run_dir)
    metrics_file = run_dir / "metrics.json"
    if not metrics_file.is_file():
        raise ValidationError("RUN_DIR", str(run_dir), "has no metrics.json: not a finished run (pathfollow run --out DIR)")
    metrics = json.loads(metrics_file.read_text())
    from pathfollow.io import read_trace

    columns = read_trace(run_dir)  # trace.parquet (either format) or trace.csv
    missing = [c for c in ("t", "x", "y", "yaw", "vx", "vy", "yaw_rate", "beta", "steer") if c not in columns]
    n = len(columns["t"]) if "t" in columns else 0
    if missing or n < 2:
        raise ValidationError(f"{run_dir}/trace", missing or n, "needs columns t, x, y, yaw, vx, vy, yaw_rate, beta, steer and two samples")
    return columns, metrics


def _time_steps(t: np.ndarray, dt: float) -> np.ndarray:
    steps = np.rint((t - t[0]) / dt).astype(int)
    if np.any(np.abs((t - t[0]) / dt - steps) > 1e-3) or np.any(np.diff(steps) != 1):
        raise ValidationError("trace.t", "non-uniform", f"samples must be every control period ({dt} s)")
    return steps


def _source_network(config: dict):
    """The lanelet network of the run's CommonRoad path file, if it had one."""
    path_file = config.get("path_file")
    if path_file and config.get("lanelets") and Path(path_file).is_file():
        from pathfollow.paths.commonroad import read_lanelet_network

        return read_lanelet_network(path_file)
    return None


def trajectory_obstacle(columns: dict[str, np.ndarray], vehicle: dict, dt: float):
    """The car as a CommonRoad DynamicObstacle with one STState per trace sample."""
    from commonroad.geometry.obstacle_shapes.rect_obstacle_shape import RectObstacleShape
    from commonroad.prediction.prediction import TrajectoryPrediction
    from commonroad.scenario.obstacle import DynamicObstacle, ObstacleType
    from commonroad.scenario.state import InitialState, STState
    from commonroad.scenario.trajectory import Trajectory

    steps = _time_steps(columns["t"], dt)
    speed = np.hypot(columns["vx"], columns["vy"])

    def values(k: int) -> dict:
        return {"position": np.array([columns["x"][k], columns["y"][k]]), "orientation": float(columns["yaw"][k]), "velocity": float(speed[k]),
                "yaw_rate": float(columns["yaw_rate"][k]), "slip_angle": float(columns["beta"][k]), "time_step": int(steps[k])}

    states = [STState(steering_angle=float(columns["steer"][k]), **values(k)) for k in range(1, len(steps))]
    first = values(0)
    initial = InitialState(position=first["position"], orientation=first["orientation"], velocity=first["velocity"], yaw_rate=first["yaw_rate"],
                           slip_angle=first["slip_angle"], time_step=0, acceleration=0.0)
    length, width = float(vehicle["length"]), float(vehicle["width"])
    front = float(vehicle["cg_to_front_axle"]) + float(vehicle["front_overhang"])
    # the state's position is the CG; the body's centre lies origin_x_shift behind it
    shape = RectObstacleShape(width=width, length=length, origin_x_shift=0.5 * length - front)
    trajectory = Trajectory(1, states)
    return DynamicObstacle(OBSTACLE_ID, ObstacleType.CAR, shape, initial, TrajectoryPrediction(trajectory, shape))


def export_commonroad(run_dir: Path, out: Path) -> Path:
    """Write the run of ``run_dir`` as a CommonRoad XML scenario ``out``; returns ``out``."""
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
    scenario = Scenario(dt, ScenarioID(country_id="ZAM", map_name="pathfollow", map_id=1))
    network = _source_network(config)
    if network is not None:
        scenario.replace_lanelet_network(network)
    scenario.add_objects(trajectory_obstacle(columns, vehicle, dt))
    out.parent.mkdir(parents=True, exist_ok=True)
    source = f"pathfollow {metrics.get('version', '')} run {Path(run_dir).name} ({config.get('controller', '?')}, status {metrics.get('status', '?')})"
    writer = CommonRoadFileWriter(scenario, PlanningProblemSet(), author="pathfollow", affiliation="pathfollow", source=source, tags=set(),
                                  decimal_precision=DECIMALS, file_format=FileFormat.XML)
    tmp = out.with_name(out.name + ".part.xml")
    writer.write_to_file(str(tmp), OverwriteExistingFile.ALWAYS)
    tmp.replace(out)
    return out
