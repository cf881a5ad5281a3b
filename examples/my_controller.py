"""Your own controller: a Controller subclass with typed parameters, registered by name.

After ``register_controller`` it runs everywhere a built-in one does: ``pf.run``,
``pf.compare``, ``pf.sweep``, and on the command line with ``--plugin``:

    pathfollow --plugin examples/my_controller.py controllers
    pathfollow --plugin examples/my_controller.py run --scenario iso3888-1 --controller feedforward-pd --out out/mine
"""

from __future__ import annotations

import dataclasses
import math

import pathfollow as pf


@dataclasses.dataclass(frozen=True)
class FeedForwardPDParams(pf.Params):
    kind = "feedforward-pd"
    k_lateral: float = pf.param(0.15, "rad/m", "steer per metre of lateral error at the front axle")
    k_heading: float = pf.param(0.8, "-", "steer per radian of heading error at the front axle")


@pf.register_controller
class FeedForwardPD(pf.Controller):
    """Kinematic feed-forward atan(L kappa) plus front-axle error feedback."""

    name = "feedforward-pd"
    description = "kinematic feed-forward plus front-axle lateral and heading feedback (examples/my_controller.py)"
    params_type = FeedForwardPDParams

    def compute(self, m: pf.Measurement) -> float:
        car = self.context.vehicle
        wheelbase = car.cg_to_front_axle + car.cg_to_rear_axle
        delta = math.atan(wheelbase * m.curvature) - self.params.k_lateral * m.lateral_error_front - self.params.k_heading * m.heading_error_front
        return pf.clip_steer(delta, car.max_steer_angle)[0]
