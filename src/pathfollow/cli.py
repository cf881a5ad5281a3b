"""Command-line interface: argument parsing only; the work lives in the layers below.

Exit status: 0 whenever a command produced its result (whatever a run's status),
2 for bad input (one line naming the field, the value and what is allowed),
1 only for an internal error.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any, Sequence

from pathfollow import __version__
from pathfollow.errors import ValidationError


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2
        self.exit(2, f"pathfollow: error: {message}\n")


def _parse_assignment(text: str, option: str) -> tuple[str, str]:
    if "=" not in text:
        raise ValidationError(option, text, "must be NAME=VALUE")
    name, value = text.split("=", 1)
    name = name.strip()
    if not name or not name.replace("_", "a").replace("-", "a").isalnum():
        raise ValidationError(option, text, "NAME must be a parameter name (letters, digits, _)")
    return name, value.strip()


def _finite(option: str, value: float | None, *, positive: bool = False, non_negative: bool = False) -> None:
    """An optional numeric option, checked with the parameter checks (None: not given)."""
    from pathfollow.params import base as checks

    if value is not None:
        (checks.positive if positive else checks.non_negative if non_negative else checks.finite)(option, value)


def _add_case_options(p: argparse.ArgumentParser, *, controller: bool = True) -> None:
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--scenario", help="built-in scenario name (see `pathfollow scenario list`)")
    src.add_argument("--path", dest="path_file", help="reference path CSV with columns x, y and optional v (km/h)")
    if controller:
        src.add_argument("--spec", help="TOML case spec (SI units; unknown keys are errors); other options may not be given with it")
    p.add_argument("--speed-kmh", type=float, help="constant speed (km/h): overrides the scenario's or the CSV's")
    if controller:
        p.add_argument("--controller", help="controller name (see `pathfollow controllers`); required unless --spec")
        p.add_argument("--gain", action="append", default=[], metavar="NAME=VALUE", help="change a controller parameter (repeatable)")
    p.add_argument("--plant", default="dual-track", help="plant model: dual-track (default), nonlinear-single-track, linear-single-track")
    p.add_argument("--mass", type=float, help="true vehicle mass (kg); the controller keeps the nominal 1270 kg")
    p.add_argument("--tire", default="A", help="plant tyre: A (215/55 R17, default) or B (185/65 R15)")
    p.add_argument("--mu", type=float, help="road friction coefficient (default 0.85)")
    p.add_argument("--initial-offset-m", type=float, default=0.0, help="initial lateral offset (m, positive left)")
    p.add_argument("--initial-heading-deg", type=float, default=0.0, help="initial heading relative to the path (deg, positive left)")
    p.add_argument("--plant-dt", type=float, default=0.001, help="plant RK4 step (s)")
    p.add_argument("--control-dt", type=float, default=0.01, help="controller sample period (s)")
    p.add_argument("--seed", type=int, default=0, help="seed of every random stream")
    p.add_argument("--true-beta", action="store_true", help="controllers get the true sideslip instead of the observer's estimate")
    p.add_argument("--observer", default="sto", help="sideslip observer for controllers that need beta (default sto)")
    p.add_argument("--fault", action="append", default=[], metavar="NAME[:PARAM=VALUE,...]", help="inject a fault (repeatable; see `pathfollow faults`)")
    p.add_argument("--steer-lag", type=float, help="steering actuator time constant (s)")
    p.add_argument("--gains", metavar="FILE", help="gains file (TOML/JSON, one table per controller, e.g. from `pathfollow tune`); --gain changes a file value")


def _case_from_args(args: argparse.Namespace, controller: str | None = None):
    """The case the options spell, in spec names and units (km/h) like a TOML spec."""
    from pathfollow.experiments.case import case_from_user

    if getattr(args, "spec", None):
        from pathfollow.experiments.spec import load_spec

        if getattr(args, "gains", None):
            raise ValidationError("--gains", args.gains, "not with --spec: put the gains in the spec's [gains] table")

        return load_spec(args.spec)
    if controller is None and not getattr(args, "controller", None):
        raise ValidationError("--controller", None, "required (or give --spec)")

    _finite("--speed-kmh", args.speed_kmh, positive=True)
    _finite("--mass", args.mass, positive=True)
    _finite("--mu", args.mu, positive=True)
    _finite("--initial-offset-m", args.initial_offset_m)
    _finite("--initial-heading-deg", args.initial_heading_deg)
    _finite("--plant-dt", args.plant_dt, positive=True)
    _finite("--control-dt", args.control_dt, positive=True)
    _finite("--steer-lag", args.steer_lag, non_negative=True)
    if args.seed < 0:
        raise ValidationError("--seed", args.seed, "must be >= 0")
    vehicle = {name: value for name, value in (("mass", args.mass), ("friction", args.mu), ("steering_time_constant", args.steer_lag)) if value is not None}
    sim = {
        "plant_dt": args.plant_dt,
        "control_dt": args.control_dt,
        "initial_offset": args.initial_offset_m,
        "initial_heading": math.radians(args.initial_heading_deg),
        "seed": args.seed,
        "use_true_beta": bool(args.true_beta),
    }
    if args.path_file is not None and not Path(args.path_file).is_file():
        raise ValidationError("--path", args.path_file, "file does not exist")
    tire = str(args.tire).upper() if str(args.tire).upper() in ("A", "B") else args.tire
    data = {
        "scenario": args.scenario,
        "path_file": args.path_file,
        "speed_kmh": args.speed_kmh,
        "controller": controller or args.controller,
        "gains": {**_file_gains(args, controller), **dict(_parse_assignment(g, "--gain") for g in getattr(args, "gain", []))},
        "plant": args.plant,
        "vehicle": vehicle,
        "tire": tire,
        "observer": None if str(args.observer).lower() == "none" else args.observer,
        "sim": sim,
        "faults": list(args.fault),
    }
    return case_from_user(data)


def _file_gains(args: argparse.Namespace, controller: str | None) -> dict[str, Any]:
    """--gains FILE for run and sweep: the table of the case's controller (compare and the like pass per-controller tables themselves)."""
    if not getattr(args, "gains", None) or controller is not None:
        return {}
    from pathfollow.experiments.gains_file import gains_for, load_gains_file

    return gains_for(load_gains_file(args.gains), [args.controller])[args.controller]


