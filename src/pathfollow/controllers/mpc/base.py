"""Plan and fallback of the model-predictive controllers: what every MPC variant does around its solver.

Each step the controller previews the path (speeds, curvatures and interval lengths of the N
intervals, :mod:`pathfollow.controllers.mpc.ocp`), warm-starts the solver from the previous plan
shifted by one control period (first step: the nominal model rolled out with the steer held), asks
the subclass to solve, and returns a command.

Command
    the planned steer one control period ahead (node x_1), which the rate limit
    reaches from the applied steer ``Measurement.steer``; it is clipped to that period's rate
    limit and to +-max_steer_angle (also when the measured steer is outside the limit or the
    solver returned nonsense). With an actuator lag (``vehicle.steering_time_constant`` tau > 0,
    opt-in) the command is instead the angle whose rate-limited first-order response reaches the
    planned steer after one period (:func:`pathfollow.controllers.mpc.lag.lag_command`), clipped.

Estimated online from measurements: an unmodelled lag (``estimate_actuator_lag``, on; inverted as
above, :mod:`~pathfollow.controllers.mpc.lag`), a reduced rate limit (``estimate_rate_limit``, on,
:mod:`~pathfollow.controllers.mpc.rate_limit`), the axle cornering stiffnesses of the prediction
model (``estimate_cornering_stiffness``, opt-in, :mod:`~pathfollow.controllers.mpc.stiffness`).

Latency (opt-in): a reading older than the controller's clock (``compensate_measurement_age``;
or a fixed ``MPCParams.latency``) is first rolled forward over its age under the
commands issued meanwhile (:mod:`pathfollow.controllers.mpc.latency`).

Fallback (never fatal): when the solver fails (exception, non-convergence, non-finite result,
time-out) the controller applies the previous plan shifted by one control period while it still
covers the next sample; then a safe law: eq. 8 feed-forward at the front axle's curvature minus a
Stanley-type feedback ``heading_error_front + atan(k e_front / vx)``, clipped to the angle and
rate limits. ``stats()`` counts both.
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Any

import numpy as np

from pathfollow.controllers.base import ControlContext, Controller, ControllerTags, Measurement
from pathfollow.controllers.mpc.lag import ActuatorLagEstimator, lag_command
from pathfollow.controllers.mpc.latency import LatencyPredictor
from pathfollow.controllers.mpc.ocp import IX_DELTA, NU, NX, coefficient_vector, weight_vector
from pathfollow.controllers.mpc.params import MPCParams
from pathfollow.controllers.mpc.rate_limit import RateLimitEstimator
from pathfollow.controllers.mpc.stiffness import CorneringStiffnessEstimator
from pathfollow.controllers.mpc.measurement_filter import KinematicStateFilter
from pathfollow.models import design_model

BIG = 1e20

LAG_MIN_STEP = 1e-4  # rad: a command this far from the applied steer excites the lag estimate

STATUS_OK = 0
STATUS_SHIFT = 1
STATUS_SAFE = 2


@dataclasses.dataclass
class Plan:
    times: np.ndarray  # (N+1,) time of each node from the plan's sample
    x: np.ndarray  # (N+1, NX)
    u: np.ndarray  # (N,)
    age: int = 0  # control periods since it was computed
    valid: float | None = None  # seconds of solved (not extrapolated) content from times[0]; None: all of it

    def __post_init__(self) -> None:
        if self.valid is None:  # (a negative value is meaningful: an exhausted shifted plan)
            self.valid = float(self.times[-1])


class MPCBase(Controller):
    """Preview extraction, warm start, fallback and counters; subclasses solve."""
    # the prediction starts from the sideslip: the observer's, as for SMC and STA (paper-notes 9.1)
    needs_beta = True
    tags = ControllerTags(slow_setup=True, reset_atol=1e-6, wall_clock_diagnostics=("solve_time_us",))  # a solver's set-up and timing
    params_type = MPCParams
    diagnostic_names = ("solve_time_us", "solver_iterations", "solver_status", "predicted_cost")

    # ----------------------------------------------------------------- set-up
    def reset(self, context: ControlContext) -> None:
        super().reset(context)
        p = self.params
        self._n = p.horizon
        self._coefficients = design_model.coefficients(context.vehicle)
        self._veh = coefficient_vector(context.vehicle)
        self._weights = weight_vector(p)
        self._max_angle = float(context.vehicle.max_steer_angle)
        self._max_rate = float(context.vehicle.max_steer_rate)
        if p.max_planned_steer_rate > 0.0:
            self._max_rate = min(self._max_rate, float(p.max_planned_steer_rate))
        self._last_cmd: float | None = None
        self._latency = LatencyPredictor(round(p.latency / context.control_dt), context.control_dt, self._coefficients, context.path.curvature_at,
                                         self._max_rate, self._max_angle, float(context.vehicle.steering_time_constant), p.min_speed)
        self._design_tau = float(context.vehicle.steering_time_constant)
        self._estimate_lag = p.estimate_actuator_lag and not self._design_tau > 0.0
        # the lag estimator also pairs each reading with the command of its time, which the rate estimate needs
        self._lag_estimator = (ActuatorLagEstimator(context.control_dt, self._max_rate, LAG_MIN_STEP, p.lag_estimator_memory)
                               if self._estimate_lag or p.estimate_rate_limit else None)
        self._rate_estimator = RateLimitEstimator(context.control_dt, self._max_rate) if p.estimate_rate_limit else None
        self._tau = self._design_tau
        self._stiffness = CorneringStiffnessEstimator(self._coefficients, context.control_dt, p.stiffness_memory, context.vehicle.friction) if p.estimate_cornering_stiffness else None
        self._clock0: float | None = None  # the controller's own time: the first reading's, then one period per call
        self._clock = 0.0
        self._filter = KinematicStateFilter(p.filter_time_lateral, p.filter_time_heading, p.filter_time_sideslip, p.min_speed)
        self._plan: Plan | None = None
        self._failures = 0
        self._fallback_shift = 0
        self._fallback_safe = 0
        self._steps = 0
        self._iter_total = 0
        self._solve_times: list[float] = []
        self._diag = (0.0, 0.0, 0.0, 0.0)
        n = self._n
        nw = n * (NX + NU) + NX
        self._nw = nw
        # index arrays into w
        self._ix = np.array([[k * (NX + NU) + i for i in range(NX)] for k in range(n + 1)])
        self._iu = np.array([k * (NX + NU) + NX for k in range(n)])
        lbw = np.full(nw, -BIG)
        ubw = np.full(nw, BIG)
        lbw[self._ix[1:, IX_DELTA]] = -self._max_angle
        ubw[self._ix[1:, IX_DELTA]] = self._max_angle
        lbw[self._iu] = -self._max_rate
        ubw[self._iu] = self._max_rate
        self._lbw0 = lbw
        self._ubw0 = ubw
        self.build_info: dict[str, Any] = {}
        self._lim: np.ndarray | None = None  # (max angle, max rate) as a solver's parameter, where _build makes one
        t0 = time.perf_counter()
        self._build()
        self.build_info.setdefault("build_s", time.perf_counter() - t0)

    def _set_rate(self, rate: float) -> None:
        """Plan, clip and predict with steer-rate limit ``rate`` (the estimate of a reduced one)."""
        self._max_rate = rate
        self._lbw0[self._iu] = -rate
        self._ubw0[self._iu] = rate
        self._latency.max_rate = rate
        self._lag_estimator.max_rate = rate  # type: ignore[union-attr]  # built in reset, before any rate is set
        if self._lim is not None:  # the solver's own copy of (max angle, max rate)
            self._lim[1] = rate

    def _set_stiffness(self, front: float, rear: float) -> None:
        """Plan (and roll out, fall back, predict) with axle stiffnesses mu*Cf = front, mu*Cr = rear."""
        self._coefficients = self._latency.coefficients = self._coefficients._replace(axle_stiffness_front=front, axle_stiffness_rear=rear)
        self._veh[4], self._veh[5] = front, rear

    def _build(self) -> None:  # pragma: no cover - interface
        raise NotImplementedError

    def _solve(self, x0: np.ndarray, pvec: np.ndarray, guess: np.ndarray, lbw: np.ndarray, ubw: np.ndarray) -> tuple[np.ndarray, int, bool, float]:
        """Return (w, iterations, ok, cost)."""
        raise NotImplementedError  # pragma: no cover

    # ----------------------------------------------------------------- preview
    def interval_lengths(self, v: np.ndarray | None = None) -> np.ndarray:
        p = self.params
        dt = np.full(self._n, p.sample_time)
        if p.preview_spacing > 0 and v is not None:
            dt = p.preview_spacing / np.maximum(v, p.min_speed)
        if p.first_interval_control_period:
            dt[0] = self.context.control_dt
        return dt

    def _path_tables(self):
        """(s grid, speed, curvature) of the path, built once per run (closed paths wrap)."""
        tables = getattr(self, "_tables", None)
        path = self.context.path
        if tables is None or tables[0] is not path:
            sg = np.asarray(path.s, dtype=float)
            sp = np.asarray(path.speed, dtype=float)
            ku = np.asarray(path.curvature, dtype=float)
            if path.closed:
                sg, sp, ku = np.append(sg, path.length), np.append(sp, sp[0]), np.append(ku, ku[0])
            tables = (path, sg, sp, ku, bool(path.closed), float(path.length))
            self._tables = tables
        return tables

    def preview(self, m: Measurement) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Speeds, curvatures and lengths of the N intervals from the measured s."""
        _path, sg, sp, ku, closed, length = self._path_tables()
        p = self.params
        n = self._n
        vmin = p.min_speed
        v0 = max(abs(m.vx), vmin)
        # two passes: speeds from a constant-speed guess of the arc lengths, then from those
        v = np.full(n, v0)
        fixed = p.preview_spacing <= 0
        dt = self.interval_lengths(v)
        def midpoints(v, dt):  # arc length at the middle of each interval
            s_nodes = m.s + np.concatenate(([0.0], np.cumsum(v * dt)))
            s_mid = 0.5 * (s_nodes[:-1] + s_nodes[1:])
            return np.mod(s_mid, length) if closed else s_mid

        for _ in range(2):
            if not fixed:
                dt = self.interval_lengths(v)
            v = np.maximum(np.interp(midpoints(v, dt), sg, sp), vmin)
            v[0] = v0
        if not fixed:
            dt = self.interval_lengths(v)
        kappa = np.interp(midpoints(v, dt), sg, ku)
        return v, kappa, dt

    def parameter_vector(self, v, kappa, dt, lateral_error: float = 0.0) -> np.ndarray:
        weights = self._weights
        e0 = self.params.lateral_weight_error_scale
        if e0 > 0.0:
            weights = weights.copy()
            weights[0] /= 1.0 + (lateral_error / e0) ** 2
        return np.concatenate((self._veh, weights, v, kappa, dt))

    # ----------------------------------------------------------------- warm start
    def shifted_plan(self, plan: Plan, dt_new: np.ndarray, shift: float) -> Plan:
        """Previous plan moved forward by ``shift`` seconds onto the new interval grid."""
        t_new = np.concatenate(([0.0], np.cumsum(dt_new)))
        tq = t_new + shift
        x = np.empty((len(t_new), NX))
        for i in range(NX):
            x[:, i] = np.interp(tq, plan.times, plan.x[:, i])
        # piecewise-constant input: value of the old interval containing the new interval's start
        idx = np.clip(np.searchsorted(plan.times, tq[:-1], side="right") - 1, 0, len(plan.u) - 1)
        u = plan.u[idx].copy()
        return Plan(t_new, x, u, plan.age + 1, float(plan.valid) - shift)  # type: ignore[arg-type]  # set by __post_init__

    def rollout(self, x0: np.ndarray, v, kappa, dt) -> Plan:
        """Initial guess: hold the steer (omega = 0) and integrate the nominal model."""
        x = np.empty((self._n + 1, NX))
        x[0] = x0
        c = self._coefficients
        for k in range(self._n):
            e, epsi, beta, r, delta = x[k]
            vk = v[k]
            beta_dot, r_dot = design_model.derivatives(c, vk, beta, r, delta)
            x[k + 1] = x[k] + dt[k] * np.array([vk * math.sin(epsi + beta), r - kappa[k] * vk * math.cos(epsi + beta), beta_dot, r_dot, 0.0])
        return Plan(np.concatenate(([0.0], np.cumsum(dt))), x, np.zeros(self._n))

    def pack(self, plan: Plan) -> np.ndarray:
        w = np.empty(self._nw)
        w[self._ix.ravel()] = plan.x.ravel()
        w[self._iu] = plan.u
        return w

    def unpack(self, w: np.ndarray, dt: np.ndarray) -> Plan:
        return Plan(np.concatenate(([0.0], np.cumsum(dt))), w[self._ix].copy(), w[self._iu].copy())

    # ----------------------------------------------------------------- the law
    def measured_state(self, m: Measurement) -> np.ndarray:
        steer = self.steer_reference(m)
        if self._filter.active:
            e, epsi, beta = self._filter.update(m.t, m.lateral_error, m.heading_error, m.beta, m.yaw_rate, m.ay, m.vx, m.curvature)
            return np.array([e, epsi, beta, m.yaw_rate, steer])
        return np.array([m.lateral_error, m.heading_error, m.beta, m.yaw_rate, steer])

    def safe_law(self, m: Measurement) -> float:
        """Eq. 8 feed-forward + Stanley-type feedback at the front axle."""
        vx = max(abs(m.vx), self.params.min_speed)
        kappa = self.context.path.curvature_at(m.s_front)
        ff = float(design_model.steady_state_steer(self._coefficients, vx, kappa))
        return ff - m.heading_error_front - math.atan(self.params.fallback_gain * m.lateral_error_front / vx)

    def steer_reference(self, m: Measurement) -> float:
        """The steer the plan starts from: the measured one, or (``steer_from_command``, no
        modelled lag) the previous command, which the ideal eq. 14 actuator has reached."""
        amax = self._max_angle
        steer = m.steer
        if self._last_cmd is not None and self.params.steer_from_command and not self._tau > 0.0:
            steer = self._last_cmd
        return min(max(steer, -amax), amax) if math.isfinite(steer) else 0.0

    def limit(self, cmd: float, m: Measurement) -> float:
        """Clip to the angle limit and to what the rate limit reaches from the applied steer in one period."""
        dt = self.context.control_dt
        amax = self._max_angle
        steer = self.steer_reference(m)
        lo = max(-amax, steer - self._max_rate * dt)
        hi = min(amax, steer + self._max_rate * dt)
        if not math.isfinite(cmd):
            cmd = steer
        return min(max(cmd, lo), hi)

    def lag_command(self, target: float, m: Measurement, tau: float) -> float:
        """Command whose lagged, rate-limited response reaches ``target`` after one control period
        (:func:`pathfollow.controllers.mpc.lag.lag_command` from the applied steer)."""
        return lag_command(target, m.steer, self.context.control_dt, self._max_rate, self._max_angle, tau)

    def compute(self, m: Measurement) -> float:
        context = self.context  # RuntimeError before reset()
        t0 = time.perf_counter()
        self._steps += 1
        if self._clock0 is None:
            self._clock0 = m.t
        self._clock = self._clock0 + (self._steps - 1) * context.control_dt  # (no running sum: no drift)
        if self._lag_estimator is not None:  # from the measurement as it came, before any prediction
            tau = self._lag_estimator.update(m.t, m.steer)
            if self._estimate_lag:
                self._tau = tau
            if self._rate_estimator is not None and self._lag_estimator.pair is not None:
                rate = self._rate_estimator.update(*self._lag_estimator.pair, lag=self._tau)
                if rate != self._max_rate:
                    self._set_rate(rate)
        if self._stiffness is not None:  # the car's stiffnesses, from the reading as it came
            self._set_stiffness(*self._stiffness.update(m.vx, m.steer, m.ay, m.yaw_rate))
        # a delayed or held reading: the car now, not as measured (fixed latency, or the reading's age)
        age = round((self._clock - m.t) / context.control_dt) if self.params.compensate_measurement_age and math.isfinite(m.t) else 0
        m = self._latency.predict(m, age, self._tau)
        x0 = self.measured_state(m)
        v, kappa, dt = self.preview(m)
        pvec = self.parameter_vector(v, kappa, dt, float(x0[0]))
        ctrl_dt = self.context.control_dt
        prev = self._plan
        if prev is not None:
            guess = self.shifted_plan(prev, dt, ctrl_dt)
            guess.x[0] = x0
        else:
            guess = self.rollout(x0, v, kappa, dt)
        lbw = self._lbw0.copy()
        ubw = self._ubw0.copy()
        lbw[self._ix[0]] = x0
        ubw[self._ix[0]] = x0
        ok = False
        iters = 0
        cost = float("nan")
        try:
            w, iters, ok, cost = self._solve(x0, pvec, self.pack(guess), lbw, ubw)
            if ok and not np.all(np.isfinite(w)):
                ok = False
        except Exception:  # a solver failure is never fatal
            ok = False
        elapsed = time.perf_counter() - t0
        if ok and elapsed > self.params.max_solve_time:
            ok = False  # time-out
        if ok:
            plan = self.unpack(w, dt)
            self._plan = plan
            cmd = self.planned_steer(plan, ctrl_dt)
            status = STATUS_OK
            self._iter_total += iters
        else:
            self._failures += 1
            if prev is not None and guess.valid >= guess.times[1] - 1e-12:
                self._plan = guess
                cmd = self.planned_steer(guess, ctrl_dt)
                status = STATUS_SHIFT
                self._fallback_shift += 1
            else:
                self._plan = None
                cmd = self.safe_law(m)
                status = STATUS_SAFE
                self._fallback_safe += 1
            cost = float("nan")
        tau = self._tau
        if not math.isfinite(cmd):
            cmd = float(x0[IX_DELTA]) if math.isfinite(x0[IX_DELTA]) else 0.0
        if tau > 0.0:
            # first-order actuator lag: ask for the angle whose (rate-limited) lagged response
            # reaches the planned one after one period; the plan itself respects the rate limit
            cmd = self.lag_command(self.limit(cmd, m), m, tau)
        else:
            # no lag: the applied steer reaches the command within the period (rate-limited)
            cmd = self.limit(cmd, m)
        if not math.isfinite(cost):
            cost = float("nan")
        solve_us = (time.perf_counter() - t0) * 1e6
        self._solve_times.append(solve_us)
        self._diag = (solve_us, float(iters), float(status), float(cost))
        self._last_cmd = cmd
        self._latency.record(cmd)
        if self._lag_estimator is not None:
            self._lag_estimator.record(self._clock, cmd)
        return cmd

    @staticmethod
    def planned_steer(plan: Plan, ctrl_dt: float) -> float:
        """Planned steer one control period ahead (the node x_1 when the first interval is the period)."""
        if abs(plan.times[1] - ctrl_dt) <= 1e-12:
            return float(plan.x[1, IX_DELTA])
        return float(np.interp(ctrl_dt, plan.times, plan.x[:, IX_DELTA]))

    def diagnostics(self) -> tuple[float, ...]:
        return self._diag

    def stats(self) -> dict[str, Any]:
        times = np.asarray(self._solve_times) if self._solve_times else np.zeros(1)
        return {
            "solver_failures": self._failures,
            "fallback_steps": self._fallback_shift + self._fallback_safe,
            "fallback_shift_steps": self._fallback_shift,
            "fallback_safe_steps": self._fallback_safe,
            "steps": self._steps,
            "mean_iterations": self._iter_total / max(self._steps - self._failures, 1),
            "solve_time_median_us": float(np.median(times)),
            "solve_time_max_us": float(np.max(times)),
            "solver_source": self.build_info.get("source", ""),
            "actuator_lag_s": self._tau,  # modelled, or estimated (0: none found)
            "steer_rate_limit": self._max_rate,  # rad/s planned with at the end (below max_steer_rate: a reduced one was found)
            "axle_stiffness": [float(self._coefficients.axle_stiffness_front), float(self._coefficients.axle_stiffness_rear)],  # N/rad at the end
        }
