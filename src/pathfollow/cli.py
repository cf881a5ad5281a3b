"""Command-line interface: argument parsing only; the work lives in the layers below.

Exit status: 0 whenever a command produced its result (whatever a run's status),
2 for bad input (one line naming the field, the value and what is allowed),
1 only for an internal error.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path
from typing import Any, Sequence

from pathfollow import __version__, cli_docs, cli_plots
from pathfollow.cli_args import print_table as _print_table
from pathfollow.cli_args import SPEC_EXCLUSIVE as _SPEC_EXCLUSIVE, assignments as _assignments, refuse_with_spec, finite_option as _finite, lanelet_ids as _lanelet_ids, parse_assignment as _parse_assignment
from pathfollow.errors import ControllerError, OutputError, ValidationError
from pathfollow.params import limits


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2
        self.exit(2, "pathfollow: error: " + message.replace("\n", "\\n").replace("\r", "\\r") + "\n")  # one line, whatever was typed


_CASE_DEFAULTS: dict[str, Any] = {}  # the case options' defaults: given with --spec, anything else is refused


def _add_case_options(p: argparse.ArgumentParser, *, controller: bool = True) -> None:
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--scenario", help="built-in scenario name (see `pathfollow scenario list`)")
    src.add_argument("--path", dest="path_file", help="reference path CSV: columns x, y (m) and v_mps (m/s) or v_kmh (km/h); a bare v is km/h")
    src.add_argument("--spec", help="TOML case spec (SI units; unknown keys are errors); other options may not be given with it")
    p.add_argument("--cones", dest="cones_file", metavar="FILE", help="cones CSV (x, y, side, gate, section) for --path; default: cones.csv beside the path, if there is one")
    p.add_argument("--smooth-path", dest="smooth_path", type=float, nargs="?", const=0.5, metavar="TOL_M",
                   help="a path file's points are fitted within a tolerance chosen from their noise; this fits them within TOL_M (m, default 0.5) "
                   "instead, 0 takes them as given (a scenario: smooth its path this far); warnings say where a path is beyond the steering")
    p.add_argument("--speed-profile", choices=["auto"], help="auto: cap the path's speeds by a lateral acceleration (--profile-lat-accel) and "
                   "acceleration/braking passes, so a bend is entered slowly enough; default: the path's own speeds")
    p.add_argument("--profile-lat-accel", type=float, metavar="MPS2", help="lateral-acceleration cap of --speed-profile auto (m/s^2; default 0.5 mu g of the design car)")
    p.add_argument("--profile-accel", type=float, metavar="MPS2", help="acceleration cap of --speed-profile auto (m/s^2; default 1.5)")
    p.add_argument("--profile-decel", type=float, metavar="MPS2", help="braking cap of --speed-profile auto (m/s^2; default 2.0)")
    p.add_argument("--speed-kmh", type=float, help="constant speed (km/h): overrides the scenario's or the CSV's")
    p.add_argument("--lanelet", help="with --path scenario.xml: CommonRoad lanelet IDs ID[,ID...] whose centre line to follow")
    if controller:
        p.add_argument("--controller", help="controller name (see `pathfollow controllers`); required unless --spec")
        p.add_argument("--gain", action="append", default=[], metavar="NAME=VALUE", help="change a controller parameter (repeatable)")
    p.add_argument("--plant", default="dual-track", help="plant: dual-track (default), nonlinear-single-track, linear-single-track, commonroad-mb[-vehicle1|2|3], fmu:FILE.fmu (see `pathfollow plants`)")
    p.add_argument("--vehicle", action="append", default=[], metavar="NAME=VALUE",
                   help="change a true (plant) vehicle parameter, SI units, e.g. mass=1470, max_steer_rate=17.45 (repeatable; names as in the spec's [vehicle])")
    p.add_argument("--nominal", action="append", default=[], metavar="NAME=VALUE",
                   help="change a design (controller) vehicle parameter, SI units (repeatable)")
    p.add_argument("--reading", help="the paper's set-up read as in `reproduce`: eq14 (both limits of eq. 14), no-rate-limit (angle limit only), "
                   "matched-tyres (eq14, plant tyres matched to Table I); default: the case as given")
    p.add_argument("--mass", type=float, help="true vehicle mass (kg); the controller keeps the nominal 1270 kg")
    p.add_argument("--tire", default="A", help="plant tyre: A (215/55 R17, default) or B (185/65 R15)")
    p.add_argument("--mu", type=float, help="road friction coefficient (default 0.85)")
    p.add_argument("--initial-offset-m", type=float, default=0.0, help="initial lateral offset (m, positive left)")
    p.add_argument("--initial-heading-deg", type=float, default=0.0, help="initial heading relative to the path (deg, positive left)")
    p.add_argument("--plant-dt", type=float, default=0.001, help="plant RK4 step (s)")
    p.add_argument("--control-dt", type=float, default=0.01, help="controller sample period (s)")
    p.add_argument("--seed", type=int, default=0, help="seed of every random stream")
    p.add_argument("--true-beta", action="store_true", help="controllers get the true sideslip instead of the observer's estimate")
    p.add_argument("--observer", default="sto", help="sideslip observer for controllers that need beta (default sto; none: no observer)")
    p.add_argument("--fault", action="append", default=[], metavar="NAME[:PARAM=VALUE,...]", help="inject a fault (repeatable; see `pathfollow faults list`)")
    p.add_argument("--steer-lag", type=float, help="steering actuator time constant (s)")
    p.add_argument("--gains", metavar="FILE", help="gains file (TOML/JSON, one table per controller, e.g. from `pathfollow tune`); --gain changes a file value")
    if not _CASE_DEFAULTS:
        _CASE_DEFAULTS.update({dest: p.get_default(dest) for dest, _ in _SPEC_EXCLUSIVE})


def _case_from_args(args: argparse.Namespace, controller: str | None = None):
    """The case the options spell, in spec names and units (km/h) like a TOML spec, under ``--reading``."""
    case = _plain_case_from_args(args, controller)
    reading = getattr(args, "reading", None)
    if reading is not None:
        from pathfollow.experiments.readings import apply_reading

        changed = apply_reading(case, reading)
        for what, before, after in (("--vehicle", case.vehicle, changed.vehicle), ("--nominal", case.nominal_vehicle, changed.nominal_vehicle)):
            given = _assignments(what, getattr(args, what[2:], []))
            clash = [n for n in given if getattr(before, n, None) != getattr(after, n, None)]
            if clash:
                raise ValidationError("--reading", reading, f"sets {clash[0]}, also given by {what}: give one")
        case = changed
    return case


def _plain_case_from_args(args: argparse.Namespace, controller: str | None = None):
    from pathfollow.experiments.case import case_from_user

    if getattr(args, "spec", None):
        from pathfollow.experiments.spec import load_spec

        if getattr(args, "gains", None):
            raise ValidationError("--gains", args.gains, "not with --spec: put the gains in the spec's [gains] table")

        refuse_with_spec(args, _CASE_DEFAULTS)
        return load_spec(args.spec)
    if controller is None and not getattr(args, "controller", None):
        raise ValidationError("--controller", None, "required (or give --spec)")

    _finite("--speed-kmh", args.speed_kmh, positive=True)
    if args.speed_kmh is not None and args.speed_kmh > limits.MAX_SPEED_KMH:
        raise ValidationError("--speed-kmh", args.speed_kmh, limits.speed_kmh_text())
    _finite("--mass", args.mass, positive=True)
    _finite("--mu", args.mu, positive=True)
    _finite("--initial-offset-m", args.initial_offset_m)
    _finite("--initial-heading-deg", args.initial_heading_deg)
    _finite("--plant-dt", args.plant_dt, positive=True)
    _finite("--control-dt", args.control_dt, positive=True)
    _finite("--steer-lag", args.steer_lag, non_negative=True)
    _finite("--smooth-path", args.smooth_path, non_negative=True)
    for option in ("--profile-lat-accel", "--profile-accel", "--profile-decel"):
        _finite(option, getattr(args, option[2:].replace("-", "_")), positive=True)
    caps = [o for o in ("--profile-lat-accel", "--profile-accel", "--profile-decel") if getattr(args, o[2:].replace("-", "_")) is not None]
    if args.speed_profile is None and caps:
        raise ValidationError(caps[0], getattr(args, caps[0][2:].replace("-", "_")), "goes with --speed-profile auto")
    if args.seed < 0:
        raise ValidationError("--seed", args.seed, "must be >= 0")
    vehicle = _assignments("--vehicle", args.vehicle, numbers=True)
    for name, option in (("mass", "--mass"), ("friction", "--mu"), ("steering_time_constant", "--steer-lag")):
        value = getattr(args, option[2:].replace("-", "_"))
        if value is not None:
            if name in vehicle:
                raise ValidationError(option, value, f"also given as --vehicle {name}=...: give one")
            vehicle[name] = value
    sim = {
        "plant_dt": args.plant_dt,
        "control_dt": args.control_dt,
        "initial_offset": args.initial_offset_m,
        "initial_heading": math.radians(args.initial_heading_deg),
        "seed": args.seed,
        "use_true_beta": bool(args.true_beta),
    }
    if args.path_file is not None:
        from pathfollow.paths.builders import check_input_file

        check_input_file("--path", args.path_file)
    tire = str(args.tire).upper() if str(args.tire).upper() in ("A", "B") else args.tire
    data = {
        "scenario": args.scenario,
        # a road network is read again by export: absolute, so the run exports from any directory
        "path_file": str(Path(args.path_file).resolve()) if args.path_file is not None and args.lanelet else args.path_file,
        "lanelets": _lanelet_ids(args.lanelet),
        "speed_kmh": args.speed_kmh,
        "controller": controller or args.controller,
        "gains": {**_file_gains(args, controller), **_assignments("--gain", getattr(args, "gain", []))},
        "plant": args.plant,
        "vehicle": vehicle,
        "nominal_vehicle": _assignments("--nominal", args.nominal, numbers=True),
        "tire": tire,
        "observer": None if str(args.observer).lower() == "none" else args.observer,
        "sim": sim,
        "faults": list(args.fault),
        "cones_file": _cones_file(args),
        "path_smoothing": args.smooth_path,
        "speed_profile": args.speed_profile,
        "profile_lat_accel": args.profile_lat_accel,
        "profile_accel": args.profile_accel,
        "profile_decel": args.profile_decel,
    }
    return case_from_user(data)


def _cones_file(args: argparse.Namespace) -> str | None:
    """``--cones``, or ``cones.csv`` beside ``--path`` (said in a line on stderr); ``--path`` is checked by the caller."""
    from pathfollow.paths.builders import check_input_file

    if args.cones_file is not None:
        if args.path_file is None:
            raise ValidationError("--cones", args.cones_file, "goes with --path (a scenario brings its own cones)")
        check_input_file("--cones", args.cones_file)
        return args.cones_file
    if args.path_file is not None:
        beside = Path(args.path_file).parent / "cones.csv"
        if beside.is_file() and beside.resolve() != Path(args.path_file).resolve():
            print(f"pathfollow: cones from {beside} (beside the path; --cones FILE for others)", file=sys.stderr)
            return str(beside)
    return None


def _file_gains(args: argparse.Namespace, controller: str | None) -> dict[str, Any]:
    """--gains FILE for run and sweep: the table of the case's controller (compare and the like pass per-controller tables themselves)."""
    if not getattr(args, "gains", None) or controller is not None:
        return {}
    from pathfollow.experiments.gains_file import gains_for, load_gains_file

    return gains_for(load_gains_file(args.gains), [args.controller])[args.controller]


