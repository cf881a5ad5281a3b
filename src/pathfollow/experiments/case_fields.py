"""The case's fields as the three front doors spell them, declared once; each cross-field rule, once.

A :class:`CaseField` says where its value goes in a case (``key``: a spec key, or an entry of one
of the spec's tables, ``vehicle.mass``), its command-line option (spelling, argparse ``dest``),
its ``api.make_case`` argument, unit, default, help text and check. From :data:`FIELDS` the CLI
builds its case options (:mod:`pathfollow.cli.case`), the spec loader takes its keys
(:mod:`pathfollow.experiments.spec`), and a test holds ``make_case``'s explicit signature to it.
A door that has no spelling for a field says why (``missing``).

:data:`RULES` are the rules between fields (scenario or path file, not both; cones and lanelets go
with a path file; the speed profile's caps go with ``speed_profile``; a spec is the whole case;
a gains file is not given beside a spec). :func:`check_rules` applies them on what a door was
given, before any value is read further, and each refusal names the field in that door's
spelling (:class:`Door`): ``--cones`` on the command line, ``cones`` in the API, ``case.toml:
cones_file`` in a spec.
"""

from __future__ import annotations

import math
from types import MappingProxyType
from typing import Any, Callable, Mapping, NamedTuple

from pathfollow.errors import RENAMED_FIELDS, ValidationError
from pathfollow.models.registry import DEFAULT_PLANT

# kinds of value (how a door reads and type-checks one)
NAME, FILE, NUMBER, INTEGER, SWITCH, TEXTS, NUMBERS, SPECS, IDS, MAPPING, CONTROLLER = (
    "name", "file", "number", "integer", "switch", "texts", "numbers", "specs", "ids", "mapping", "controller")
DOORS = ("cli", "spec", "api")


def _seed(name: str, value: Any) -> int:
    if value < 0:
        raise ValidationError(name, value, "must be >= 0")
    return value


def _speed_kmh(name: str, value: Any) -> float:
    from pathfollow.params.base import positive
    from pathfollow.params.limits import MAX_SPEED_KMH, speed_kmh_text

    if positive(name, value) > MAX_SPEED_KMH:
        raise ValidationError(name, value, speed_kmh_text())
    return float(value)


def _check(name: str) -> Callable[[str, Any], Any]:
    from pathfollow.params import base

    return getattr(base, name)


CHECKS: dict[str, Callable[[str, Any], Any]] = {"seed": _seed, "speed_kmh": _speed_kmh}


_EMPTY: Mapping[str, Any] = MappingProxyType({})


class CaseField(NamedTuple):
    """One case field as the front doors spell it (a NamedTuple, not a dataclass: the CLI builds its parser
    from these on every command, and ``dataclasses`` costs a cold start 20-40 ms)."""

    key: str  # spec key, or "table.entry" (vehicle.mass, sim.plant_dt)
    flag: str | None  # command-line option; None: missing["cli"] says why
    api: str | None  # make_case's argument ("table.entry": an entry of that mapping argument); None: missing["api"]
    help: str = ""
    kind: str = NAME
    unit: str = "-"
    default: Any = None  # where the field is not given (the CLI's and the API's)
    dest: str | None = None  # argparse dest where it is not the flag's
    check: str | None = None  # a params.base check (positive, non_negative, finite) or seed, speed_kmh
    cli: Mapping[str, Any] = _EMPTY  # argparse's extras (metavar, nargs, const, choices)
    cli_read: Callable[[Any], Any] | None = None  # the CLI's value in spec units (degrees to radians, "none" to None)
    nullable: bool = True  # None is a value (no scenario, no observer); a plant and a tyre are always named
    spec: bool = True  # a spec key (top level, or an entry of a spec table)
    per_controller: bool = False  # left out where a command takes its controllers itself (compare, robustness)
    with_spec: tuple[str, ...] = ()  # doors on which it may be given beside a spec (it changes the spec's case)
    missing: Mapping[str, str] = _EMPTY  # door -> why it has no spelling there

    @property
    def option_dest(self) -> str:
        return self.dest or str(self.flag)[2:].replace("-", "_")

    @property
    def table(self) -> str | None:
        """The spec table an entry field lives in (vehicle, sim), None for a top-level key."""
        return self.key.split(".")[0] if "." in self.key else None

    def checked(self, spelling: str, value: Any) -> Any:
        if self.check is None or value is None:
            return value
        return (CHECKS.get(self.check) or _check(self.check))(spelling, value)


def _no_word(value: Any) -> Any:
    return None if str(value).lower() == "none" else value


def _tyre_letter(value: Any) -> Any:
    return str(value).upper() if str(value).upper() in ("A", "B") else value


