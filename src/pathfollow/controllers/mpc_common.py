"""Shared parts of the model-predictive path-following controllers.

Benchmark III of the paper is "the non-linear MPC of ref. [37]": an NMPC on the
single-track model whose objective sums the deviation from discrete previewed
path points, with a penalty that keeps the lateral acceleration low, subject to
the steering limits of eq. 14. This module holds what the three variants
(``mpc-ipopt``, ``mpc``, ``ltv-mpc``) share:

Prediction model (path/Frenet coordinates, nominal Table I parameters)
    state  x = (e, e_psi, beta, r, delta): lateral error of the CG from the
    path (m, positive left), heading error yaw - path heading (rad), sideslip
    (rad), yaw rate (rad/s), applied road-wheel steer (rad);
    input  u = omega, the steer rate (rad/s).

        e'      = v sin(e_psi + beta)
        e_psi'  = r - kappa v cos(e_psi + beta) / (1 - kappa e)
        beta'   = -mu(Cf+Cr)/(m v) beta - (1 + mu(lf Cf - lr Cr)/(m v^2)) r + mu Cf/(m v) delta
        r'      = -mu(lf Cf - lr Cr)/Iz beta - mu(lf^2 Cf + lr^2 Cr)/(Iz v) r + mu lf Cf/Iz delta
        delta'  = omega

    i.e. eq. 1 (linear tyres, with mu) plus the exact Frenet kinematics. The
    steer is a state driven by its rate, so the rate limit of eq. 14 is a plain
    bound on u and the first interval starts from the measured applied steer
    (``Measurement.steer``): the rate constraint of the first step is relative
    to it. The predicted lateral acceleration is ay = v (beta' + r).

Discretisation
    multiple shooting, one RK4 step per interval, inputs piecewise constant.
    Interval k lasts dt_k: the first equals the control period (the command
    returned is the predicted steer at the end of it, which the rate-limited
    actuator reaches exactly), the others ``sample_time`` (default 50 ms, so
    N = 25 previews 1.21 s, 40 m at 120 km/h); with ``preview_spacing`` > 0
    the intervals are instead spaced by that arc length, dt_k = ds / v_k.
    Along the horizon the speed follows the scenario's profile v(s) (the first
    interval uses the measured vx), the previewed arc lengths are
    s_{k+1} = s_k + v_k dt_k, and interval k uses v and kappa at its midpoint.

Objective (over the previewed points k = 1..N)
    sum_k  w_e e_k^2 + w_psi e_psi_k^2 (both times ``terminal_factor`` at k = N)
         + w_delta (delta_k - delta_ff_k)^2 + w_ay ay_k^2
    + sum_{k=0}^{N-1} w_omega omega_k^2

    with delta_ff the steady-state steer of eq. 8 for the previewed curvature
    and speed (so the steer weight does not fight a steady curve).

Constraints
    |delta_k| <= max_steer_angle (k = 1..N), |omega_k| <= max_steer_rate,
    x_0 = measured state; limits from ``context.vehicle``.

Every number that changes between runs (vehicle parameters, weights, speeds,
curvatures, interval lengths, limits) is a parameter or a bound of the solver
functions, never a constant, so one compiled library serves every run at a
given horizon (see :func:`compiled_function`).

Command
    the planned steer one control period ahead (node x_1), which the rate limit
    reaches from the applied steer ``Measurement.steer``; it is clipped to that
    period's rate limit and to +-max_steer_angle (also when the measured steer
    is outside the limit or the solver returned nonsense). With an actuator lag
    (``vehicle.steering_time_constant`` tau > 0, opt-in) the command is instead
    the angle whose rate-limited first-order response reaches the planned steer
    after one period (:meth:`MPCBase.lag_command`), clipped to +-max_steer_angle.

Fallback (never fatal): when the solver fails (exception, non-convergence,
non-finite result, time-out) the controller applies the previous plan shifted
by one control period while it still covers the next sample; then a safe law:
eq. 8 feed-forward at the front axle's curvature minus a Stanley-type feedback
``heading_error_front + atan(k e_front / vx)``, clipped to the angle and rate
limits. ``stats()`` counts both.
"""

