"""External plants: a car whose dynamics are not one of our compiled models.

A native model (:class:`~pathfollow.models.base.VehicleModel`) is a numba
right-hand side that the simulator compiles into its per-sample kernel. An
external plant is anything else: a Python (or foreign) derivative such as
CommonRoad's multi-body model, or a co-simulation FMU that integrates itself.
The simulator steps both the same way (``pathfollow.sim.external``): our
steering actuator (eq. 14: +-max angle, +-max rate, optional lag) in front of
the plant, our speed loop around a plant that takes an acceleration, the same
observation, trace columns, metrics and statuses.

An :class:`ExternalModel` is the registered entry; ``build(setup)`` makes a
fresh :class:`ExternalPlant` for one run from the run's
:class:`~pathfollow.sim.plant.PlantSetup` (vehicle, tyre). A plant is one of

- a *derivative plant* (``derivative`` set): ``derivative(t, x, steer, drive) -> dx``
  in pure Python, integrated by the simulator with RK4 at ``plant_dt``;
- a *stepping plant* (``do_step`` set): ``do_step(t, dt, steer, drive, state)`` advances
  the plant's own state by ``dt`` (an FMU's ``doStep``) and writes its outputs into ``state``.

``drive`` is the speed target (m/s) for ``drive_input == "speed_target"`` (the
plant has its own speed controller) or our speed loop's acceleration command
(m/s^2) for ``drive_input == "acceleration"``.

A physical limit of the plant (a singularity, a wheel leaving the ground) is
raised as :class:`PlantLimit` and ends the run with status ``plant-limit``;
a non-finite state ends it ``diverged``; neither is a traceback.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Callable

import numpy as np

DRIVE_INPUTS = ("speed_target", "acceleration")


class PlantLimit(Exception):
    """The plant left the range where its equations hold; ``guard`` names which limit."""

    def __init__(self, guard: str, message: str) -> None:
        super().__init__(f"{guard}: {message}")
        self.guard = guard
        self.message = message

    def __reduce__(self):
        return (PlantLimit, (self.guard, self.message))


class ExternalPlant:
    """One run's external plant. Subclasses set ``derivative`` or ``do_step``.

    ``state`` is the plant's state vector (a derivative plant's RK4 state; a
    stepping plant keeps its own and may leave this a copy of its outputs).
    ``outputs(t, steer, drive)`` returns ``(x, y, yaw, vx, vy, yaw_rate, beta, ay, ax)``
    of the current state (SI, ISO 8855). ``check(t, x)`` may raise :class:`PlantLimit`
    on a state (called after every plant step).
    """

    drive_input: str = "speed_target"
    derivative: Callable[..., Any] | None = None
    do_step: Callable[..., None] | None = None

    def start(self, x: float, y: float, yaw: float, speed: float) -> np.ndarray:  # pragma: no cover - abstract
        """Set the plant rolling straight at ``speed`` from the pose; return its state vector."""
        raise NotImplementedError

    def outputs(self, t: float, state: np.ndarray, steer: float, drive: float) -> tuple:  # pragma: no cover - abstract
        raise NotImplementedError

    def forward_speed(self, state: np.ndarray) -> float:  # pragma: no cover - abstract
        """Body-frame forward speed of ``state`` (m/s): what our speed loop compares with its target."""
        raise NotImplementedError

    def check(self, t: float, state: np.ndarray) -> None:
        return None

    def close(self) -> None:
        return None


@dataclasses.dataclass(frozen=True)
class ExternalModel:
    """A registered external plant (or one made from a name such as ``fmu:car.fmu``).

    ``pack`` gives the parameter vector the simulator and the faults carry around
    (the plant itself is built from the setup by ``build``); ``param_index`` is
    empty: no fault can change an external plant's parameters during a run.
    """

    name: str
    description: str
    state_names: tuple[str, ...]
    build: Callable[[Any], ExternalPlant]
    pack_fn: Callable[..., np.ndarray] | None = None
    uses_tire: bool = True
    param_index: dict = dataclasses.field(default_factory=dict)
    external: bool = True

    def pack(self, vehicle, tire=None, friction=None, tire_rear=None) -> np.ndarray:
        if self.pack_fn is not None:
            return self.pack_fn(vehicle, tire, friction, tire_rear)
        return np.array([vehicle.mass, vehicle.yaw_inertia, vehicle.friction if friction is None else friction])

    @property
    def n_states(self) -> int:
        return len(self.state_names)

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "states": list(self.state_names), "external": True}


def is_external(model: Any) -> bool:
    return bool(getattr(model, "external", False))