F = CaseField
_CAPS = "of --speed-profile auto (m/s^2; default "
# in the order the command line shows them (`pathfollow run --help`)
FIELDS: tuple[CaseField, ...] = (
    F("scenario", "--scenario", "scenario", "built-in scenario name (see `pathfollow scenario list`)"),
    F("path_file", "--path", "path", "reference path CSV: columns x, y (m) and v_mps (m/s) or v_kmh (km/h); a bare v is km/h", kind=FILE, dest="path_file"),
    F("spec", "--spec", "spec", "TOML case spec (SI units; unknown keys are errors); other options may not be given with it", kind=FILE, spec=False,
      missing={"spec": "a spec is itself the case"}),
    F("cones_file", "--cones", "cones", "cones CSV (x, y, side, gate, section) for --path; default: cones.csv beside the path, if there is one",
      kind=FILE, dest="cones_file", cli={"metavar": "FILE"}),
    F("path_smoothing", "--smooth-path", "smooth_path", "a path file's points are fitted within a tolerance chosen from their noise; this fits them within "
      "TOL_M (m, default 0.5) instead, 0 takes them as given (a scenario: smooth its path this far); warnings say where a path is beyond the steering",
      kind=NUMBER, unit="m", dest="smooth_path", check="non_negative", cli={"nargs": "?", "const": 0.5, "metavar": "TOL_M"}),
    F("speed_profile", "--speed-profile", "speed_profile", "auto: cap the path's speeds by a lateral acceleration (--profile-lat-accel) and "
      "acceleration/braking passes, so a bend is entered slowly enough; default: the path's own speeds", cli={"choices": ["auto"]}),
    F("profile_lat_accel", "--profile-lat-accel", "profile_lat_accel", "lateral-acceleration cap " + _CAPS + "0.5 mu g of the design car)",
      kind=NUMBER, unit="m/s^2", check="positive", cli={"metavar": "MPS2"}),
    F("profile_accel", "--profile-accel", "profile_accel", "acceleration cap " + _CAPS + "1.5)", kind=NUMBER, unit="m/s^2", check="positive",
      cli={"metavar": "MPS2"}),
    F("profile_decel", "--profile-decel", "profile_decel", "braking cap " + _CAPS + "2.0)", kind=NUMBER, unit="m/s^2", check="positive",
      cli={"metavar": "MPS2"}),
    F("speed_kmh", "--speed-kmh", "speed_kmh", "constant speed (km/h): overrides the scenario's or the CSV's", kind=NUMBER, unit="km/h", check="speed_kmh"),
    F("lanelets", "--lanelet", "lanelets", "with --path scenario.xml: CommonRoad lanelet IDs ID[,ID...] whose centre line to follow", kind=IDS),
    F("controller", "--controller", "controller", "controller name (see `pathfollow controllers`); required unless --spec", kind=CONTROLLER,
      per_controller=True, with_spec=("api",)),
    F("gains", "--gain", "gains", "change a controller parameter (repeatable)", kind=TEXTS, per_controller=True, cli={"metavar": "NAME=VALUE"}),
    F("plant", "--plant", "plant", f"plant: {DEFAULT_PLANT} (default), nonlinear-single-track, linear-single-track, kinematic-single-track, commonroad-mb[-vehicle1|2|3], "
      "fmu:FILE.fmu (see `pathfollow plants`)", default=DEFAULT_PLANT, nullable=False),
    F("vehicle", "--vehicle", "vehicle", "change a true (plant) vehicle parameter, SI units, e.g. mass=1470, max_steer_rate=17.45 (repeatable; "
      "names as in the spec's [vehicle])", kind=NUMBERS, cli={"metavar": "NAME=VALUE"}),
    F("nominal_vehicle", "--nominal", "nominal", "change a design (controller) vehicle parameter, SI units (repeatable)", kind=NUMBERS, dest="nominal",
      cli={"metavar": "NAME=VALUE"}),
    F("reading", "--reading", "reading", "the paper's set-up read as in `reproduce`: eq14 (both limits of eq. 14), no-rate-limit (angle limit only), "
      "matched-tyres (eq14, plant tyres matched to Table I); default: the case as given", spec=False, with_spec=("cli", "api"),
      missing={"spec": "a reading changes a whole case, a spec's too: give it beside the spec (--reading, reading=)"}),
    F("vehicle.mass", "--mass", "vehicle.mass", "true vehicle mass (kg); the controller keeps the nominal 1270 kg", kind=NUMBER, unit="kg", check="positive"),
    F("tire", "--tire", "tire", "plant tyre: A (215/55 R17, default) or B (185/65 R15)", default="A", nullable=False, cli_read=_tyre_letter),
    F("vehicle.friction", "--mu", "vehicle.friction", "road friction coefficient (default 0.85)", kind=NUMBER, check="positive"),
    F("sim.initial_offset", "--initial-offset-m", "sim.initial_offset", "initial lateral offset (m, positive left)", kind=NUMBER, unit="m", default=0.0,
      dest="initial_offset_m", check="finite"),
    F("sim.initial_heading", "--initial-heading-deg", "sim.initial_heading", "initial heading relative to the path (deg, positive left)", kind=NUMBER,
      unit="rad", default=0.0, dest="initial_heading_deg", check="finite", cli_read=math.radians),
    F("sim.plant_dt", "--plant-dt", "sim.plant_dt", "plant RK4 step (s)", kind=NUMBER, unit="s", default=0.001, check="positive"),
    F("sim.integrator", "--integrator", "sim.integrator", "plant integrator: rk4-exact-actuator (default: eq. 14's actuator solved exactly within "
      "the period, docs/plant-step.md), rk4 (0.4.0's: the actuator stepped per plant step), euler", default="rk4-exact-actuator",
      nullable=False, cli={"choices": ["rk4", "rk4-exact-actuator", "euler"]}),
    F("sim.plant_kernel", "--plant-kernel", "sim.plant_kernel", "how the plant steps are computed: scalar (default: car by car), lanes (the "
      "dual-track plant in vectorised blocks of 8 cars: a sweep, stability map, tuning or vector env runs about 3x the plant throughput; "
      "the same integrator, equal to scalar to rounding), auto (lanes where it applies)", default="scalar", nullable=False,
      cli={"choices": ["lanes", "auto", "scalar"]}),
    F("sim.control_dt", "--control-dt", "sim.control_dt", "controller sample period (s)", kind=NUMBER, unit="s", default=0.01, check="positive"),
    F("sim.seed", "--seed", "sim.seed", "seed of every random stream", kind=INTEGER, default=0, check="seed"),
    F("sim.use_true_beta", "--true-beta", "sim.use_true_beta", "controllers get the true sideslip instead of the observer's estimate", kind=SWITCH,
      default=False, dest="true_beta", cli_read=bool),
    F("observer", "--observer", "observer", "sideslip observer for controllers that need beta (default sto; rear-axle: from the kinematics and the rear axle; none: no observer)", default="sto",
      cli_read=_no_word),
    F("faults", "--fault", "faults", "inject a fault (repeatable; see `pathfollow faults list`)", kind=SPECS, default=(), dest="fault",
      cli={"metavar": "NAME[:PARAM=VALUE,...]"}),
    F("vehicle.steering_time_constant", "--steer-lag", "vehicle.steering_time_constant", "steering actuator time constant (s)", kind=NUMBER, unit="s",
      check="non_negative"),
    F("gains_file", "--gains", None, "gains file (TOML/JSON, one table per controller, e.g. from `pathfollow tune`); --gain changes a file value",
      kind=FILE, dest="gains", spec=False, cli={"metavar": "FILE"},
      missing={"spec": "a spec has its [gains] table", "api": "gains= takes the controller's table (gains_file.load_gains_file reads one)"}),
    F("scenario_params", None, "scenario_params", kind=MAPPING,
      missing={"cli": "the scenario's speed is --speed-kmh; other scenario parameters go in a spec's [scenario_params] or a sweep's --param scenario.NAME"}),
    F("sim", None, "sim", kind=MAPPING, missing={"cli": "each setting the command line takes is an option of its own (--plant-dt, --control-dt, --seed, ...)"}),
    F("label", None, None, missing={"cli": "a run is named by its --out folder", "api": "a run is named by the variable that holds it"}),
)
BY_KEY: dict[str, CaseField] = {f.key: f for f in FIELDS}
SPEC_TABLES = ("vehicle", "nominal_vehicle", "sim", "gains", "scenario_params")  # spec keys whose value is a table


