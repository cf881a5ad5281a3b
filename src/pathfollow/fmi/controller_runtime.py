"""What an exported controller FMU runs inside the host's Python: one controller, reset on its context.

The FMU (built by :mod:`pathfollow.fmi.controller_fmu`) carries ``pathfollow_fmu.json``
(controller name, default gains, nominal vehicle, control period) and ``path.npz`` (the
reference path's samples, which path-aware controllers such as pure pursuit, the MPCs and
sta-rate's feed-forward read in ``reset``). This module is the host side: it imports the
installed pathfollow, so the FMU needs ``pathfollow`` importable in the Python that runs it.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

from pathfollow.controllers.base import ControlContext, Controller, Measurement
from pathfollow.controllers.registry import controller_class, make_controller
from pathfollow.params.vehicle import C_CLASS
from pathfollow.paths.reference_path import ReferencePath

SPEC_FILE = "pathfollow_fmu.json"
PATH_FILE = "path.npz"
INPUTS = Measurement._fields[1:]  # t is the FMU's communication point


def save_path(path: ReferencePath, filename: Path | BinaryIO) -> None:
    arrays: dict[str, Any] = {"x": path.x, "y": path.y, "heading": path.heading, "curvature": path.curvature, "speed": path.speed,
                              "ds": path.ds, "closed": path.closed, "name": path.name}
    if path.obstacles is not None:
        arrays["obstacles"] = path.obstacles
    np.savez(filename, **arrays)


def load_path(filename: Path) -> ReferencePath:
    with np.load(filename) as d:
        return ReferencePath(d["x"].copy(), d["y"].copy(), d["heading"].copy(), d["curvature"].copy(), d["speed"].copy(),
                             float(d["ds"]), bool(d["closed"]), str(d["name"]),
                             obstacles=d["obstacles"].copy() if "obstacles" in d.files else None)


class ControllerRuntime:
    """The controller of an FMU: built from its spec and rebuilt (and reset) when a gain changes."""

    def __init__(self, resources: str | Path) -> None:
        resources = Path(resources)
        self.spec: dict[str, Any] = json.loads((resources / SPEC_FILE).read_text())
        self.path = load_path(resources / PATH_FILE)
        self.context = ControlContext(path=self.path, vehicle=C_CLASS.replace(**self.spec["nominal_vehicle"]), control_dt=float(self.spec["control_dt"]))
        self.cls = controller_class(self.spec["controller"])
        self.gains: dict[str, Any] = dict(self.spec["gains"])
        self.controller: Controller | None = None

    @property
    def diagnostic_names(self) -> tuple[str, ...]:
        return tuple(self.cls.diagnostic_names)

    def reset(self) -> None:
        controller = make_controller(self.spec["controller"], self.gains)
        controller.reset(self.context)
        self.controller = controller

    def compute(self, t: float, inputs: dict[str, float]) -> tuple[float, tuple[float, ...]]:
        controller = self.controller
        if controller is None:
            self.reset()
            controller = self.controller
        assert controller is not None
        m = Measurement(t, *(float(inputs[name]) for name in INPUTS))
        cmd = float(controller.compute(m))
        return cmd, tuple(float(v) for v in controller.diagnostics())