from __future__ import annotations

import dataclasses
import hashlib
import inspect
import json
import math
import os
import shutil
import subprocess
import tempfile
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from pathfollow.controllers.base import ControlContext, Controller, Measurement
from pathfollow.errors import ValidationError
from pathfollow.params.base import Params, non_negative, param, positive

FORMULATION_VERSION = "frenet-st5-rk4-v1"
NX = 5  # e, e_psi, beta, r, delta
NU = 1  # omega
NVEH = 7  # m, Iz, lf, lr, Cf, Cr, mu
NWEIGHT = 6  # w_e, w_psi, w_delta, w_omega, w_ay, terminal_factor
IX_DELTA = 4
BIG = 1e20

STATUS_OK = 0
STATUS_SHIFT = 1
STATUS_SAFE = 2


def positive_int(name: str, value: Any) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ValidationError(name, value, "must be an integer >= 1")


def non_negative_int(name: str, value: Any) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise ValidationError(name, value, "must be an integer >= 0")


def boolean(name: str, value: Any) -> None:
    if not isinstance(value, bool):
        raise ValidationError(name, value, "must be true or false")


@dataclasses.dataclass(frozen=True)
class MPCParams(Params):
    """Parameters shared by every MPC variant (defaults tuned on the curvy training path).

    Weight tuning (done once, ``python benchmarks/bench_mpc.py --tune``): variant ``mpc``,
    scenario ``curvy`` (the training path, not the handling course nor a lane change),
    dual-track plant, tyre A, true sideslip, first 40 s (~800 m, 60-90 km/h), N = 25,
    50 ms. Grid: weight_lateral {3, 10, 30} x weight_heading {1, 10} x
    weight_lateral_accel {1e-4, 1e-3} x weight_steer_rate {0.01, 0.05} (24 runs; steer
    weight 1, terminal factor 5 fixed). Cost (IWPEI-like): RMS lateral error (m) +
    0.1 * mean |d delta/dt| (rad/s, steer total variation per second); a run that does not
    complete scores infinity (w_e 3, w_psi 1, w_omega 0.05 spun). Chosen: w_e 30, w_psi 10,
    w_ay 1e-3, w_omega 0.01: RMS e 0.0155 m, TV 0.0585 rad/s, cost 0.0213 (previous defaults
    10/10/1e-3/0.05: RMS e 0.0439 m, TV 0.162 rad/s, cost 0.0601; w_omega = 0.05 lets the
    steer oscillate on the dual-track plant). The optimum is on the grid's edge in w_e and w_omega.
    """

    kind = "mpc-common"

    horizon: int = param(25, "-", "number of shooting intervals N", positive_int)
    sample_time: float = param(0.05, "s", "length of every interval after the first (the first is the control period)", positive)
    first_interval_control_period: bool = param(True, "-", "first interval = control period (else = sample_time)", boolean)
    preview_spacing: float = param(0.0, "m", "if > 0 the previewed points are this arc length apart (dt_k = ds/v_k) instead of sample_time", non_negative)
    weight_lateral: float = param(30.0, "1/m^2", "weight of the lateral error at each previewed point", non_negative)
    weight_heading: float = param(10.0, "1/rad^2", "weight of the heading error at each previewed point", non_negative)
    weight_steer: float = param(1.0, "1/rad^2", "weight of the steer's deviation from the eq. 8 feed-forward", non_negative)
    weight_steer_rate: float = param(0.01, "s^2/rad^2", "weight of the steer rate", non_negative)
    weight_lateral_accel: float = param(1e-3, "s^4/m^2", "weight of the predicted lateral acceleration (keeps it low)", non_negative)
    terminal_factor: float = param(5.0, "-", "lateral and heading weights are multiplied by this at the last point", non_negative)
    min_speed: float = param(3.0, "m/s", "speed floor of the prediction model (below ~3 m/s the 1/Vx terms of eq. 1 make a 50 ms RK4 interval unstable)", positive)
    max_iterations: int = param(30, "-", "solver iteration limit (SQP iterations, IPOPT iterations, OSQP ADMM iterations x100)", non_negative_int)
    tolerance: float = param(1e-6, "-", "convergence tolerance (SQP: infinity norm of the step, rad and rad/s; IPOPT: tol; OSQP: eps_abs/eps_rel)", positive)
    max_solve_time: float = param(0.25, "s", "solver time limit; beyond it the step falls back (generous: deterministic closed loop)", positive)
    fallback_gain: float = param(1.5, "1/s", "gain k of the safe fallback law atan(k e_front / vx)", positive)

    def validate(self) -> None:
        if self.horizon < 2:
            raise ValidationError(f"{self.kind}.horizon", self.horizon, "must be >= 2")


