"""Wall time of every command in the README, run as a user runs them (a new process each).

Parses the README's bash blocks (as tests/ux/test_readme_commands.py does), runs every
``pathfollow`` and ``python examples/`` command in a temporary folder beside a link to
``examples/``, and prints its wall time, exit status and the status line it ends with.
The quick start's ``pathfollow reproduce`` runs as ``--quick`` with ``--with-reproduce``;
``python -m pytest`` and the benchmark scripts are not run. ``--src DIR`` times another
source tree (e.g. an older checkout) with the same commands.

Run: python benchmarks/bench_readme.py [--with-reproduce] [--src DIR]
"""

from __future__ import annotations

import argparse
import os
import re
import shlex
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def commands(readme: Path) -> list[str]:
    out = []
    for block in re.findall(r"```bash\n(.*?)```", readme.read_text(), re.S):
        for line in block.splitlines():
            command = line.split("#", 1)[0].strip()
            if command and not line.strip().startswith("#"):
                out.append(command)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--with-reproduce", action="store_true", help="run the quick start's reproduce as --quick")
    ap.add_argument("--src", default=str(ROOT / "src"), help="source tree to time (default this checkout's src/)")
    ap.add_argument("--readme", default=str(ROOT / "README.md"))
    args = ap.parse_args()
    env = {**os.environ, "PYTHONPATH": args.src}
    total = 0.0
    with tempfile.TemporaryDirectory(prefix="bench-readme-") as tmp:
        (Path(tmp) / "examples").symlink_to(ROOT / "examples")
        (Path(tmp) / "docs").symlink_to(ROOT / "docs")  # `pathfollow docs --check` reads the committed documents
        for line in commands(Path(args.readme)):
            for part in line.split("&&"):
                argv = shlex.split(part)
                if argv[0] == "pip" or argv[:3] == ["python", "-m", "pytest"] or (argv[0] == "python" and argv[1].startswith("benchmarks/")):
                    continue
                if argv[:2] == ["pathfollow", "reproduce"]:
                    if not args.with_reproduce:
                        print(f"{'':>8}  skipped   {part.strip()} (--with-reproduce runs it as --quick)")
                        continue
                    argv = [*argv, "--quick", "--out", str(Path(tmp) / "results" / "reproduce")]
                run = [sys.executable, "-m", "pathfollow.cli", *argv[1:]] if argv[0] == "pathfollow" else [sys.executable, *argv[1:]]
                t0 = time.perf_counter()
                proc = subprocess.run(run, cwd=tmp, env=env, capture_output=True, text=True)
                wall = time.perf_counter() - t0
                total += wall
                counts = {s: len(re.findall(rf"\b{s}\b", proc.stdout)) for s in ("completed", "off-path", "spun", "diverged", "timeout")}
                status = ", ".join(f"{n} {s}" for s, n in counts.items() if n)
                print(f"{wall:7.1f} s  rc={proc.returncode}  {status:<24} {part.strip()}", flush=True)
    print(f"{total:7.1f} s  in all")


if __name__ == "__main__":
    main()
