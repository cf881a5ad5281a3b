"""pythonfmu slave: our ``dual-track`` plant as an FMI 2.0 co-simulation FMU.

Built by :func:`pathfollow.fmi.plant_fmu.build_dual_track_fmu` (this file is
the FMU's script; the packed parameter vector travels as the resource
``dual_track_plant.json``). The FMU runs the package's compiled right-hand
side, so it needs ``pathfollow`` importable by the Python that loads it (without it,
instantiation fails with "pathfollow is not importable in the host Python (...)", see
:mod:`pathfollow.fmi.host_check`).

Inputs ``steer`` (applied road-wheel angle, rad) and ``speed_target`` (m/s),
held over a communication step; parameters ``x0, y0, yaw0, speed0`` (the start,
rolling straight) and ``internal_step`` (s); outputs the pose and
``vx, vy, yaw_rate, beta, ay, ax`` (SI, ISO 8855). ``doStep(h)`` takes
``round(h/internal_step)`` classical RK4 steps of the same compiled step the
simulator uses, so with ``internal_step`` = the communication step = our
``plant_dt`` the FMU reproduces the native plant step for step. The outputs are
initial "calculated": after initialisation they are the start (``x0, y0, yaw0``, ``vx =
speed0``, ``vy = yaw_rate = beta = 0``) and its accelerations at the inputs set.
"""

import json
import math
import os

from pathfollow_host_check import guard_wrapper_exit, require
from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Real

OUTPUTS = ("x", "y", "yaw", "vx", "vy", "yaw_rate", "beta", "ay", "ax")
PARAMETERS = {"x0": 0.0, "y0": 0.0, "yaw0": 0.0, "speed0": 20.0, "internal_step": 0.001}


class DualTrackPlant(Fmi2Slave):
    author = "pathfollow"
    description = "pathfollow dual-track plant (four-wheel planar, combined-slip Magic Formula, PI speed loop)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        guard_wrapper_exit(self.resources)  # pythonfmu 0.7 frees its interpreter guard twice at exit (host_check.py)
        require(["numpy", "pathfollow.models.dual_track", "pathfollow.sim.integrators"], "this plant FMU")
        import numpy as np

        with open(os.path.join(self.resources, "dual_track_plant.json")) as fh:
            data = json.load(fh)
        self.p = np.array(data["p"], dtype=float)
        for name, value in PARAMETERS.items():
            setattr(self, name, float(data.get(name, value)))
            self.register_variable(Real(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable))
        self.steer = 0.0
        self.speed_target = float(data.get("speed0", 20.0))
        self.register_variable(Real("steer", causality=Fmi2Causality.input))
        self.register_variable(Real("speed_target", causality=Fmi2Causality.input))
        for name in OUTPUTS:
            setattr(self, name, 0.0)
            # initial "calculated" (set at exit_initialization_mode from the start parameters and inputs):
            # build_dual_track_fmu lists them under InitialUnknowns, which pythonfmu does not write
            self.register_variable(Real(name, causality=Fmi2Causality.output, initial=Fmi2Initial.calculated))
        self.state = None

    def exit_initialization_mode(self):
        import numpy as np

        from pathfollow.models import dual_track
        from pathfollow.sim import integrators

        self._model = dual_track
        # the simulator's RK4 step under a label of its own: compiled (and disk-cached) on its own,
        # it must not become the cached callee that the native kernel links instead of inlining
        self._step = integrators.make_rk4_into(dual_track.derivative_into, label="fmu_plant_dual_track")
        self.state = dual_track.initial_state(self.x0, self.y0, self.yaw0, self.speed0, self.p).astype(float)
        n = self.state.shape[0]
        self._buffers = tuple(np.empty(n) for _ in range(5))
        self._u = np.empty(2)
        self._publish(0.0)

    def _publish(self, t):
        self._u[0] = self.steer
        self._u[1] = self.speed_target
        out = self._model.outputs(t, self.state, self._u, self.p)
        self.x, self.y, self.yaw = float(self.state[0]), float(self.state[1]), float(self.state[2])
        self.vx, self.vy, self.yaw_rate, self.beta, self.ay, self.ax = (float(v) for v in out)

    def do_step(self, current_time, step_size):
        n = max(1, int(round(step_size / self.internal_step)))
        dt = step_size / n
        self._u[0] = self.steer
        self._u[1] = self.speed_target
        t = current_time
        for _ in range(n):
            self._step(t, self.state, self._u, self.p, dt, *self._buffers)
            t += dt
        self._publish(t)
        return all(math.isfinite(float(v)) for v in self.state)
