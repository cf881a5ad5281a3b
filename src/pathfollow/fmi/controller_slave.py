"""pythonfmu slave of a pathfollow controller (copied into the FMU; needs pathfollow in the host Python:
without it, instantiation fails with "pathfollow is not importable in the host Python (...)", see
:mod:`pathfollow.fmi.host_check`).

Inputs: the measurement signals (pathfollow's Measurement fields but ``t``, which is the
communication point). Output: ``steer_cmd`` (rad) and the controller's diagnostics.
Parameters: the controller's gains, tunable: a change takes effect at the next step, the
controller being rebuilt with the new gains and reset (its internal state restarts).
``doStep(t, h)`` computes the command from the inputs set at ``t``; a master that steps this
FMU before the plant reproduces pathfollow's sample-and-hold exactly. The outputs are 0 (their
declared start, initial "exact") until the first ``doStep``.
"""

import json
import os

from pathfollow_host_check import guard_wrapper_exit, require
from pythonfmu import Boolean, Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.default_experiment import DefaultExperiment


class PathfollowController(Fmi2Slave):
    author = "pathfollow"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        guard_wrapper_exit(self.resources)  # pythonfmu 0.7 frees its interpreter guard twice at exit (host_check.py)
        require(["pathfollow.fmi.controller_runtime"], "this controller FMU")
        from pathfollow.fmi.controller_runtime import INPUTS, SPEC_FILE, ControllerRuntime

        with open(os.path.join(self.resources, SPEC_FILE)) as f:
            spec = json.load(f)
        self.modelName = spec["model_name"]
        self.description = spec["description"]
        self.default_experiment = DefaultExperiment(start_time=0.0, step_size=spec["control_dt"])
        self._runtime = ControllerRuntime(self.resources)
        self._inputs = {name: 0.0 for name in INPUTS}
        self._outputs = {name: 0.0 for name in ("steer_cmd",) + self._runtime.diagnostic_names}
        self._dirty = True
        for name in INPUTS:
            doc = spec["input_docs"][name]
            self.register_variable(Real(name, causality=Fmi2Causality.input, variability=Fmi2Variability.continuous, description=doc,
                                        getter=lambda n=name: self._inputs[n], setter=lambda v, n=name: self._set_input(n, v)))
        for name in self._outputs:
            self.register_variable(Real(name, causality=Fmi2Causality.output, variability=Fmi2Variability.discrete, initial=Fmi2Initial.exact,
                                        description=spec["output_docs"].get(name, "controller diagnostic"), getter=lambda n=name: self._outputs[n]))
        for entry in spec["parameters"]:
            kind = {"real": Real, "integer": Integer, "boolean": Boolean}[entry["type"]]
            self.register_variable(kind(entry["name"], causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable,
                                        description=entry["doc"], getter=lambda n=entry["name"]: self._runtime.gains[n],
                                        setter=lambda v, n=entry["name"], k=entry["type"]: self._set_gain(n, k, v)))

    def _set_input(self, name, value):
        self._inputs[name] = float(value)

    def _set_gain(self, name, kind, value):
        value = {"real": float, "integer": int, "boolean": bool}[kind](value)
        if value != self._runtime.gains[name]:
            self._runtime.gains[name] = value
            self._dirty = True

    def exit_initialization_mode(self):
        self._runtime.reset()
        self._dirty = False

    def do_step(self, current_time, step_size):
        if self._dirty:
            self._runtime.reset()
            self._dirty = False
        cmd, diagnostics = self._runtime.compute(current_time, self._inputs)
        self._outputs["steer_cmd"] = cmd
        for name, value in zip(self._runtime.diagnostic_names, diagnostics):
            self._outputs[name] = value
        return True
