"""Command-line interface: argument parsing only; the work lives in the layers below.

One module per group of commands (``cli/<group>.py``); the case options of run, compare, robustness
and sweep are generated from the case fields' declaration in :mod:`pathfollow.cli.case`.

Exit status: 0 whenever a command produced its result (whatever a run's status),
2 for bad input (one line naming the field, the value and what is allowed),
1 for a result that could not be written (disk full), a plugin controller's failure, or an internal
error; 130 after Ctrl-C, 143 after SIGTERM (:mod:`pathfollow.interrupts`).

Public: :func:`main` (the ``pathfollow`` command, also ``python -m pathfollow.cli``) and
:func:`build_parser`; the modules are the commands' argument parsing, not an API.
"""

from __future__ import annotations

import argparse
import errno
import os
import sys
from pathlib import Path
from typing import NoReturn, Sequence

from pathfollow import __version__, interrupts
from pathfollow.cli import docs, plots
from pathfollow.cli.args import print_table
from pathfollow.cli.case import add_case_options, case_from_args
from pathfollow.errors import ControllerError, OutputError, ValidationError


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # one line, exit 2
        self.exit(2, "pathfollow: error: " + message.replace("\n", "\\n").replace("\r", "\\r") + "\n")  # one line, whatever was typed


def cmd_run(args: argparse.Namespace) -> int:
    from pathfollow.experiments.case import resolve
    from pathfollow.experiments.run_files import run_to_dir

    case = case_from_args(args)
    resolved = resolve(case)  # every bad name, value, scenario or path file fails before any simulation
    output = run_to_dir(resolved, Path(args.out))  # the trace streams to disk: memory stays flat
    from pathfollow.metrics.registry import view

    from pathfollow.metrics.verdict import label

    m = output.metrics
    columns = ["controller", *view("run")]
    # the verdict as a person reads it: pass, or fail (cones: 3), fail (oscillation), fail (off-path)
    print_table([{**{k: m.get(k) for k in columns}, "controller": case.controller, "verdict": label(m)}], columns)
    if m.get("message"):
        print(m["message"])
    from pathfollow.cli.progress import finished

    finished(f"wrote {Path(args.out) / 'trace.csv'} and {Path(args.out) / 'metrics.json'}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="pathfollow", description="Path-following control toolkit: run, compare and reproduce.")
    parser.add_argument("--version", action="version", version=f"pathfollow {__version__}")
    parser.add_argument("--plugin", action="append", default=[], metavar="FILE.py|MODULE",
                        help="import your own code first (its register_controller calls make its controllers known to every command; repeatable)")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("run", help="simulate one controller on one scenario or path")
    add_case_options(p)
    p.add_argument("--out", required=True, help="output directory (trace.csv, metrics.json)")
    p.set_defaults(func=cmd_run)

    from pathfollow.cli import certify, commonroad, experiments, fmu, listings, plants, sweep, tune

    listings.add_commands(sub)  # controllers, metrics, gains, scenario
    experiments.add_commands(sub)  # compare, robustness, faults, reproduce, stability
    sweep.add_commands(sub)  # sweep, sweep-plot
    fmu.add_commands(sub)
    commonroad.add_commands(sub)  # export
    plants.add_commands(sub)  # plants, plant-fmu
    plots.add_commands(sub)  # plot, animate
    docs.add_commands(sub)  # docs --check / --write
    tune.add_commands(sub)
    certify.add_command(sub)  # certify
    return parser


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """Warnings from the layers below as one line each, without the source location."""
    print(f"pathfollow: warning: {message}", file=sys.stderr if file is None else file, flush=True)


def _check_out(args: argparse.Namespace) -> None:
    """Every command's ``--out``, checked before any work (a file for commands that set ``out_kind="file"``)."""
    from pathfollow.outputs import check_output_dir, check_output_file

    if getattr(args, "out", None) is not None:  # None: an optional --out not given (its default is decided later)
        if getattr(args, "out_kind", "dir") == "file":  # an earlier output of the command's kind is replaced
            check_output_file("--out", args.out, getattr(args, "out_suffixes", None))
        else:
            check_output_dir("--out", args.out)


_OUT_OF_MEMORY = b"pathfollow: internal error: out of memory (MemoryError); give the run more memory or a shorter path\n"


# optional dependencies (pyproject extras): a command that needs one missing says which extra installs it
_OPTIONAL_PACKAGES = {"vehiclemodels": "commonroad", "commonroad": "commonroad", "gymnasium": "gym", "pythonfmu": "fmi", "fmpy": "fmi",
                      "optuna": "tune", "dask": "dask", "distributed": "dask", "imageio": "video", "imageio_ffmpeg": "video", "polars": "polars"}


def _import_failure(exc: ImportError, extra: str) -> str:
    """A missing optional package, or (the package is there: a submodule or name inside it failed, as commonroad-io
    2024 against 2026's API) the import that failed, the installed version and the range the extra wants."""
    from importlib import metadata

    top = (exc.name or "").split(".")[0]
    if type(exc) is ModuleNotFoundError and exc.name == top:
        return f"this needs the optional package {top!r}: pip install 'pathfollow[{extra}]'"
    dist = (metadata.packages_distributions().get(top) or [top])[0]
    try:
        version = metadata.version(dist)
        wanted = [r.split(";")[0] for r in metadata.requires("pathfollow") or () if r.lower().replace("_", "-").startswith(dist.lower().replace("_", "-")) and f'"{extra}"' in r]
    except metadata.PackageNotFoundError:
        version, wanted = "?", []
    need = f" (pathfollow[{extra}] needs {wanted[0]})" if wanted else ""
    return f"import of {exc.name!r} failed ({type(exc).__name__}: {exc}) with the installed {dist} {version}{need}"


def main(argv: Sequence[str] | None = None) -> int:
    import warnings

    from pathfollow.cli.progress import mark_start, show_library_messages

    mark_start()  # the time printed at the end covers the whole command
    parser = build_parser()
    args = parser.parse_args(argv)
    previous, warnings.showwarning = warnings.showwarning, _show_warning
    show_library_messages()
    try:
        _check_out(args)
        if args.plugin:
            from pathfollow.plugins import load_plugin

            for spec in args.plugin:
                load_plugin(spec)
        interrupts.check()  # an interrupt swallowed while the CLI loaded (recorded by pathfollow.interrupts)
        code = int(args.func(args) or 0)
        interrupts.check()  # one swallowed after the command's last check: it stopped at its end, its files written
        sys.stdout.flush()  # here, not at exit: a closed pipe is caught below
        return code
    except BrokenPipeError:
        return _closed_pipe()
    except ValidationError as exc:
        print(f"pathfollow: error: {exc}", file=sys.stderr)
        return 2
    except OutputError as exc:  # disk full, I/O error while writing results: one line
        print(f"pathfollow: error: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:
        if not _write_failure(exc):
            raise
        print(f"pathfollow: error: {_write_failure_message(exc, args)}", file=sys.stderr)
        return 1
    except ControllerError as exc:  # a controller left compute by SystemExit: the run's error, one line
        print(f"pathfollow: error: {exc}", file=sys.stderr)
        return 1
    except MemoryError:  # no traceback: printing one can itself run out of memory
        os.write(2, _OUT_OF_MEMORY)
        return 1
    except KeyboardInterrupt as exc:  # Ctrl-C, or SIGTERM (pathfollow.interrupts.Terminated)
        print(f"pathfollow: {interrupts.word(exc)}", file=sys.stderr)
        return interrupts.exit_code(exc)
    except ImportError as exc:
        extra = _OPTIONAL_PACKAGES.get((exc.name or "").split(".")[0])
        if extra is None:
            raise
        print(f"pathfollow: error: {_import_failure(exc, extra)}", file=sys.stderr)
        return 2
    except Exception as exc:  # internal error: exit 1 with a one-line message and the traceback
        import traceback

        traceback.print_exc()
        print(f"pathfollow: internal error: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 1
    finally:
        warnings.showwarning = previous
        interrupts.forget()  # an interrupt handled here: a later command in this process starts afresh


# a write the system refused: disk full, quota, file size limit, read-only or failing medium
_WRITE_ERRNOS = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EROFS, errno.EIO})
RESUMABLE = ("certify", "stability", "sweep", "tune")  # commands that keep every finished case and resume


def _write_failure(exc: OSError) -> bool:
    """A write failure of any writer (our atomic files, pyarrow, matplotlib, zipfile); pyarrow's may carry no errno."""
    return exc.errno in _WRITE_ERRNOS or (exc.errno is None and "No space left on device" in str(exc))


def _write_failure_message(exc: OSError, args: argparse.Namespace) -> str:
    where = exc.filename or getattr(args, "out", None) or "the output"
    reason = exc.strerror or ("No space left on device" if "No space left on device" in str(exc) else str(exc))
    message = f"cannot write {where}: {reason}"
    if getattr(args, "command", None) in RESUMABLE and getattr(args, "out", None):
        message += f"; the finished cases are kept in {args.out}: free space and run the same command again to resume"
    return message


def _closed_pipe() -> int:
    """The reader went away (``pathfollow run ... | head``): stop quietly, exit 0.

    stdout is pointed at /dev/null so the interpreter's final flush cannot raise again.
    """
    import os

    try:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    except (OSError, ValueError):
        pass
    return 0

