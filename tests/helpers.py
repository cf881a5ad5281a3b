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