def spec_name(key: str) -> str:
    """The name a spec file uses for a field's key: the API's and the CLI's (``path``, not ``path_file``; issue 26)."""
    return RENAMED_FIELDS.get(key, key)


def spec_keys() -> list[str]:
    """The top-level keys a spec takes."""
    return [f.key for f in FIELDS if f.spec and f.table is None]


def cli_fields(*, controller: bool = True) -> list[CaseField]:
    return [f for f in FIELDS if f.flag is not None and (controller or not f.per_controller)]


def api_fields() -> list[CaseField]:
    """``make_case``'s arguments (entries of a mapping argument are not arguments of their own)."""
    return [f for f in FIELDS if f.api is not None and "." not in f.api]


class Door(NamedTuple):
    """A front door: how it spells a field in an error's field (``field``) and in its text (``mention``)."""

    name: str  # cli, api or spec
    source: str = "spec"  # a spec's file name

    def mention(self, f: CaseField) -> str:
        return str({"cli": f.flag, "api": f.api, "spec": spec_name(f.key)}[self.name])

    def field(self, f: CaseField) -> str:
        return f"{self.source}: {f.key}" if self.name == "spec" else self.mention(f)


CLI, API = Door("cli"), Door("api")


class Rule(NamedTuple):
    """``field`` goes with ``needs`` (given without it: refused), or (``needs`` None) ``fields`` exclude each other."""

    fields: tuple[str, ...]
    needs: str | None
    text: str  # {key} is the door's mention of that field
    required: tuple[str, ...] = ()  # doors on which one of ``fields`` (or a spec) must be given
    required_text: str = ""

    def check(self, given: Mapping[str, Any], door: Door) -> None:
        say = {k: door.mention(BY_KEY[k]) for k in (*self.fields, *((self.needs,) if self.needs else ()))}
        if self.needs is not None:
            for key in self.fields:
                if key in given and self.needs not in given:
                    raise ValidationError(door.field(BY_KEY[key]), given[key], self.text.format(**say))
            return
        present = [k for k in self.fields if k in given]
        if len(present) > 1:
            raise ValidationError(door.field(BY_KEY[present[-1]]), given[present[-1]], self.text.format(**say))
        if not present and door.name in self.required and "spec" not in given:
            raise ValidationError(door.field(BY_KEY[self.fields[0]]), None, self.required_text.format(**say))


