"""Issue 26: one run in a few of a Python-hosted FMU ended in a heap-corruption abort (rc 134) at exit, after correct results.

Cause (valgrind, fmpy's simulate_fmu on the pythonfmu plant FMU): pythonfmu 0.7's linux64 wrapper, still
mapped at exit although fmpy unloaded it, releases its global ``std::shared_ptr<PyState>`` twice: the C++
static destructor in ``__run_exit_handlers``, then ``finalizePythonInterpreter`` from ``_dl_fini``, which reads
the freed 128-byte block; glibc aborts on a later ``free`` ("corrupted double-linked list", in scipy's
libgfortran's fini) in about half the runs here. Measured before the guard: 4/20 and 7/20 runs of a
pure-pursuit FMU, 10/20 and 16/20 of the plant FMU; with fmpy's library unload disabled, 0/20.
``pathfollow_host_check.guard_wrapper_exit`` (bundled into both FMUs) resets the pointer from a Python
atexit handler, before the C exit handlers. The abort rate depends on load and heap layout (in a later,
quieter spell the unguarded FMU ran 0/14 aborts, and gdb or glibc's malloc debugging hide it): the
deterministic evidence is valgrind's (the invalid read in ``finalizePythonInterpreter`` is reported for the
unguarded FMU and not for the guarded one); the 20 runs below are the regression check the issue asks for.
"""

from __future__ import annotations

import ctypes
import os
import subprocess
import sys
from pathlib import Path

import pytest

fmpy = pytest.importorskip("fmpy")
pytest.importorskip("pythonfmu")
from fmpy import extract, read_model_description  # noqa: E402

from pathfollow.cli import main  # noqa: E402

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the linux64 wrapper's exit order")
RUN = """
import sys
from fmpy import simulate_fmu
r = simulate_fmu(sys.argv[1], stop_time=0.5)
assert len(r) > 10
"""


@pytest.fixture(scope="module")
def plant(tmp_path_factory):
    out = tmp_path_factory.mktemp("pyplant") / "plant_py.fmu"
    assert main(["plant-fmu", "--runtime", "python", "--out", str(out)]) == 0
    return out


def _host_check(folder: Path):
    sys.path.insert(0, str(folder / "resources"))
    try:
        import pathfollow_host_check
    finally:
        sys.path.pop(0)
    return pathfollow_host_check


def test_the_guard_finds_the_loaded_wrapper_and_nothing_else(plant, tmp_path):
    folder = Path(extract(str(plant), str(tmp_path / "unpacked")))
    md = read_model_description(str(plant))
    check = _host_check(folder)
    assert check.guard_wrapper_exit(str(folder / "resources")) == 0  # not loaded: nothing to guard (and nothing loaded by it)
    ctypes.CDLL(str(folder / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"))  # as a master loads it
    assert check.guard_wrapper_exit(str(folder / "resources")) == 1


def test_twenty_fresh_processes_of_the_python_hosted_plant_fmu_exit_0(plant):
    """Before the guard about half of these runs here ended with rc 134 after correct results."""
    codes: list[int] = []
    for _ in range(10):  # two at a time (two cores): each is a fresh interpreter that loads and unloads the FMU
        procs = [subprocess.Popen([sys.executable, "-c", RUN, str(plant)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=dict(os.environ))
                 for _ in range(2)]
        codes += [p.wait(timeout=300) for p in procs]
    assert codes == [0] * 20
