"""Our ``dual-track`` plant as an FMI 2.0 co-simulation FMU (pythonfmu), for ``--plant fmu:FILE.fmu``.

The FMU's script is :mod:`pathfollow.fmi.plant_slave`; the packed parameter
vector travels in it as the resource ``dual_track_plant.json``. See docs/fmu-plant.md.
The model description is completed as the controller FMU's is (:mod:`pathfollow.fmi.model_description`):
SI units defined by their base-unit exponents, a description on every variable, a
``DefaultExperiment`` (start 0, step ``internal_step``; no stop time: the plant has no end), and the
outputs, initial "calculated", listed under ``InitialUnknowns``.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

from pathfollow.errors import ValidationError
from pathfollow.fmi.pythonfmu_build import build_python_fmu
from pathfollow.params.limits import PLANT_DT_RANGE, PLANT_DT_REASON

# name -> (unit, description) of every variable of the plant FMU (plant_slave.py's names)
VARIABLES = {
    "x0": ("m", "start position x (parameter, set before initialisation)"),
    "y0": ("m", "start position y (parameter, set before initialisation)"),
    "yaw0": ("rad", "start yaw angle, ISO 8855 (parameter, set before initialisation)"),
    "speed0": ("m/s", "start speed, rolling straight (parameter, set before initialisation)"),
    "internal_step": ("s", "RK4 step; doStep(h) takes round(h/internal_step) steps (the run's plant_dt reproduces the native plant)"),
    "steer": ("rad", "applied front road-wheel angle, positive left, held over the communication step"),
    "speed_target": ("m/s", "target speed of the plant's PI speed loop, held over the communication step"),
    "x": ("m", "position x of the centre of gravity"),
    "y": ("m", "position y of the centre of gravity"),
    "yaw": ("rad", "yaw angle, ISO 8855 (positive left)"),
    "vx": ("m/s", "longitudinal velocity, body frame"),
    "vy": ("m/s", "lateral velocity, body frame (positive left)"),
    "yaw_rate": ("rad/s", "yaw rate (positive left)"),
    "beta": ("rad", "sideslip angle at the centre of gravity"),
    "ay": ("m/s^2", "lateral acceleration, body frame"),
    "ax": ("m/s^2", "longitudinal acceleration, body frame"),
}


def check_internal_step(internal_step) -> None:
    """The FMU's RK4 step: a positive number of seconds in the native plant step's range (both runtimes)."""
    if not (isinstance(internal_step, (int, float)) and math.isfinite(internal_step) and internal_step > 0):
        raise ValidationError("internal_step", internal_step, "must be a positive number of seconds")
    low, high = PLANT_DT_RANGE  # the native plant step's range: 1e-9 s was accepted and the FMU never got through a step
    if not low <= internal_step <= high:
        raise ValidationError("internal_step", internal_step, f"must lie in [{low:g}, {high:g}] s: {PLANT_DT_REASON}")


def build_dual_track_fmu(out: str | os.PathLike, vehicle=None, tire=None, *, internal_step: float = 0.001) -> Path:
    """Build a co-simulation FMU of our ``dual-track`` plant (pythonfmu) at ``out``; returns its path.

    The car is ``vehicle`` (default the c-class preset) on ``tire`` (default tyre A),
    packed into the FMU; ``internal_step`` is its RK4 step (set it to the run's
    ``plant_dt`` to reproduce the native plant).
    """
    from pathfollow.models import dual_track
    from pathfollow.params.tyres import TIRE_A
    from pathfollow.params.vehicle import C_CLASS

    check_internal_step(internal_step)
    out = Path(out)
    if out.suffix != ".fmu":
        raise ValidationError("out", str(out), "must end in .fmu")
    p = dual_track.pack(vehicle or C_CLASS, tire or TIRE_A)
    resource = json.dumps({"p": p.tolist(), "internal_step": float(internal_step)}).encode()
    units = {name: unit for name, (unit, _) in VARIABLES.items()}
    descriptions = {name: text for name, (_, text) in VARIABLES.items()}
    return build_python_fmu(Path(__file__).with_name("plant_slave.py"), "plant_slave.py", {"dual_track_plant.json": resource}, out, units,
                            descriptions, {"startTime": 0.0, "stepSize": float(internal_step)}, needsExecutionTool="false", canGetAndSetFMUstate="false")
