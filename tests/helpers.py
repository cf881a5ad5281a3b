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


FMPY_CYCLES = """
import sys
sys.modules["pathfollow"] = None  # a host with fmpy only: importing pathfollow fails
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
md = read_model_description(sys.argv[1])
folder = extract(sys.argv[1])
vr = {v.name: v.valueReference for v in md.modelVariables}
ramp, rising = (sys.argv[2:4] + [None, None])[:2]
for i in range(20):
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=folder, modelIdentifier=md.coSimulation.modelIdentifier, instanceName=f"c{i}")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    for k in range(10):
        if ramp:
            fmu.setReal([vr[ramp]], [0.01 * k])
        fmu.doStep(currentCommunicationPoint=0.01 * k, communicationStepSize=0.01)
    if rising:
        assert fmu.getReal([vr[rising]])[0] > 0.0
    fmu.terminate()
    fmu.freeInstance()
    fmu.freeLibrary()
print("20 cycles ok")
"""


def fmpy_load_unload_cycles(fmu, ramp: str | None = None, rising: str | None = None) -> None:
    """20 loads, steps and unloads of ``fmu`` in one fresh Python where pathfollow is not importable (fmpy only):
    exit 0. ``ramp``: an input set to 0.01*k at step k; ``rising``: an output that must end above 0."""
    import os
    import subprocess
    import sys

    args = [a for a in (ramp, rising) if a is not None]
    done = subprocess.run([sys.executable, "-c", FMPY_CYCLES, str(fmu), *args], capture_output=True, text=True, timeout=120,
                          env={k: v for k, v in os.environ.items() if k != "PYTHONPATH"})
    assert done.returncode == 0, done.stderr
    assert "20 cycles ok" in done.stdout


def open_fmu_slave(fmu_file, instance_name: str, start=None):
    """(model description, value references by name, FMU2Slave) of ``fmu_file`` instantiated through fmpy and out of
    initialisation, the variables in ``start`` set first."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(fmu_file))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(fmu_file)), modelIdentifier=md.coSimulation.modelIdentifier, instanceName=instance_name)
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    for name, value in (start or {}).items():
        fmu.setReal([vr[name]], [value])
    fmu.exitInitializationMode()
    return md, vr, fmu
