"""Fixtures shared by the standalone C FMU tests."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest


@pytest.fixture(scope="session")
def master(tmp_path_factory):
    """tests/fmi/c_master.c compiled: a C co-simulation master for the controller and plant FMUs."""
    from pathfollow.fmi.c_fmu import TEMPLATES

    exe = tmp_path_factory.mktemp("master") / "c_master"
    cc = shutil.which("gcc") or shutil.which("cc")
    subprocess.run([cc, "-std=c99", "-O2", "-ffp-contract=off", f"-I{TEMPLATES}", "-o", str(exe), str(Path(__file__).parent / "c_master.c"), "-ldl", "-lm"],
                   check=True)
    return exe
