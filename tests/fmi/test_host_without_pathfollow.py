"""A Python-hosted FMU loaded by a Python that cannot import pathfollow (issue 26): instantiation fails with
"pathfollow is not importable in the host Python (...): pip install pathfollow ...", on stderr always and on
the FMI logger (fatal) under debug logging, not with a bare "Failed to instantiate model".

The host is fmpy in a fresh interpreter whose imports of pathfollow are refused (a meta-path finder: the
package stays installed, as in a real environment where it is missing from the host's interpreter)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

pytest.importorskip("fmpy")

from pathfollow.cli import main  # noqa: E402

HOST = r'''
import importlib.abc, json, sys
class NoPathfollow(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name == "pathfollow" or name.startswith("pathfollow."):
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)
sys.meta_path.insert(0, NoPathfollow())
from fmpy import simulate_fmu
logged = []
def logger(env, instance, status, category, message):
    logged.append([status, message.decode()])
try:
    simulate_fmu(sys.argv[1], stop_time=0.01, debug_logging=sys.argv[2] == "debug", logger=logger)
    error = None
except Exception as exc:
    error = str(exc)
print(json.dumps({"error": error, "logged": logged}))
'''


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    root = tmp_path_factory.mktemp("host")
    assert main(["fmu", "export", "--controller", "stanley", "--runtime", "python", "--out", str(root / "stanley.fmu")]) == 0
    assert main(["plant-fmu", "--runtime", "python", "--out", str(root / "plant.fmu")]) == 0  # the pythonfmu one (the default is standalone C)
    return root


def _host(fmu, mode):
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    done = subprocess.run([sys.executable, "-c", HOST, str(fmu), mode], capture_output=True, text=True, env=env, timeout=120)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1]), done.stderr


@pytest.mark.parametrize("name", ["stanley.fmu", "plant.fmu"])
def test_a_host_without_pathfollow_is_told_so(fmus, name):
    result, stderr = _host(fmus / name, "quiet")
    assert result["error"] == "Failed to instantiate model"  # fmpy's own words for a failed fmi2Instantiate
    assert "[FATAL] pathfollow is not importable in the host Python (" in stderr
    assert f"{sys.executable}" in stderr and "No module named 'pathfollow" in stderr and "pip install pathfollow" in stderr
    assert result["logged"] == []  # pythonfmu 0.7 logs nothing unless debug logging is on

    result, _ = _host(fmus / name, "debug")
    fatal = [message for status, message in result["logged"] if status == 4]  # fmi2Fatal
    assert any("pathfollow is not importable in the host Python (" in m and "pip install pathfollow" in m for m in fatal), result["logged"]
