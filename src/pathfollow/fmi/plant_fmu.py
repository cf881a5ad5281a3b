"""Our ``dual-track`` plant as an FMI 2.0 co-simulation FMU (pythonfmu), for ``--plant fmu:FILE.fmu``.

The FMU's script is :mod:`pathfollow.fmi.plant_slave`; the packed parameter
vector travels in it as the resource ``dual_track_plant.json``. See docs/fmu-plant.md.
"""

from __future__ import annotations

import json
import math
import os
import shutil
from pathlib import Path

from pathfollow.errors import ValidationError
from pathfollow.params.limits import PLANT_DT_RANGE, PLANT_DT_REASON


def build_dual_track_fmu(out: str | os.PathLike, vehicle=None, tire=None, *, internal_step: float = 0.001) -> Path:
    """Build a co-simulation FMU of our ``dual-track`` plant (pythonfmu) at ``out``; returns its path.

    The car is ``vehicle`` (default the c-class preset) on ``tire`` (default tyre A),
    packed into the FMU; ``internal_step`` is its RK4 step (set it to the run's
    ``plant_dt`` to reproduce the native plant).
    """
    import tempfile

    from pythonfmu.builder import FmuBuilder

    from pathfollow.models import dual_track
    from pathfollow.params.tyres import TIRE_A
    from pathfollow.params.vehicle import C_CLASS

    if not (isinstance(internal_step, (int, float)) and math.isfinite(internal_step) and internal_step > 0):
        raise ValidationError("internal_step", internal_step, "must be a positive number of seconds")
    low, high = PLANT_DT_RANGE  # the native plant step's range: 1e-9 s was accepted and the FMU never got through a step
    if not low <= internal_step <= high:
        raise ValidationError("internal_step", internal_step, f"must lie in [{low:g}, {high:g}] s: {PLANT_DT_REASON}")
    out = Path(out)
    if out.suffix != ".fmu":
        raise ValidationError("out", str(out), "must end in .fmu")
    p = dual_track.pack(vehicle or C_CLASS, tire or TIRE_A)
    script = Path(__file__).with_name("plant_slave.py")
    with tempfile.TemporaryDirectory(prefix="pathfollow_fmu_") as tmp:
        resource = Path(tmp) / "dual_track_plant.json"
        resource.write_text(json.dumps({"p": p.tolist(), "internal_step": float(internal_step)}))
        built = Path(tmp) / "build"
        built.mkdir()
        fmu = FmuBuilder.build_FMU(script, dest=built, project_files=[resource], needsExecutionTool="false", canGetAndSetFMUstate="false")
        out.parent.mkdir(parents=True, exist_ok=True)
        part = out.with_name(f".{out.name}.{os.getpid()}.part")
        try:  # copied beside the target, then renamed: a full disk or an interrupt never leaves a truncated FMU at ``out``
            shutil.copyfile(fmu, part)
            os.replace(part, out)
        except BaseException:
            part.unlink(missing_ok=True)
            raise
    return out