def _fmt(value: Any, digits: int = 4) -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.{digits}g}"
    return str(value)


def _print_table(rows: list[dict[str, Any]], columns: Sequence[str]) -> None:
    cells = [[_fmt(r.get(c)) for c in columns] for r in rows]
    widths = [max(len(c), *(len(row[i]) for row in cells)) for i, c in enumerate(columns)]
    print("  ".join(c.ljust(w) for c, w in zip(columns, widths)))
    print("  ".join("-" * w for w in widths))
    for row in cells:
        print("  ".join(v.ljust(w) for v, w in zip(row, widths)))


# ---------------------------------------------------------------------- commands
def cmd_run(args: argparse.Namespace) -> int:
    from pathfollow.experiments.case import resolve, run_case, write_run

    case = _case_from_args(args)
    resolved = resolve(case)  # every bad name, value, scenario or path file fails before any simulation
    output = run_case(resolved)
    write_run(Path(args.out), output)
    from pathfollow.metrics.registry import view

    m = output.metrics
    columns = ["controller", *view("run")]
    _print_table([{**{k: m.get(k) for k in columns}, "controller": case.controller}], columns)
    if m.get("message"):
        print(m["message"])
    print(f"wrote {Path(args.out) / 'trace.csv'} and {Path(args.out) / 'metrics.json'}")
    return 0


def cmd_controllers(args: argparse.Namespace) -> int:
    from pathfollow.controllers.registry import controller_class, controller_names

    out = []
    for name in controller_names():  # a controller that fails to import is an error, not "unavailable"
        cls = controller_class(name)
        out.append({"name": name, "available": True, "description": cls.description, "needs_beta": bool(cls.needs_beta), "parameters": cls.params_type.describe()})
    if args.json:
        from pathfollow.io import clean_json

        print(json.dumps(clean_json(out), indent=2))
        return 0
    for entry in out:
        print(f"{entry['name']}: {entry['description']}")
        for prm in entry["parameters"]:
            print(f"    {prm['name']:<24} {_fmt(prm['default']):>12} {prm['unit']:<10} {prm['doc']}")
        print()
    return 0


def cmd_metrics(args: argparse.Namespace) -> int:
    from pathfollow.metrics.registry import VIEWS, describe_metrics

    entries = describe_metrics()
    if args.json:
        from pathfollow.io import clean_json

        print(json.dumps(clean_json({"metrics": entries, "views": {k: list(v) for k, v in VIEWS.items()}}), indent=2))
        return 0
    _print_table(entries, ["name", "unit", "aggregate", "source", "description"])
    return 0