# ---------------------------------------------------------------------------- model


def vehicle_vector(vehicle) -> np.ndarray:
    return np.array([
        vehicle.mass, vehicle.yaw_inertia, vehicle.cg_to_front_axle, vehicle.cg_to_rear_axle,
        vehicle.cornering_stiffness_front, vehicle.cornering_stiffness_rear, vehicle.friction,
    ], dtype=float)


def weight_vector(p: MPCParams) -> np.ndarray:
    return np.array([p.weight_lateral, p.weight_heading, p.weight_steer, p.weight_steer_rate, p.weight_lateral_accel, p.terminal_factor], dtype=float)


def feedforward_steer(kappa, v, veh):
    """Eq. 8: delta_ref = L kappa + K v^2 kappa (works on floats, numpy or CasADi)."""
    m, _iz, lf, lr, cf, cr, mu = (veh[i] for i in range(NVEH))
    wheelbase = lf + lr
    k_us = m / wheelbase * (lr / (mu * cf) - lf / (mu * cr))
    return wheelbase * kappa + k_us * v * v * kappa


def _derivative(ca, x, u, v, kappa, veh):
    m, iz, lf, lr, cf, cr, mu = (veh[i] for i in range(NVEH))
    e, epsi, beta, r, delta = (x[i] for i in range(NX))
    a = epsi + beta
    beta_dot = -mu * (cf + cr) / (m * v) * beta - (1 + mu * (lf * cf - lr * cr) / (m * v * v)) * r + mu * cf / (m * v) * delta
    r_dot = -mu * (lf * cf - lr * cr) / iz * beta - mu * (lf * lf * cf + lr * lr * cr) / (iz * v) * r + mu * lf * cf / iz * delta
    return ca.vertcat(
        v * ca.sin(a),
        r - kappa * v * ca.cos(a) / (1 - kappa * e),
        beta_dot,
        r_dot,
        u[0],
    ), v * (beta_dot + r)


def _split_parameters(p, n: int):
    veh = p[0:NVEH]
    wt = p[NVEH:NVEH + NWEIGHT]
    off = NVEH + NWEIGHT
    return veh, wt, p[off:off + n], p[off + n:off + 2 * n], p[off + 2 * n:off + 3 * n]


def _rk4(ca, xk, uk, v, kap, dt, veh):
    k1, _ = _derivative(ca, xk, uk, v, kap, veh)
    k2, _ = _derivative(ca, xk + 0.5 * dt * k1, uk, v, kap, veh)
    k3, _ = _derivative(ca, xk + 0.5 * dt * k2, uk, v, kap, veh)
    k4, _ = _derivative(ca, xk + dt * k3, uk, v, kap, veh)
    return xk + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def _stage_residuals(ca, k: int, n: int, xn, uk, v, kap, veh, wt):
    """Weighted residuals of previewed point k+1 (end of interval k); cost = their sum of squares."""
    w_e, w_psi, w_delta, w_omega, w_ay, term = (wt[i] for i in range(NWEIGHT))
    _, ay = _derivative(ca, xn, uk, v, kap, veh)
    fac = term if k == n - 1 else 1.0
    dff = feedforward_steer(kap, v, veh)
    return [ca.sqrt(fac * w_e) * xn[0], ca.sqrt(fac * w_psi) * xn[1], ca.sqrt(w_delta) * (xn[IX_DELTA] - dff), ca.sqrt(w_ay) * ay, ca.sqrt(w_omega) * uk[0]]