def cmd_run(args: argparse.Namespace) -> int:
    from pathfollow.experiments.case import resolve
    from pathfollow.experiments.run_files import run_to_dir

    case = _case_from_args(args)
    resolved = resolve(case)  # every bad name, value, scenario or path file fails before any simulation
    output = run_to_dir(resolved, Path(args.out))  # the trace streams to disk: memory stays flat
    from pathfollow.metrics.registry import view

    from pathfollow.metrics.verdict import label

    m = output.metrics
    columns = ["controller", *view("run")]
    # the verdict as a person reads it: pass, or fail (cones: 3), fail (oscillation), fail (off-path)
    _print_table([{**{k: m.get(k) for k in columns}, "controller": case.controller, "verdict": label(m)}], columns)
    if m.get("message"):
        print(m["message"])
    from pathfollow.cli_progress import finished

    finished(f"wrote {Path(args.out) / 'trace.csv'} and {Path(args.out) / 'metrics.json'}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="pathfollow", description="Path-following control toolkit: run, compare and reproduce.")
    parser.add_argument("--version", action="version", version=f"pathfollow {__version__}")
    parser.add_argument("--plugin", action="append", default=[], metavar="FILE.py|MODULE",
                        help="import your own code first (its register_controller calls make its controllers known to every command; repeatable)")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("run", help="simulate one controller on one scenario or path")
    _add_case_options(p)
    p.add_argument("--out", required=True, help="output directory (trace.csv, metrics.json)")
    p.set_defaults(func=cmd_run)

    from pathfollow.cli_listings import add_commands as add_listing_commands  # controllers, metrics, gains, scenario

    add_listing_commands(sub)
    _add_experiment_commands(sub)
    from pathfollow.cli_fmu import add_commands as add_fmu_commands
    add_fmu_commands(sub, _parse_assignment)
    from pathfollow.cli_commonroad import add_commands as add_commonroad_commands
    add_commonroad_commands(sub)
    __import__("pathfollow.cli_plants", fromlist=["add_commands"]).add_commands(sub)
    cli_plots.add_commands(sub)  # plot, animate
    cli_docs.add_commands(sub)  # docs --check / --write
    __import__("pathfollow.cli_tune", fromlist=["add_commands"]).add_commands(sub, _print_table)
    __import__("pathfollow.cli_certify", fromlist=["add_command"]).add_command(sub)  # certify
    return parser


def _add_experiment_commands(sub) -> None:
    """compare, robustness, reproduce, sweep, faults: defined in cli_experiments."""
    from pathfollow.cli_experiments import add_commands

    add_commands(sub, _add_case_options, _case_from_args, _print_table)
    from pathfollow.cli_sweep import add_commands as add_sweep_commands  # sweep, sweep-plot

    add_sweep_commands(sub, _add_case_options, _case_from_args)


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

    from pathfollow.cli_progress import mark_start, show_library_messages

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
        code = int(args.func(args) or 0)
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
    except ControllerError as exc:  # a controller left compute by SystemExit: the run's error, one line
        print(f"pathfollow: error: {exc}", file=sys.stderr)
        return 1
    except MemoryError:  # no traceback: printing one can itself run out of memory
        os.write(2, _OUT_OF_MEMORY)
        return 1
    except KeyboardInterrupt:
        print("pathfollow: interrupted", file=sys.stderr)
        return 130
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


if __name__ == "__main__":
    sys.exit(main())