RULES: tuple[Rule, ...] = (
    # the CLI: its argparse group of --scenario, --path and --spec; a spec without either is iso3888-1 (Case's default)
    Rule(("scenario", "path_file"), None, "give {scenario} or {path_file}, not both", required=("api",),
         required_text="give {scenario}=NAME or {path_file}=FILE (one of them)"),
    Rule(("cones_file",), "path_file", "goes with {path_file} (a scenario brings its own cones)"),
    Rule(("lanelets",), "path_file", "needs {path_file} with a CommonRoad scenario XML"),
    Rule(("profile_lat_accel", "profile_accel", "profile_decel"), "speed_profile", "goes with {speed_profile} auto"),
)
SOURCE_RULE = RULES[0]  # the CLI makes it the mutually exclusive group of --scenario, --path and --spec


def check_spec_alone(given: Mapping[str, Any], door: Door) -> None:
    """A spec is the whole case: a field beside it would be silently ignored or silently win, so it is refused
    (a field whose ``with_spec`` names the door changes the spec's case: a reading, the API's controller)."""
    if "spec" not in given:
        return
    spec = BY_KEY["spec"]
    if "gains_file" in given:
        raise ValidationError(door.field(BY_KEY["gains_file"]), given["gains_file"], f"not with {door.mention(spec)}: put the gains in the spec's [gains] table")
    beside = [door.mention(f) for f in FIELDS if f.key in given and f.key != "spec" and door.name not in f.with_spec]
    if beside:
        raise ValidationError(door.field(spec), str(given["spec"]),
                              f"cannot be combined with {', '.join(beside)}: a spec is the whole case; put them in the spec file")


def check_rules(given: Mapping[str, Any], door: Door) -> None:
    """Every cross-field rule on what a door was given (declared key -> value), in :data:`RULES` order after the spec's."""
    check_spec_alone(given, door)
    for rule in RULES:
        rule.check(given, door)


def check_values(given: Mapping[str, Any], door: Door) -> None:
    """Each given value through its field's declared check, named as the door spells it."""
    for f in FIELDS:
        if f.key in given:
            f.checked(door.field(f), given[f.key])


def user_data(given: Mapping[str, Any], door: Door) -> dict[str, Any]:
    """What a door was given as spec data (``case_from_user``'s input): an entry field (``--mass``) joins its
    table (``vehicle``); the entry also given inside the table is refused, naming both spellings."""
    data: dict[str, Any] = {}
    for key, value in given.items():
        f = BY_KEY[key]
        if f.table is None and f.spec:
            data[key] = dict(value) if f.key in SPEC_TABLES else value
    for key, value in given.items():
        f = BY_KEY[key]
        if f.table is not None:
            table, entry = f.key.split(".", 1)
            inside = data.setdefault(table, {})
            if entry in inside:
                raise ValidationError(door.field(f), value, f"also given as {door.mention(BY_KEY[table])} {entry}=...: give one")
            inside[entry] = value
    return data