def build_ocp(n: int):
    """Symbolic multiple-shooting OCP: returns dict(w, p, f, g, n, nw) in CasADi SX.

    ``w`` = (x_0, u_0, x_1, u_1, ..., u_{N-1}, x_N); ``p`` = (vehicle(7),
    weights(6), v(N), kappa(N), dt(N)); ``g`` = the N shooting gaps (== 0).
    """
    import casadi as ca

    nw = n * (NX + NU) + NX
    w = ca.SX.sym("w", nw)
    p = ca.SX.sym("p", NVEH + NWEIGHT + 3 * n)
    veh, wt, vs, ks, dts = _split_parameters(p, n)
    f = 0
    gaps = []
    for k in range(n):
        xk = w[k * (NX + NU):k * (NX + NU) + NX]
        uk = w[k * (NX + NU) + NX:(k + 1) * (NX + NU)]
        xn = w[(k + 1) * (NX + NU):(k + 1) * (NX + NU) + NX]
        gaps.append(_rk4(ca, xk, uk, vs[k], ks[k], dts[k], veh) - xn)
        f = f + ca.sumsqr(ca.vertcat(*_stage_residuals(ca, k, n, xn, uk, vs[k], ks[k], veh, wt)))
    return {"w": w, "p": p, "f": f, "g": ca.vertcat(*gaps), "n": n, "nw": nw}


def rk4_residuals(x0, u, p, n: int):
    """Single shooting of the same OCP: (node states, residual vector, delta at nodes 1..N)."""
    import casadi as ca

    veh, wt, vs, ks, dts = _split_parameters(p, n)
    xs = [x0]
    res = []
    deltas = []
    for k in range(n):
        uk = u[k]
        xn = _rk4(ca, xs[-1], uk, vs[k], ks[k], dts[k], veh)
        xs.append(xn)
        res.extend(_stage_residuals(ca, k, n, xn, uk, vs[k], ks[k], veh, wt))
        deltas.append(xn[IX_DELTA])
    return xs, ca.vertcat(*res), ca.vertcat(*deltas)


def ocp_structure_key(n: int, extra: dict[str, Any]) -> dict[str, Any]:
    """What makes two compiled OCP functions different (all numbers are parameters)."""
    src = "".join(inspect.getsource(f) for f in (_derivative, _rk4, _stage_residuals, _split_parameters, build_ocp, rk4_residuals, feedforward_steer))
    key = {
        "formulation": FORMULATION_VERSION,
        "horizon": n,
        "state": "e,e_psi,beta,r,delta",
        "input": "omega",
        "parameters": "vehicle(7),weights(6),v(N),kappa(N),dt(N)",
        "bounds": "call-time",
        "source": hashlib.sha256(src.encode()).hexdigest()[:16],
    }
    key.update(extra)
    return key


# ---------------------------------------------------------------------------- compile cache


def cache_dir() -> Path:
    d = os.environ.get("PATHFOLLOW_CACHE_DIR")
    path = Path(d) if d else Path.home() / ".cache" / "pathfollow"
    return path


CFLAGS = ("-O2", "-fPIC", "-shared")
_LOADED: dict[str, Any] = {}


def _compiler() -> str | None:
    return shutil.which(os.environ.get("CC", "gcc"))