def cmd_gains(args: argparse.Namespace) -> int:
    from pathfollow.analysis.gains import format_gains_report, gains_report

    kw = {k: getattr(args, k) for k in ("k1", "k2", "lambda1", "lambda2", "xi_plus") if getattr(args, k) is not None}
    for k, v in kw.items():
        _finite(f"--{k.replace('_', '-')}", v)
    rate_gains = dict(_parse_assignment(g, "--sta-rate-gain") for g in args.sta_rate_gain)
    report = gains_report(**kw, sta_rate_gains=rate_gains or None)
    if args.json:
        from pathfollow.io import clean_json

        print(json.dumps(clean_json(report), indent=2))
    else:
        print(format_gains_report(report))
    return 0


def cmd_scenario(args: argparse.Namespace) -> int:
    from pathfollow.scenarios.registry import describe_scenarios, get_scenario

    if args.scenario_command == "list":
        entries = describe_scenarios()
        if args.json:
            from pathfollow.io import clean_json

            print(json.dumps(clean_json(entries), indent=2))
            return 0
        for e in entries:
            print(f"{e['name']:<12} v{e.get('version', '')}  {e.get('description', '')}")
        return 0
    params = dict(_parse_assignment(p, "--param") for p in args.param)
    scenario = get_scenario(args.name, **{k: _num(v) for k, v in params.items()})
    from pathfollow.io import write_frame_csv

    out = Path(args.out)
    write_frame_csv(out / "path.csv", scenario.path.to_frame())
    written = [out / "path.csv"]
    if scenario.cones is not None:
        write_frame_csv(out / "cones.csv", scenario.cones_frame())
        written.append(out / "cones.csv")
    print("wrote " + ", ".join(str(w) for w in written))
    return 0


def _num(text: str) -> Any:
    try:
        v = float(text)
    except ValueError:
        return text
    return int(v) if v.is_integer() and "." not in text and "e" not in text.lower() else v


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="pathfollow", description="Path-following control toolkit: run, compare and reproduce.")
    parser.add_argument("--version", action="version", version=f"pathfollow {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("run", help="simulate one controller on one scenario or path")
    _add_case_options(p)
    p.add_argument("--out", required=True, help="output directory (trace.csv, metrics.json)")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("controllers", help="list controllers with their parameters, defaults and units")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_controllers)

    p = sub.add_parser("metrics", help="list every metric with its unit, aggregate and description")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_metrics)

    p = sub.add_parser("gains", help="check the STA gains against the stability conditions")
    for name, doc in (("k1", "STA gain k1"), ("k2", "STA gain k2"), ("lambda1", "Lyapunov P parameter lambda1"), ("lambda2", "Lyapunov P parameter lambda2"), ("xi-plus", "perturbation bound xi+")):
        p.add_argument(f"--{name}", type=float, dest=name.replace("-", "_"), help=doc)
    p.add_argument("--sta-rate-gain", action="append", default=[], metavar="NAME=VALUE", help="sta-rate parameter for its section (repeatable)")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_gains)

    p = sub.add_parser("scenario", help="list or export scenarios")
    ssub = p.add_subparsers(dest="scenario_command", required=True, parser_class=_Parser)
    q = ssub.add_parser("list", help="list scenarios")
    q.add_argument("--json", action="store_true")
    q = ssub.add_parser("export", help="write DIR/path.csv (and DIR/cones.csv)")
    q.add_argument("name")
    q.add_argument("--param", action="append", default=[], metavar="NAME=VALUE", help="scenario parameter (repeatable)")
    q.add_argument("--out", required=True)
    p.set_defaults(func=cmd_scenario)

    _add_experiment_commands(sub)
    __import__("pathfollow.cli_tune", fromlist=["add_commands"]).add_commands(sub, _print_table)
    return parser


def _add_experiment_commands(sub) -> None:
    """compare, robustness, reproduce, sweep, faults: defined in cli_experiments."""
    from pathfollow.cli_experiments import add_commands

    add_commands(sub, _add_case_options, _case_from_args, _print_table)


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except ValidationError as exc:
        print(f"pathfollow: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("pathfollow: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # internal error: exit 1 with a one-line message and the traceback
        import traceback

        traceback.print_exc()
        print(f"pathfollow: internal error: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
