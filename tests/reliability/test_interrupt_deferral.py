"""An interrupt is not raised inside an import or inside LLVM's bindings (pathfollow.interrupts).

CI saw a sweep interrupted 1.1 s in exit -11 (a segfault) before any message: its parent was loading the
compiled kernels, and a KeyboardInterrupt raised in llvmlite's object-cache callback can leave a buffer's
pointer set and its length not. Repeated interrupts during that load here gave exit 1 instead of 130 (an
interrupted C-extension import comes out as its ImportError: ``numba._devicearray failed to import``,
numpy's ``PyCapsule_Import could not import module "datetime"``) and a half-made ``numba`` module.
Each check below runs in a fresh interpreter with the CLI's handlers (install_sigterm), as the console
script has them; the signal is raised from inside the code whose frame is judged.
"""

from __future__ import annotations

import os
import random
import subprocess
import sys
import time
from pathlib import Path

import pytest

PRELUDE = """
import signal, sys, time
signal.signal(signal.SIGINT, signal.default_int_handler)
from pathfollow import interrupts
interrupts.install_sigterm()
"""


def _python(code: str, tmp_path: Path, timeout: float = 60.0) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path), os.environ.get("PYTHONPATH", "")])}
    return subprocess.run([sys.executable, "-c", PRELUDE + code], capture_output=True, text=True, timeout=timeout, env=env, cwd=tmp_path)


def test_frames_of_an_import_of_llvmlites_bindings_and_of_numbas_code_generator_are_unsafe():
    import llvmlite.binding
    import numba.core.codegen

    from pathfollow import interrupts

    def frame_in(filename: str, inner=None):
        """A frame of code from ``filename``, or the frame of ``inner`` called from there."""
        scope: dict = {}
        exec(compile("import sys\ndef f(inner):\n    return inner() if inner else sys._getframe()\n", filename, "exec"), scope)
        return scope["f"](inner)

    assert interrupts.unsafe_to_raise(frame_in(llvmlite.binding.executionengine.__file__))
    assert interrupts.unsafe_to_raise(frame_in(numba.core.codegen.__file__))
    assert interrupts.unsafe_to_raise(frame_in("<frozen importlib._bootstrap>"))
    assert not interrupts.unsafe_to_raise(frame_in(__file__))
    import llvmlite.ir  # the IR builder is plain Python: raising there is safe

    assert not interrupts.unsafe_to_raise(frame_in(llvmlite.ir.builder.__file__))
    # a caller's frame counts: the handler runs in the innermost frame, e.g. a module body under the importer
    assert interrupts.unsafe_to_raise(frame_in(llvmlite.binding.executionengine.__file__, inner=lambda: sys._getframe()))


def test_ctrl_c_inside_an_import_is_raised_when_the_module_is_whole(tmp_path):
    (tmp_path / "slow_module.py").write_text(
        "import signal, time\nsignal.raise_signal(signal.SIGINT)\nt = time.monotonic()\n"
        "while time.monotonic() < t + 0.1:\n    pass\nWHOLE = True\n")
    done = _python("""
t0 = time.monotonic()
try:
    import slow_module
    time.sleep(5)
    print("not interrupted")
except KeyboardInterrupt:
    print("interrupted", getattr(sys.modules.get("slow_module"), "WHOLE", False), round(time.monotonic() - t0, 3))
""", tmp_path)
    words = done.stdout.split()
    assert done.returncode == 0 and words[:2] == ["interrupted", "True"], done.stdout + done.stderr
    assert float(words[2]) < 1.0, words  # raised within a redelivery or two of the import's end


def test_ctrl_c_in_llvmlites_bindings_waits_for_them_and_check_raises_it_once(tmp_path):
    """The deferred interrupt is raised by the next redelivery outside, or by check() first; never twice."""
    import llvmlite.binding

    binding_file = llvmlite.binding.executionengine.__file__
    done = _python(f"""
scope = {{}}
exec(compile("import signal, time\\ndef callback():\\n    signal.raise_signal(signal.SIGINT)\\n    t = time.monotonic()\\n"
             "    while time.monotonic() < t + 0.1:\\n        pass\\n    return 'finished'\\n", {binding_file!r}, "exec"), scope)
print(scope["callback"](), interrupts.PENDING == [KeyboardInterrupt], flush=True)
try:
    time.sleep(5)
    print("not raised")
except KeyboardInterrupt:
    print("raised outside")
print(scope["callback"](), flush=True)  # deferred again, and check() raises it before its redelivery
try:
    interrupts.check()
except KeyboardInterrupt:
    print("raised by check")
time.sleep(0.2)  # its redelivery arrives now and is dropped
print("once")
""", tmp_path)
    assert done.returncode == 0, done.stdout + done.stderr
    assert done.stdout.split("\n")[:5] == ["finished True", "raised outside", "finished", "raised by check", "once"], done.stdout + done.stderr


def test_sigterm_deferred_in_an_import_is_still_terminated(tmp_path):
    (tmp_path / "term_module.py").write_text("import signal\nsignal.raise_signal(signal.SIGTERM)\nWHOLE = True\n")
    done = _python("""
try:
    import term_module
    time.sleep(5)
except KeyboardInterrupt as exc:
    print(type(exc).__name__, interrupts.exit_code(exc))
""", tmp_path)
    assert done.stdout.split() == ["Terminated", "143"], done.stdout + done.stderr


@pytest.mark.slow
def test_ctrl_c_while_a_process_loads_the_compiled_kernels_is_exit_130(tmp_path):
    """The parent of a sweep loads the plant kernels, the compiled loop and the metrics' code before it
    forks (executor_base.precompile): one SIGINT at a random moment of that load, 12 times. Measured over
    300 such runs each: before the deferral 2 ended in exit 1 (an ImportError out of an interrupted import)
    and 3 more had their interrupt land in llvmlite's object-cache callback (``Exception ignored``); after it,
    none of either."""
    script = """
import os, threading, random
from pathfollow.cli import main as _cli  # the console script's imports
from pathfollow.experiments import executor_base
from pathfollow.experiments.case import Case
delay = float(sys.argv[1])
threading.Timer(delay, lambda: os.kill(os.getpid(), signal.SIGINT)).start()
try:
    executor_base.precompile([Case(scenario="dlc-120", controller="sta-rate")], lanes=8)
    interrupts.check()
    time.sleep(3)
    print("not interrupted")
except KeyboardInterrupt:
    print("interrupted")
    sys.exit(130)
"""
    rng = random.Random(2026)
    for _ in range(12):
        delay = rng.uniform(0.0, 0.8)
        t0 = time.monotonic()
        proc = subprocess.run([sys.executable, "-c", PRELUDE + script, str(delay)], capture_output=True, text=True, timeout=120)
        assert proc.returncode == 130 and proc.stdout.strip() == "interrupted", (delay, proc.returncode, proc.stdout, proc.stderr[-3000:])
        assert time.monotonic() - t0 < 30