def cache_key(name: str, structure: dict[str, Any]) -> str:
    import casadi as ca

    blob = json.dumps({"name": name, "structure": structure, "casadi": ca.__version__, "cflags": CFLAGS}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:20]


def casadi_paths() -> tuple[str, str]:
    """Include and library folders of the installed CasADi (for QP solvers' headers/libs)."""
    import casadi as ca

    root = os.path.dirname(ca.__file__)
    return os.path.join(root, "include"), root


def compiled_function(name: str, structure: dict[str, Any], build, *, compile: bool = True, link: tuple[str, ...] = ()) -> tuple[Any, dict[str, Any]]:
    """Return (function, info): the cached shared library if present, else build,
    generate C, compile with gcc -O2 and cache it atomically.

    ``build()`` returns the CasADi Function (called only on a cache miss or
    when no compiler is available). Without a C compiler (or ``compile=False``)
    the interpreted function is returned, with a warning in the first case.
    ``info`` holds ``source`` ("memory", "disk", "compiled", "interpreted"),
    ``load_s``, ``compile_s`` and ``path``.
    """
    import casadi as ca

    t0 = time.perf_counter()
    if not compile:
        return build(), {"source": "interpreted", "load_s": time.perf_counter() - t0, "compile_s": 0.0, "path": ""}
    key = cache_key(name, structure)
    fname = f"{name}_{key}"
    so_path = cache_dir() / f"{fname}.so"
    if fname in _LOADED:
        return _LOADED[fname], {"source": "memory", "load_s": time.perf_counter() - t0, "compile_s": 0.0, "path": str(so_path)}
    if so_path.exists():
        try:
            fn = ca.external(fname, str(so_path))
            _LOADED[fname] = fn
            return fn, {"source": "disk", "load_s": time.perf_counter() - t0, "compile_s": 0.0, "path": str(so_path)}
        except Exception:  # corrupt entry: rebuild below
            pass
    cc = _compiler()
    if cc is None:
        warnings.warn(f"pathfollow MPC: no C compiler found (CC/gcc); using the interpreted CasADi form of {name} (slower)", RuntimeWarning, stacklevel=3)
        return build(), {"source": "interpreted", "load_s": time.perf_counter() - t0, "compile_s": 0.0, "path": ""}
    fn = build()
    so_path.parent.mkdir(parents=True, exist_ok=True)
    tmpdir = tempfile.mkdtemp(prefix=f".{fname}.", dir=str(so_path.parent))
    try:
        # generated function gets the cache name, so the library's symbol is unique
        cg = ca.CodeGenerator(f"{fname}.c", {"with_header": False})
        cg.add(_renamed(fn, fname))
        cg.generate(tmpdir + os.sep)
        tmp_so = os.path.join(tmpdir, f"{fname}.so")
        t1 = time.perf_counter()
        inc, _lib = casadi_paths()
        proc = subprocess.run([cc, *CFLAGS, f"-I{inc}", os.path.join(tmpdir, f"{fname}.c"), "-o", tmp_so, *link, "-lm"], capture_output=True, text=True)
        compile_s = time.perf_counter() - t1
        if proc.returncode != 0:
            warnings.warn(f"pathfollow MPC: compiling {name} failed ({proc.stderr[-500:]}); using the interpreted form", RuntimeWarning, stacklevel=3)
            return fn, {"source": "interpreted", "load_s": time.perf_counter() - t0, "compile_s": compile_s, "path": ""}
        os.replace(tmp_so, so_path)  # atomic: concurrent workers never see half a library
        from pathfollow.io import write_text

        write_text(so_path.with_suffix(".json"), json.dumps({"name": name, "structure": structure}, indent=1, sort_keys=True))
    finally:
        shutil.rmtree(tmpdir, ignore_errors=True)
    out = ca.external(fname, str(so_path))
    _LOADED[fname] = out
    return out, {"source": "compiled", "load_s": time.perf_counter() - t0, "compile_s": compile_s, "path": str(so_path)}


