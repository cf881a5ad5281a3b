"""Simulation settings: step sizes, end conditions, initial condition, seed."""

from __future__ import annotations

import dataclasses
import math
from typing import Any, cast

from pathfollow.errors import ValidationError
from pathfollow.params import limits
from pathfollow.params.base import Check, Params, boolean, finite, in_range, non_negative_int, one_of, param, positive


def _ranged(low: float, high: float, reason: str) -> Check:
    inner = in_range(low, high)

    def check(name: str, value: Any) -> float:
        try:
            return cast(float, inner(name, value))
        except ValidationError as exc:
            raise ValidationError(name, value, f"{exc.allowed} s: {reason}") from None

    return check


def _initial_speed(name: str, value: Any) -> float:
    value = finite(name, value)
    if value > limits.MAX_SPEED:
        raise ValidationError(name, f"{value:g} m/s", limits.speed_kmh_text())
    return cast(float, value)


LOOPS = ("python", "compiled", "auto")
# the plant integrators (sim/integrators.py): RK4 fed eq. 14's actuator solved exactly within the control period (the
# default since issue 27: docs/plant-step.md), RK4 with the actuator stepped once per plant step (0.4.0's), explicit Euler
INTEGRATORS = ("rk4-exact-actuator", "rk4", "euler")
DEFAULT_INTEGRATOR = INTEGRATORS[0]
# how the plant's steps are computed (sim/kernel.py): car by car, or in vectorised blocks of cars (sim/integrators_lanes.py)
PLANT_KERNELS = ("scalar", "lanes", "auto")


@dataclasses.dataclass(frozen=True)
class SimConfig(Params):
    kind = "sim"

    plant_dt: float = param(0.001, "s", "plant integration step (RK4), in [1e-5, 0.01]", _ranged(*limits.PLANT_DT_RANGE, limits.PLANT_DT_REASON))
    control_dt: float = param(0.01, "s", "controller sample period (zero-order hold), in [1e-4, 0.1], a whole multiple of plant_dt", _ranged(*limits.CONTROL_DT_RANGE, limits.CONTROL_DT_REASON))
    max_lateral_error: float = param(2.0, "m", "run ends 'off-path' when |e| exceeds this", positive)
    max_sideslip: float = param(math.radians(20.0), "rad", "run ends 'spun' when |beta| exceeds this", positive)
    max_time: float = param(0.0, "s", "run ends 'timeout' after this (0 = 2.5x the reference travel time + 20 s)", in_range(0.0, limits.MAX_RUN_TIME))
    stall_time: float = param(60.0, "s", "run ends 'timeout' when it gains less than 1 m along the path in this long (0 = off; not with duration)", in_range(0.0, limits.MAX_RUN_TIME))
    duration: float = param(0.0, "s", "if > 0 the run is 'completed' at this time instead of at the path's end", in_range(0.0, limits.MAX_RUN_TIME))
    initial_offset: float = param(0.0, "m", "initial lateral offset from the path, positive left", finite)
    initial_heading: float = param(0.0, "rad", "initial heading relative to the path, positive left", finite)
    initial_speed: float = param(-1.0, "m/s", "initial speed (< 0: the speed profile's first value)", _initial_speed)
    seed: int = param(0, "-", "seed of every random stream of the run", non_negative_int)
    use_true_beta: bool = param(False, "-", "controllers get the true sideslip instead of the observer's estimate", boolean)
    integrator: str = param(DEFAULT_INTEGRATOR, "-", "plant integrator: 'rk4-exact-actuator' (RK4, the steering actuator of eq. 14 solved exactly "
                            "within the period: no first-order error from the actuator; docs/plant-step.md), 'rk4' (the actuator stepped once per plant "
                            "step and held through it, 0.4.0's: first order in plant_dt where the rate limit or a lag acts) or 'euler' (order studies); "
                            "native plants only: an external plant (commonroad-mb, fmu:) takes the applied angle per plant step, as 'rk4'",
                            one_of(INTEGRATORS))
    plant_kernel: str = param("scalar", "-", "how the plant steps are computed: 'scalar' (car by car), 'lanes' (the dual-track plant with the default "
                              "tyre model and the 'rk4-exact-actuator' integrator, cars in vectorised blocks of 8: a lockstep batch (sweep, stability, "
                              "tune, the vector env) runs several cars per instruction, about 3x the plant throughput; a single run pays for a whole "
                              "block. The same integrator: a case's results equal 'scalar''s to rounding, not bit for bit, and do not depend on the "
                              "batch it ran in) or 'auto' ('lanes' where it applies, else 'scalar')", one_of(PLANT_KERNELS))
    loop: str = param("python", "-", "how the samples run: 'python' (observer and controller in Python, their calls timed), 'compiled' (observer, controller and plant in one compiled loop: the same trace bit for bit, step_time_us the compiled law's; an error before the run where a controller, observer or fault has no compiled form) or 'auto' (compiled where it can be)", one_of(LOOPS))

    def validate(self) -> None:
        ratio = self.control_dt / self.plant_dt
        if self.control_dt < self.plant_dt - 1e-12:
            raise ValidationError("sim.control_dt", self.control_dt, f"must be >= plant_dt ({self.plant_dt})")
        if abs(ratio - round(ratio)) > 1e-6:
            raise ValidationError("sim.control_dt", self.control_dt, f"must be a whole multiple of plant_dt ({self.plant_dt})")
        if abs(self.initial_heading) >= math.pi / 2:
            raise ValidationError("sim.initial_heading", self.initial_heading, "must be within +-90 deg")

    @property
    def substeps(self) -> int:
        return int(round(self.control_dt / self.plant_dt))
