"""The controller interface shared by every lateral controller.

In the spirit of scikit-learn estimators: a controller is built from one frozen,
typed parameter object (every tunable explicit, with units), holds its internal
state privately, and has two methods:

- ``reset(context)``: forget all internal state and take the run's context
  (reference path, nominal vehicle parameters, steering limits, control period);
- ``compute(measurement) -> float``: the front road-wheel steer command (rad).

``diagnostic_names`` names what ``diagnostics()`` returns after each
``compute`` (sliding variable, integral term, switching term, saturation...),
recorded by the simulator as trace columns. Construction does no work beyond
storing the parameters; expensive set-up (an MPC solver) happens in ``reset``.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Any, ClassVar, Generic, Mapping, NamedTuple, TypeVar, cast

from pathfollow.params.base import Params
from pathfollow.params.vehicle import VehicleParams

if TYPE_CHECKING:  # annotations only: the path module needs numba, a controller's import must not
    from pathfollow.paths.reference_path import ReferencePath


class Measurement(NamedTuple):
    """What a controller sees at one sample (SI, radians, ISO 8855 signs).

    ``beta`` is the sideslip the controller should use: the observer's estimate
    in the paper's set-up, or the true value when the run is configured so.
    Errors are relative to the path point nearest the CG; ``*_front`` relative
    to the point nearest the front axle. Lateral error is positive when the car
    is left of the path; heading error is yaw minus path heading.
    """

    t: float
    x: float
    y: float
    yaw: float
    vx: float
    vy: float
    yaw_rate: float
    ay: float
    beta: float
    steer: float  # applied road-wheel angle at the sample
    s: float
    lateral_error: float
    heading_error: float
    lateral_error_rate: float
    curvature: float
    speed_ref: float
    lateral_error_front: float
    heading_error_front: float
    s_front: float


class CompiledLaw(NamedTuple):
    """A controller's law in the form the simulator's compiled loop runs (``Controller.compiled``).

    ``compute(obs, beta, state, params, table_a, table_b, diag) -> command`` is a plain
    function of floats and float arrays (no numba here: the simulator compiles it), with
    ``obs`` the observation vector (the Measurement's fields first, in order), ``beta`` the
    sideslip the law should use, ``state`` its mutable state, ``params`` its constants,
    ``tables`` two lookup tables and ``diag`` the diagnostics it writes (``diagnostic_names``).
    It must give bit for bit the commands and diagnostics of the controller's ``compute``;
    ``sync(state, diag)`` hands the final state back to the Python object.
    """

    compute: Any
    params: Any
    state: Any
    tables: tuple
    sync: Any


@dataclasses.dataclass(frozen=True)
class ControlContext:
    """Run-wide information handed to ``reset``.

    ``path`` is a :class:`pathfollow.paths.reference_path.ReferencePath`;
    ``vehicle`` holds the nominal (design) parameters, whatever the plant is.
    """

    path: ReferencePath
    vehicle: VehicleParams
    control_dt: float


def clip_steer(delta: float, limit: float) -> tuple[float, float]:
    """``delta`` clipped to +-limit and the side it saturates on (+1 upper, -1 lower, 0 inside).

    A NaN command (from non-finite input) becomes 0: hold the wheels straight.
    """
    if delta > limit:
        return limit, 1.0
    if delta < -limit:
        return -limit, -1.0
    if delta != delta:
        return 0.0, 0.0
    return delta, 0.0


@dataclasses.dataclass(frozen=True)
class ControllerTags:
    """What the shared conformance checks (:mod:`pathfollow.testing`) need to know about a controller.

    ``slow_setup``: ``reset`` builds a solver (MPC): fewer fuzz examples, a 5 s import budget
    and heavy imports (scipy, numba, casadi) allowed at import. ``reset_atol``: how closely a
    re-run after ``reset`` must repeat the first (an iterative solver's tolerance).
    ``wall_clock_diagnostics``: diagnostics that measure time and may differ between runs.
    ``known_failures``: check name -> reason; such a check must fail (strict: it is reported
    when it starts to pass, so the entry is removed).
    """

    slow_setup: bool = False
    reset_atol: float = 1e-9
    wall_clock_diagnostics: tuple[str, ...] = ()
    known_failures: Mapping[str, str] = dataclasses.field(default_factory=dict)


ParamsT = TypeVar("ParamsT", bound=Params)

# the unit of each diagnostic the built-in controllers write (what an exported FMU declares; "1": a ratio,
# a flag or a count); a controller whose diagnostic means something else under one of these names, or a
# plugin's own, says so in its class's ``diagnostic_units`` (which wins over this table)
DIAGNOSTIC_UNITS: Mapping[str, str] = {
    "saturated": "1", "sliding_variable": "m/s", "equivalent_term": "rad", "switching_term": "rad", "integral_term": "rad",
    "heading_term": "rad", "crosstrack_term": "rad", "feedback_term": "rad", "feedforward_term": "rad", "lookahead": "m",
    "solve_time_us": "us", "solver_iterations": "1", "solver_status": "1", "predicted_cost": "1",
}


class Controller(Generic[ParamsT]):
    """Base class; subclasses set ``name``, ``params_type`` and implement the laws.

    ``Controller[MyParams]`` types ``self.params`` as ``MyParams`` for a type checker (a bare
    ``Controller`` subclass, a user's plugin, keeps working: its params are then untyped).
    """

    name: ClassVar[str] = "controller"
    params_type: ClassVar[type[Params]] = Params
    description: ClassVar[str] = ""
    diagnostic_names: ClassVar[tuple[str, ...]] = ()
    diagnostic_units: ClassVar[Mapping[str, str]] = {}  # diagnostic -> unit where DIAGNOSTIC_UNITS has none or another
    needs_beta: ClassVar[bool] = False
    tags: ClassVar[ControllerTags] = ControllerTags()

    def __init__(self, params: ParamsT | None = None) -> None:
        given: Params = self.params_type() if params is None else params
        if not isinstance(given, self.params_type):
            raise TypeError(f"{self.name} needs {self.params_type.__name__}, got {type(given).__name__}")
        self.params: ParamsT = cast(ParamsT, given)
        self._context: ControlContext | None = None

    def reset(self, context: ControlContext) -> None:
        self._context = context

    def compute(self, m: Measurement) -> float:  # pragma: no cover - interface
        raise NotImplementedError

    def diagnostics(self) -> tuple[float, ...]:
        return ()

    def stats(self) -> dict[str, Any]:
        """Run-level counters (solver failures...) reported in metrics.json."""
        return {}

    def compiled(self) -> CompiledLaw | None:
        """The law for the simulator's compiled loop (after ``reset``), or None: Python only."""
        return None

    def compiled_unavailable(self) -> str | None:
        """Why this configuration has no compiled law (None: ``compiled()`` gives one after ``reset``)."""
        return "it has no compiled form"

    @property
    def context(self) -> ControlContext:
        if self._context is None:
            raise RuntimeError(f"{self.name}: compute() called before reset()")
        return self._context

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.params!r})"