def _renamed(fn, new_name: str):
    """A wrapper of ``fn`` named ``new_name`` (the C symbol of the library)."""
    import casadi as ca

    args = fn.mx_in()
    return ca.Function(new_name, args, fn.call(args), fn.name_in(), fn.name_out())


class BufferedFunction:
    """Zero-copy evaluation of a CasADi Function through ``Function.buffer()``.

    A plain Python call converts every argument and result to DM and costs
    ~0.1-0.2 ms per call here, more than the compiled code itself; the buffer
    binds preallocated numpy arrays once. ``__call__`` copies the inputs in,
    evaluates and returns the (reused) result arrays: nonzeros, column-major.
    Falls back to the plain call where ``buffer()`` is not available.
    """

    def __init__(self, fn) -> None:
        self.fn = fn
        self.args = [np.zeros(fn.nnz_in(i)) for i in range(fn.n_in())]
        self.res = [np.zeros(fn.nnz_out(i)) for i in range(fn.n_out())]
        self._eval = None
        try:
            buf, ev = fn.buffer()
            for i, a in enumerate(self.args):
                buf.set_arg(i, memoryview(a))
            for i, r in enumerate(self.res):
                buf.set_res(i, memoryview(r))
            self._buf = buf
            self._eval = ev
        except Exception:  # older CasADi or a function without buffer support
            self._eval = None

    def __call__(self, *inputs) -> list[np.ndarray]:
        if self._eval is not None:
            for a, x in zip(self.args, inputs):
                a[:] = np.ravel(x)
            self._eval()
            return self.res
        out = self.fn(*inputs)
        out = out if isinstance(out, (list, tuple)) else [out]
        for r, o in zip(self.res, out):
            r[:] = np.asarray(o.nonzeros() if hasattr(o, "nonzeros") else o, dtype=float).ravel()
        return self.res

    def sparsity_out(self, i: int):
        return self.fn.sparsity_out(i)


def clear_memory_cache() -> None:
    """Forget libraries loaded in this process (tests use it to force a disk load)."""
    _LOADED.clear()


