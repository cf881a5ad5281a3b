"""Build a Python-hosted FMU with pythonfmu, then complete its model description: what both of our FMUs share.

pythonfmu's ``FmuBuilder.build_FMU`` imports the slave script from its folder and instantiates it once
to read the variables; the script, :mod:`pathfollow.fmi.host_check` (as ``pathfollow_host_check.py``,
which the script imports) and the resources are copied into one temporary folder first, and
``sys.path`` and ``sys.modules`` are restored afterwards (the builder inserts the folder and leaves
the modules imported). The archive is then rewritten by :func:`pathfollow.fmi.model_description.finish_fmu`
(units, descriptions, default experiment, initial unknowns) and renamed onto ``out``.
"""

from __future__ import annotations

import shutil
import sys
import tempfile
from pathlib import Path
from typing import Any, Mapping

from pathfollow.fmi.model_description import finish_fmu

HOST_CHECK = "pathfollow_host_check.py"  # host_check.py, bundled into every Python-hosted FMU


def build_python_fmu(script: Path, script_name: str, resources: Mapping[str, bytes], out: Path, units: Mapping[str, str],
                     descriptions: Mapping[str, str], experiment: Mapping[str, float | None], **options: Any) -> Path:
    """Build ``out`` from the slave ``script`` (bundled as ``script_name``) with the files ``resources`` (name -> bytes)."""
    from pythonfmu.builder import FmuBuilder

    out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="pathfollow_fmu_") as tmp:
        folder = Path(tmp)
        shutil.copyfile(script, folder / script_name)
        shutil.copyfile(Path(__file__).with_name("host_check.py"), folder / HOST_CHECK)
        project_files = [folder / HOST_CHECK]
        for name, data in resources.items():
            (folder / name).write_bytes(data)
            project_files.append(folder / name)
        saved_path = list(sys.path)
        try:
            FmuBuilder.build_FMU(folder / script_name, dest=folder / "build.fmu", project_files=project_files, **options)
        finally:
            sys.path[:] = saved_path  # the builder inserts the script's folder
            for module in (Path(script_name).stem, Path(HOST_CHECK).stem):
                sys.modules.pop(module, None)
        finish_fmu(folder / "build.fmu", out, units, descriptions, experiment)
    return out
