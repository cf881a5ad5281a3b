"""The vehicle-model interface shared by every plant.

A model is a pure right-hand side ``derivative(t, x, u, p) -> dx`` compiled with
numba, in the manner of CommonRoad's vehicle models; integration is the
simulator's job. ``p`` is a float64 vector packed from parameter objects by the
model's ``pack`` function, with named index constants in the model's module.

Conventions every model keeps (ISO 8855):
- the first three states are ``x``, ``y`` (m, inertial) and ``yaw`` (rad);
- the inputs are ``u = [steer, speed_target]``: the front road-wheel angle
  actually applied (rad, the simulator's steering actuator has already applied
  the limits of eq. 14) and the speed the longitudinal controller follows (m/s);
- ``outputs(t, x, u, p)`` returns the vector named by ``OUTPUT_NAMES``.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Callable

import numpy as np

STEER = 0
SPEED_TARGET = 1
INPUT_NAMES = ("steer", "speed_target")

# outputs(t, x, u, p) -> array in this order
OUT_VX = 0
OUT_VY = 1
OUT_YAW_RATE = 2
OUT_BETA = 3
OUT_AY = 4
OUT_AX = 5
OUTPUT_NAMES = ("vx", "vy", "yaw_rate", "beta", "ay", "ax")

STATE_X = 0
STATE_Y = 1
STATE_YAW = 2


@dataclasses.dataclass(frozen=True)
class ModelTags:
    """What the shared conformance checks (:mod:`pathfollow.testing`) need to know about a model.

    ``speed_equilibrium_exact``: rolling straight at the target speed gives vx' == 0 exactly
    (False where wheel spin-up and drag make a short longitudinal transient).
    ``kinematic``: no lateral dynamics (a kinematic model): yaw rate and sideslip follow from the
    steer angle, outputs and not states, and no force acts (no external-load slots in ``param_index``).
    ``known_failures``: check name -> reason; such a check must fail (strict).
    """

    speed_equilibrium_exact: bool = True
    kinematic: bool = False
    known_failures: Any = dataclasses.field(default_factory=dict)


@dataclasses.dataclass(frozen=True)
class VehicleModel:
    """A registered vehicle model.

    derivative: numba function (t, x, u, p) -> dx
    outputs: numba function (t, x, u, p) -> array of OUTPUT_NAMES
    pack: (vehicle, tire, friction) -> p, float64 vector
    initial_state: (x, y, yaw, speed, p) -> x0 with the car rolling straight at ``speed``
    """

    name: str
    description: str
    state_names: tuple[str, ...]
    derivative: Callable[..., np.ndarray]
    outputs: Callable[..., np.ndarray]
    pack: Callable[..., np.ndarray]
    initial_state: Callable[..., np.ndarray]
    uses_tire: bool = False
    # optional: the same right-hand side written into a preallocated buffer,
    # derivative_into(t, x, u, p, dx); the integrator uses it to avoid allocations
    derivative_into: Callable[..., None] | None = None
    input_names: tuple[str, ...] = INPUT_NAMES
    # named slots of the parameter vector that faults and sweeps may change during a run,
    # e.g. "external_lateral_force" (N, at the CG), "external_yaw_moment" (N m),
    # "friction_scale_left"/"friction_scale_right" (multipliers of mu per side)
    param_index: dict = dataclasses.field(default_factory=dict)
    tags: ModelTags = ModelTags()

    @property
    def n_states(self) -> int:
        return len(self.state_names)

    def state_index(self, name: str) -> int:
        return self.state_names.index(name)

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "states": list(self.state_names), "inputs": list(self.input_names)}