# ---------------------------------------------------------------------------- base controller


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

    params_type = MPCParams
    diagnostic_names = ("solve_time_us", "solver_iterations", "solver_status", "predicted_cost")

    # ----------------------------------------------------------------- set-up
    def reset(self, context: ControlContext) -> None:
        super().reset(context)
        p = self.params
        self._n = p.horizon
        self._veh = vehicle_vector(context.vehicle)
        self._weights = weight_vector(p)
        self._max_angle = float(context.vehicle.max_steer_angle)
        self._max_rate = float(context.vehicle.max_steer_rate)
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
        t0 = time.perf_counter()
        self._build()
        self.build_info.setdefault("build_s", time.perf_counter() - t0)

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
        for _ in range(2):
            if not fixed:
                dt = self.interval_lengths(v)
            s_nodes = m.s + np.concatenate(([0.0], np.cumsum(v * dt)))
            s_mid = 0.5 * (s_nodes[:-1] + s_nodes[1:])
            if closed:
                s_mid = np.mod(s_mid, length)
            v = np.maximum(np.interp(s_mid, sg, sp), vmin)
            v[0] = v0
        if not fixed:
            dt = self.interval_lengths(v)
        s_nodes = m.s + np.concatenate(([0.0], np.cumsum(v * dt)))
        s_mid = 0.5 * (s_nodes[:-1] + s_nodes[1:])
        if closed:
            s_mid = np.mod(s_mid, length)
        kappa = np.interp(s_mid, sg, ku)
        return v, kappa, dt

    def parameter_vector(self, v, kappa, dt) -> np.ndarray:
        return np.concatenate((self._veh, self._weights, v, kappa, dt))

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
        return Plan(t_new, x, u, plan.age + 1, plan.valid - shift)

    def rollout(self, x0: np.ndarray, v, kappa, dt) -> Plan:
        """Initial guess: hold the steer (omega = 0) and integrate the nominal model."""
        x = np.empty((self._n + 1, NX))
        x[0] = x0
        veh = self._veh
        m_, iz, lf, lr, cf, cr, mu = veh
        for k in range(self._n):
            e, epsi, beta, r, delta = x[k]
            vk = v[k]
            beta_dot = -mu * (cf + cr) / (m_ * vk) * beta - (1 + mu * (lf * cf - lr * cr) / (m_ * vk * vk)) * r + mu * cf / (m_ * vk) * delta
            r_dot = -mu * (lf * cf - lr * cr) / iz * beta - mu * (lf * lf * cf + lr * lr * cr) / (iz * vk) * r + mu * lf * cf / iz * delta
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
        steer = min(max(m.steer, -self._max_angle), self._max_angle)
        return np.array([m.lateral_error, m.heading_error, m.beta, m.yaw_rate, steer])

    def safe_law(self, m: Measurement) -> float:
        """Eq. 8 feed-forward + Stanley-type feedback at the front axle."""
        vx = max(abs(m.vx), self.params.min_speed)
        kappa = self.context.path.curvature_at(m.s_front)
        ff = float(feedforward_steer(kappa, vx, self._veh))
        return ff - m.heading_error_front - math.atan(self.params.fallback_gain * m.lateral_error_front / vx)

    def limit(self, cmd: float, m: Measurement) -> float:
        """Clip to the angle limit and to what the rate limit reaches from the applied steer in one period."""
        dt = self.context.control_dt
        amax = self._max_angle
        steer = min(max(m.steer, -amax), amax) if math.isfinite(m.steer) else 0.0
        lo = max(-amax, steer - self._max_rate * dt)
        hi = min(amax, steer + self._max_rate * dt)
        if not math.isfinite(cmd):
            cmd = steer
        return min(max(cmd, lo), hi)

    def lag_command(self, target: float, m: Measurement, tau: float) -> float:
        """Command whose response reaches ``target`` after one control period through the
        actuator of eq. 14 with a first-order lag ``tau`` > 0 (continuous-time model of
        :func:`pathfollow.sim.integrators.steering_actuator`).

        The actuator moves at rate min(max_rate, |c - delta| / tau) towards the command c:
        with g = |c - delta0| <= tau R the response is pure lag, d = g (1 - exp(-T/tau));
        beyond, it slews at R for t1 = (g - tau R)/R and then lags, d = h + tau R (1 - exp(-(T - t1)/tau))
        with h = g - tau R. Both are increasing in g; the inverse is closed-form in the first
        case and found by bisection in the second. A target beyond what the slew reaches (d >= R T)
        asks for the smallest command that slews the whole period.
        """
        T = self.context.control_dt
        R = self._max_rate
        amax = self._max_angle
        d0 = min(max(m.steer, -amax), amax) if math.isfinite(m.steer) else 0.0
        d = target - d0
        sgn = 1.0 if d >= 0.0 else -1.0
        d = abs(d)
        a = math.exp(-T / tau)
        if d <= tau * R * (1.0 - a):
            g = d / (1.0 - a)
        elif d >= R * T:
            g = R * T + tau * R
        else:
            lo, hi = 0.0, R * T
            for _ in range(60):
                h = 0.5 * (lo + hi)
                if h + tau * R * (1.0 - math.exp(-(T - h / R) / tau)) < d:
                    lo = h
                else:
                    hi = h
            g = 0.5 * (lo + hi) + tau * R
        cmd = d0 + sgn * g
        return min(max(cmd, -amax), amax)

    def compute(self, m: Measurement) -> float:
        context = self.context  # RuntimeError before reset()
        t0 = time.perf_counter()
        self._steps += 1
        x0 = self.measured_state(m)
        v, kappa, dt = self.preview(m)
        pvec = self.parameter_vector(v, kappa, dt)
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
        tau = float(context.vehicle.steering_time_constant)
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
        }
