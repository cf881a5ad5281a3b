"""Small controllers used by the tests to drive plants open-loop."""

from __future__ import annotations

import dataclasses

from pathfollow.controllers.base import Controller
from pathfollow.params.base import Params, param


@dataclasses.dataclass(frozen=True)
class ConstantSteerParams(Params):
    kind = "constant-steer"
    steer: float = param(0.0, "rad", "constant steer command")


class ConstantSteer(Controller):
    name = "constant-steer"
    params_type = ConstantSteerParams

    def compute(self, m):
        return self.params.steer


class SequenceSteer(Controller):
    """Replays a list of commands (one per sample), then holds the last."""

    name = "sequence"
    params_type = ConstantSteerParams

    def __init__(self, commands):
        super().__init__()
        self.commands = list(commands)

    def reset(self, context):
        super().reset(context)
        self._k = 0

    def compute(self, m):
        k = min(self._k, len(self.commands) - 1)
        self._k += 1
        return self.commands[k]


def assert_sta_rate_steps_as_its_python_law(ctl, speed: float, seed: int, samples: int = 200) -> None:
    """``ctl`` (a reset sta-rate) over random readings at ``speed``: each compiled command equals the Python
    law's ``sample_step`` on a copy of the state, and keeps eq. 14 (one rate step of the reading, the angle)."""
    import numpy as np

    from pathfollow.controllers.sta_rate import law as sta_rate
    from pathfollow.testing.measurements import measurement

    dt, rate, angle = ctl.context.control_dt, ctl.context.vehicle.max_steer_rate, ctl.context.vehicle.max_steer_angle
    state = ctl._state.copy()
    rng = np.random.default_rng(seed)
    for i in range(samples):
        m = measurement(t=dt * i, vx=speed, s=40.0 + 0.2 * i, s_front=41.0 + 0.2 * i, speed_ref=speed, steer=float(rng.normal(0.0, 0.05)),
                        lateral_error=float(rng.normal(0.0, 0.1)), ay=float(rng.normal(0.0, 2.0)))
        cmd = ctl.compute(m)
        py = sta_rate.sample_step(ctl._packed, ctl._ff_slope, ctl._ff_slope_ay, state, m.t, m.vx, m.steer, m.ay, m.yaw_rate,
                                  m.lateral_error_rate, m.lateral_error, m.curvature, m.beta, m.s)
        assert py[0] == cmd
        assert abs(cmd - m.steer) <= rate * dt * (1 + 1e-9) and abs(cmd) <= angle
