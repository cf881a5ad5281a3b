"""The Python API: one run, a comparison or a sweep in a few lines.

    import pathfollow as pf
    r = pf.run(scenario="dlc-120", controller="sta-rate")
    r.status, r.metrics["iwpei"], r.trace.head()      # str, dict, pandas DataFrame
    r.plot("run.png")

Arguments are the case's, in the units of a TOML spec (SI; ``speed_kmh`` in km/h) and
checked as the CLI checks them: a bad one is a ValidationError naming the argument
before any work starts. A controller of your own (a ``Controller`` subclass) is
registered with ``pf.register_controller`` and then runs by name everywhere; a class
given to ``run``, ``compare`` or ``sweep`` runs for that call only (its workers included),
the registry left as it was.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any, Iterator, Mapping, Sequence

from pathfollow.errors import ValidationError
from pathfollow.experiments.case import Case, RunOutput

if TYPE_CHECKING:
    from pathfollow.experiments import case_fields as cf
from pathfollow.models.registry import DEFAULT_PLANT



@dataclasses.dataclass
class RunResult:
    """One run: ``status``, ``metrics`` (dict), ``trace`` (DataFrame), ``plot()``, ``save(dir)``."""

    output: RunOutput

    @property
    def case(self) -> Case:
        return self.output.case

    @property
    def status(self) -> str:
        return str(self.output.metrics["status"])

    @property
    def message(self) -> str:
        return self.output.metrics.get("message") or ""

    @property
    def verdict(self) -> str:
        """``pass``, or ``fail (REASON)``: completed, no steer limit cycle, no cone hit (pathfollow.metrics.verdict)."""
        from pathfollow.metrics.verdict import label

        return label(self.output.metrics)

    @property
    def metrics(self) -> dict[str, Any]:
        return dict(self.output.metrics)

    @property
    def trace(self) -> Any:
        """One row per controller sample (the columns of ``trace.csv``), a pandas DataFrame."""
        return self.output.result.to_frame()

    def save(self, out_dir: str | Path) -> Path:
        """``trace.csv`` and ``metrics.json`` in ``out_dir`` (as ``pathfollow run --out``)."""
        from pathfollow.experiments.run_files import write_run

        _out_dir(out_dir, "out_dir")
        write_run(Path(out_dir), self.output)
        return Path(out_dir)

    def plot(self, out: str | Path | None = None) -> Any:
        """The run on one page (``pathfollow plot``'s figure: trajectory with path and cones, lateral and
        heading error, steer with its limits, yaw rate with its reference, sideslip): written to ``out``
        (PNG/SVG/PDF by suffix; returns the path) or, without ``out``, returned as a matplotlib Figure."""
        from pathfollow.reports.run_plot import plot_run, save_run_plot

        if out is None:
            return plot_run(self.output)
        from pathfollow.outputs import IMAGE_SUFFIXES, check_output_file

        return save_run_plot(self.output, check_output_file("out", out, IMAGE_SUFFIXES))

    def __repr__(self) -> str:
        m = self.output.metrics
        return (f"RunResult({self.case.controller!r} on {self.case.scenario or self.case.path_file!r}: {self.status}, {self.verdict}, "
                f"iwpei_pct={m.get('iwpei_pct')})")


@dataclasses.dataclass
class CompareResult:
    """A comparison: ``table`` (DataFrame, one row per controller, shared IWPEI normalisers), ``runs`` by name."""

    comparison: Any

    @property
    def table(self) -> Any:
        return self.comparison.table()

    @property
    def runs(self) -> dict[str, RunResult]:
        return {o.case.controller: RunResult(o) for o in self.comparison.outputs}

    @property
    def errors(self) -> dict[str, str]:
        return dict(self.comparison.errors)


def _out_dir(out: Any, argument: str = "out") -> Path | None:
    """``out`` checked before any work as the CLI checks ``--out`` (a file above it, a system folder: ValidationError)."""
    from pathfollow.outputs import check_output_dir

    return None if out is None else check_output_dir(argument, out)


def _controller_name(value: Any, argument: str = "controller") -> str:
    """The name a case keeps for ``value``: a registered name, or a Controller subclass's name. A class
    is found in the call's scope (run, compare, sweep: :func:`_classes_in_scope`); outside one (make_case
    alone) its Case must find it later, so it is registered, never over another class of that name."""
    from pathfollow.controllers.base import Controller
    from pathfollow.controllers.registry import CONTROLLERS, controller_key, register_controller

    if isinstance(value, type) and issubclass(value, Controller):
        name = controller_key(value)
        if name not in CONTROLLERS:
            register_controller(value)
        elif CONTROLLERS.target(name) is not value:
            raise ValidationError(argument, name, f"names {_described(CONTROLLERS.target(name))} already: give "
                                                  f"{value.__qualname__} to pf.run/compare/sweep, which run it without registering it, "
                                                  "or register it with pf.register_controller(cls, replace=True)")
        return name
    if not isinstance(value, str):
        raise ValidationError(argument, value, "must be a registered controller name or a Controller subclass")
    CONTROLLERS.target(value)  # unknown name: ValidationError with the closest known one
    return value


def _described(target: Any) -> str:
    return target if isinstance(target, str) else f"{getattr(target, '__module__', '?')}.{getattr(target, '__qualname__', repr(target))}"


@contextlib.contextmanager
def _classes_in_scope(values: Sequence[Any], argument: str = "controller") -> Iterator[None]:
    """Each Controller subclass among ``values`` found by its name for the ``with`` block only (this
    call's cases and workers); the registry as it was afterwards. Two classes of one name are refused."""
    from pathfollow.controllers.base import Controller
    from pathfollow.controllers.registry import controller_key, scoped_controller

    classes = [v for v in values if isinstance(v, type) and issubclass(v, Controller)]
    by_name: dict[str, type] = {}
    for cls in classes:
        key = controller_key(cls)
        if by_name.setdefault(key, cls) is not cls:
            raise ValidationError(argument, key, f"names two classes ({by_name[key].__qualname__}, {cls.__qualname__}): give each a name of its own")
    with contextlib.ExitStack() as stack:
        for cls in by_name.values():
            stack.enter_context(scoped_controller(cls))
        yield


def make_case(scenario: str | None = None, controller: Any = None, *, path: str | Path | None = None, cones: str | Path | None = None,
              lanelets: Sequence[int] | None = None, speed_kmh: float | None = None, gains: Mapping[str, Any] | None = None, plant: str = DEFAULT_PLANT,
              vehicle: Mapping[str, Any] | None = None, nominal: Mapping[str, Any] | None = None, tire: str = "A", reading: str | None = None, observer: str | None = "sto",
              faults: Sequence[str] | str = (), sim: Mapping[str, Any] | None = None, scenario_params: Mapping[str, Any] | None = None,
              smooth_path: float | None = None, speed_profile: str | None = None, profile_lat_accel: float | None = None,
              profile_accel: float | None = None, profile_decel: float | None = None, spec: str | Path | None = None) -> Case:
    """The :class:`Case` these arguments spell (what :func:`run` runs), validated.

    The arguments are the case fields of :mod:`pathfollow.experiments.case_fields` (a test holds
    this signature to it), checked and ruled on as the CLI and a spec are.
    ``controller``: a registered name or a Controller subclass (registered if its name is free, so the
    Case finds it later; run, compare and sweep run a class without registering it); None: the spec's, else ``sta``. ``spec``: a TOML case spec, then ``controller`` and
    ``reading`` may change it (the other arguments belong to a case without a spec).
    ``lanelets``: with ``path`` a CommonRoad scenario XML, the lanelet IDs whose centre line to follow.
    ``smooth_path``: a path file's fit tolerance (m; None: from the points' noise; 0: the points as
    given). ``speed_profile="auto"``: the path's speeds capped by ``profile_lat_accel`` (m/s^2, None:
    0.5 mu g), ``profile_accel`` and ``profile_decel`` (m/s^2, None: 1.5 and 2.0).
    """
    from pathfollow.experiments import case_fields as cf
    from pathfollow.experiments.case import case_from_user, validate_case

    arguments = {"scenario": scenario, "controller": controller, "path": path, "cones": cones, "lanelets": lanelets, "speed_kmh": speed_kmh, "gains": gains,
                 "plant": plant, "vehicle": vehicle, "nominal": nominal, "tire": tire, "reading": reading, "observer": observer, "faults": faults,
                 "sim": sim, "scenario_params": scenario_params, "smooth_path": smooth_path, "speed_profile": speed_profile,
                 "profile_lat_accel": profile_lat_accel, "profile_accel": profile_accel, "profile_decel": profile_decel, "spec": spec}
    fields = cf.api_fields()
    for f in fields:
        _check_argument_type(f, arguments[str(f.api)])
    if isinstance(faults, str):
        arguments["faults"] = [faults]
    given = {f.key: arguments[str(f.api)] for f in fields if _given(f, arguments[str(f.api)])}
    cf.check_rules(given, cf.API)
    if spec is not None:
        from pathfollow.experiments.spec import load_spec

        case = load_spec(spec)
        if controller is not None:
            case = dataclasses.replace(case, controller=_controller_name(controller))
    else:
        cf.check_values(given, cf.API)
        from pathfollow.io import check_input_file

        for key in ("path_file", "cones_file"):
            if key in given:
                check_input_file(str(cf.BY_KEY[key].api), given[key])
                given[key] = str(given[key])
        given["controller"] = _controller_name("sta" if controller is None else controller)
        data = cf.user_data({k: list(v) if cf.BY_KEY[k].kind in (cf.SPECS, cf.IDS) else v for k, v in given.items()}, cf.API)
        try:
            case = case_from_user(data)
        except TypeError as exc:
            raise ValidationError("arguments", data, str(exc)) from None
    if reading is not None:
        from pathfollow.experiments.readings import apply_reading

        case = apply_reading(case, reading)
    validate_case(case)
    return case


def _given(f: cf.CaseField, value: Any) -> bool:
    """An argument other than its default (a list of faults or lanelets as its tuple)."""
    return bool((tuple(value) if isinstance(value, list) else value) != f.default)


def _check_argument_type(f: cf.CaseField, value: Any) -> None:
    """An argument of :func:`make_case` of the type its field's kind wants, as a ValidationError naming it."""
    from pathfollow.experiments import case_fields as cf

    name = str(f.api)
    if f.kind == cf.NAME:
        if f.nullable and value is not None and not isinstance(value, str):
            raise ValidationError(name, value, "must be a name (a string) or None")
        if not f.nullable and not isinstance(value, str):
            raise ValidationError(name, value, "must be a name (a string)")
    elif f.kind == cf.FILE:
        if value is not None and not isinstance(value, (str, os.PathLike)):
            raise ValidationError(name, value, "must be a file name (str or Path) or None")
    elif f.kind == cf.SPECS:
        if not isinstance(value, str) and not (isinstance(value, (list, tuple)) and all(isinstance(v, str) for v in value)):
            raise ValidationError(name, value, "must be a fault spec NAME[:PARAM=VALUE,...] or a list of them")
    elif f.kind == cf.NUMBER:
        if value is not None and (isinstance(value, bool) or not isinstance(value, (int, float))):
            raise ValidationError(name, value, "must be a number or None")
    elif f.kind == cf.IDS:
        if value is not None and not (isinstance(value, (list, tuple)) and all(isinstance(v, int) and not isinstance(v, bool) for v in value)):
            raise ValidationError(name, value, "must be lanelet IDs (a list of integers) or None")
    elif f.kind in (cf.MAPPING, cf.TEXTS, cf.NUMBERS):
        if value is not None and not isinstance(value, Mapping):
            raise ValidationError(name, value, "must be a dict NAME -> value")


def _case_arguments(case: dict[str, Any], where: str) -> dict[str, Any]:
    """Keyword arguments of :func:`run`, :func:`compare`, :func:`sweep` as :func:`make_case` takes them: an old
    field name (``path_file``, ``nominal_vehicle``...) works with a :class:`DeprecatedNameWarning`; an unknown one
    is a ValidationError naming it (not Python's TypeError)."""
    import inspect

    from pathfollow.errors import RENAMED_FIELDS, renamed, unknown_name

    known = [p for p in inspect.signature(make_case).parameters if p not in ("scenario", "controller")]
    out: dict[str, Any] = {}
    for name, value in case.items():
        new = RENAMED_FIELDS.get(name)
        if new is not None:
            renamed(name, where)
            if new in case:
                raise ValidationError(name, value, f"also given as {new}=: give one ({new})")
            name = new
        if name not in known:
            raise unknown_name(name, value, "argument", known, name=name)
        out[name] = value
    return out


def run(scenario: str | None = None, controller: Any = None, *, out: str | Path | None = None, **case: Any) -> RunResult:
    """Run one case (arguments as :func:`make_case`); ``out`` also writes trace.csv and metrics.json there."""
    from pathfollow.experiments.case import run_case

    _out_dir(out)
    with _classes_in_scope([controller]):
        result = RunResult(run_case(make_case(scenario, controller, **_case_arguments(case, "pf.run"))))
    if out is not None:
        result.save(out)
    return result


def _controller_list(controllers: Sequence[Any]) -> list[str]:
    if not isinstance(controllers, (str, list, tuple)):
        raise ValidationError("controllers", controllers, "must be controller names: a list, or a comma-separated string")
    if isinstance(controllers, str):
        controllers = [c.strip() for c in controllers.split(",") if c.strip()]
    names = [_controller_name(c, "controllers") for c in controllers]
    if not names:
        raise ValidationError("controllers", controllers, "give at least one controller")
    return names


def compare(scenario: str | None = None, controllers: Sequence[Any] = ("stanley", "smc", "mpc", "sta"), *, workers: int = 1,
            out: str | Path | None = None, **case: Any) -> CompareResult:
    """Every controller on the same case, IWPEI on shared normalisers; ``out`` writes table and runs as ``pathfollow compare``.

    ``gains``: per controller, ``{"stanley": {"k": 2.0}, "sta-rate": {"c": 3.0}}`` (a gains file's tables; a
    controller without a table keeps its defaults), or one table of parameters every controller compared has.
    """
    from pathfollow.experiments.compare import compare as compare_cases
    from pathfollow.experiments.compare import write_comparison

    _out_dir(out)
    if "controller" in case:
        raise ValidationError("controller", case["controller"], "compare takes controllers=[...] (every one runs the same case)")
    with _classes_in_scope(controllers if isinstance(controllers, (list, tuple)) else [], "controllers"):
        names = _controller_list(controllers)
        case = _case_arguments(case, "pf.compare")
        per_controller = _per_controller_gains(case.pop("gains", None), names)
        cases = [make_case(scenario, name, gains=per_controller.get(name), **case) for name in names]
        comp = compare_cases(cases[0], names, workers=_workers(workers), gains={c.controller: dict(c.gains) for c in cases})
    if out is not None:
        write_comparison(Path(out), comp)
    return CompareResult(comp)


def _per_controller_gains(gains: Any, names: Sequence[str]) -> dict[str, Any]:
    """``gains`` of :func:`compare` as controller -> table: keyed by the compared controllers, or one table for all."""
    if gains is None:
        return {}
    if not isinstance(gains, Mapping):
        raise ValidationError("gains", gains, "must be a dict: controller -> {parameter: value}, or {parameter: value} for every controller")
    keyed = [k for k in gains if k in names]
    if keyed and len(keyed) < len(gains):
        raise ValidationError("gains", dict(gains), f"mixes controller tables ({', '.join(keyed)}) with parameters "
                                                    f"({', '.join(str(k) for k in gains if k not in names)}): give one table per controller")
    if keyed:
        for name, table in gains.items():
            if not isinstance(table, Mapping):
                raise ValidationError(f"gains[{name!r}]", table, "must be a dict parameter -> value")
        return {name: dict(table) for name, table in gains.items()}
    return {name: dict(gains) for name in names}


def sweep(axes: Mapping[str, Sequence[Any]], scenario: str | None = None, controller: Any = None, *, zip: bool = False, workers: int = 1,
          out: str | Path | None = None, **case: Any) -> Any:
    """A case over axes by dotted name (``{"plant.mass": [1270, 1470], "controller.k1": [2, 4.5]}``) or a case
    field as ``sweep`` plans take it (``{"controller": ["stanley", "sta-rate"]}``: reading, controller, observer,
    faults, tire, plant, scenario, path_file, speed_profile).

    Returns a DataFrame, one row per case in the plan's order (its axis values, status, the sweep's metrics,
    ``verdict`` and ``verdict_reason``): ``results.csv``'s long rows pivoted on ``metric``;
    ``out`` keeps every finished case there (resumable, as ``pathfollow sweep``), else a temporary folder.

    Planned as ``pathfollow sweep`` plans: the cases are counted first (more than 1,000,000 is a
    ValidationError before anything is built); a plan of up to 10,000 cases
    (:data:`pathfollow.experiments.sweep_stream.STREAM_ABOVE`) is built and every case resolved before the
    first runs; a larger one is streamed (:mod:`pathfollow.experiments.sweep_stream`): each axis value
    checked alone, then the cases built, resolved and run batch by batch (64 first, doubling to 8,192), so
    the first case starts after one batch is built, not after all. What is held in memory grows with the
    cases finished: a record per finished case (about 2 kB) until the tables are written, and the returned
    table itself (one row per case).
    """
    import tempfile

    from pathfollow.experiments.sweep import BARE_AXES, execute_sweep
    from pathfollow.experiments.sweep_plan import SweepPlan, validated_points
    from pathfollow.experiments.sweep_stream import STREAM_ABOVE, execute_streamed
    from pathfollow.experiments.sweep_tables import wide_table

    _out_dir(out)
    if not isinstance(axes, Mapping) or not axes:
        raise ValidationError("axes", axes, "must be a non-empty dict dotted.name -> list of values")
    for name, values in axes.items():
        named = isinstance(name, str) and ("." in name or name in BARE_AXES)
        if not named or isinstance(values, str) or not isinstance(values, Sequence) or not values:
            raise ValidationError(f"axes[{name!r}]", values, f"a dotted name (plant.mass, controller.k1...) or one of {', '.join(BARE_AXES)} "
                                                             "-> a non-empty list of values")
    n_workers = _workers(workers)
    with _classes_in_scope([controller]):
        plan = SweepPlan(make_case(scenario, controller, **_case_arguments(case, "pf.sweep")), {k: list(v) for k, v in axes.items()},
                         "zip" if zip else "grid")
        points = None if plan.n_cases() > STREAM_ABOVE else validated_points(plan.points())  # every case resolved before the first runs
        with tempfile.TemporaryDirectory(prefix="pathfollow-sweep-") as tmp:
            folder = Path(out) if out is not None else Path(tmp)
            if points is None:
                rows = execute_streamed(folder, plan, workers=n_workers).rows
            else:
                rows = execute_sweep(folder, [p.case for p in points], values=[p.values for p in points], validated=True, workers=n_workers).rows
    return wide_table(rows, list(axes))


def _workers(workers: Any) -> int:
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValidationError("workers", workers, "must be a whole number >= 1")
    return workers
