"""The peer ratio (issue 27): PythonRobotics' Stanley example against ours, per control step, on its course.

Peer: an independent reimplementation, written here from the algorithm (no PythonRobotics code), of the
Stanley path-tracking example as it is commonly known (Atsushi Sakai, PythonRobotics,
``PathTracking/stanley_controller``): waypoints ax = [0, 100, 100, 50, 60], ay = [0, 0, -30, -20, 0]
through a natural cubic spline over chord length (scipy's CubicSpline here) sampled every 0.1 m (course x, y,
heading); a kinematic bicycle about the rear axle (L = 2.9 m, explicit Euler, dt = 0.1 s, steer clipped
to +-30 deg); Stanley at the front axle, delta = (path heading - yaw) + atan2(k*e_front, v), k = 0.5, the
target index the nearest course point to the front axle, searched over all course points every step
(Python lists of differences, then np.hypot and argmin, as the example; never moving backwards); speed
P-control a = Kp*(30 km/h - v), Kp = 1.0; start (0, 5) m, yaw 20 deg, at rest; loop until the last
index or 100 s, recording x, y, yaw, v and t each step. Pure Python + numpy. Its per-step cost is the
loop's wall time / steps (median over repeats); beside it, its zero-overhead bound: the plant's own
share, the steps x one ``State.update``'s cost (measured alone).
A second peer figure, the same loop with the search vectorised (one np.hypot over arrays), shows how
much of the example's cost is its search.

Ours: the same course (the spline samples written as a path CSV, v_kmh = 30, read as given,
``smooth_path=0``), ``stanley`` (k = 0.5, softening speed 1 mm/s: atan(k e/v) as the peer's atan2),
on ``kinematic-single-track`` (the same kinematic bicycle; pose at the CG, L = lf + lr = 2.9 m), steer
limit 30 deg and the steer-rate limit at its no-limit reading (1000 deg/s, the peer has none), no
observer, the same start (5 m left, 20 deg, at rest), through ``pf.run`` (run_case, the compiled
loop: ``sim.loop = "compiled"``). Control period 0.1 s as the peer's; the plant step is capped at
10 ms (``sim.plant_dt``'s range), so ours integrates 10 RK4 steps per sample where the peer takes one
Euler step (more plant work on our side). Speed: our plant's first-order lag (tau 0.5 s) where the
peer's P-control is tau = 1/Kp = 1 s. Per control step: the run's loop wall time (``wall_time_s``,
the kernel compiled or loaded before its clock starts) / samples, warm (a first run in this process
loads the compiled code, not timed), median over repeats. Its zero-overhead bound: plant steps per
sample x one compiled RK4 step's cost of the plant (bench_plant.per_step_cost, measured here, now) /
1 core. For reference, ours on the dual-track plant at its defaults (10 ms control, 1 ms plant, the
default observer), on the same course.

The load average before and after each figure is printed: on a shared machine the times stretch with it.

    PYTHONPATH=src nice python benchmarks/bench_peer.py [--repeats 15]
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np
from scipy.interpolate import CubicSpline

AX = [0.0, 100.0, 100.0, 50.0, 60.0]
AY = [0.0, 0.0, -30.0, -20.0, 0.0]
DS = 0.1  # m, course sampling
WHEELBASE = 2.9  # m
DT = 0.1  # s
MAX_STEER = math.radians(30.0)
K = 0.5
KP = 1.0
TARGET_SPEED = 30.0 / 3.6  # m/s
MAX_TIME = 100.0  # s
START = (0.0, 5.0, math.radians(20.0), 0.0)  # x, y, yaw, v (the peer's rear axle)


def course(ds: float = DS) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """x, y, heading of the spline through the waypoints, every ``ds`` along its chord-length parameter."""
    ax, ay = np.asarray(AX), np.asarray(AY)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(ax), np.diff(ay)))])
    sx, sy = CubicSpline(s, ax, bc_type="natural"), CubicSpline(s, ay, bc_type="natural")
    u = np.arange(0.0, s[-1], ds)
    return sx(u), sy(u), np.arctan2(sy(u, 1), sx(u, 1))


# ---- the peer: the example's loop in pure Python + numpy -------------------------------------------

def wrap_angle(a: float) -> float:
    while a > math.pi:
        a -= 2.0 * math.pi
    while a < -math.pi:
        a += 2.0 * math.pi
    return a


class Car:
    """Kinematic bicycle about the rear axle, one explicit Euler step per call."""

    def __init__(self, x: float, y: float, yaw: float, v: float) -> None:
        self.x, self.y, self.yaw, self.v = x, y, yaw, v

    def update(self, accel: float, delta: float) -> None:
        delta = float(np.clip(delta, -MAX_STEER, MAX_STEER))
        self.x += self.v * np.cos(self.yaw) * DT
        self.y += self.v * np.sin(self.yaw) * DT
        self.yaw = wrap_angle(self.yaw + self.v / WHEELBASE * np.tan(delta) * DT)
        self.v += accel * DT


def nearest_front(car: Car, cx: list, cy: list) -> tuple[int, float]:
    """(index of the course point nearest the front axle, signed front-axle error): every point, every step."""
    fx = car.x + WHEELBASE * np.cos(car.yaw)
    fy = car.y + WHEELBASE * np.sin(car.yaw)
    ddx = [fx - px for px in cx]
    ddy = [fy - py for py in cy]
    i = int(np.argmin(np.hypot(ddx, ddy)))
    # error along the axle's left-pointing normal, negated: positive when the path is to the left
    normal = [-np.cos(car.yaw + 0.5 * np.pi), -np.sin(car.yaw + 0.5 * np.pi)]
    return i, float(np.dot([ddx[i], ddy[i]], normal))


def nearest_front_vectorised(car: Car, cx: np.ndarray, cy: np.ndarray) -> tuple[int, float]:
    fx = car.x + WHEELBASE * math.cos(car.yaw)
    fy = car.y + WHEELBASE * math.sin(car.yaw)
    ddx, ddy = fx - cx, fy - cy
    i = int(np.argmin(np.hypot(ddx, ddy)))
    return i, float(ddx[i] * math.sin(car.yaw) - ddy[i] * math.cos(car.yaw))


def peer_run(cx, cy, cyaw, search=nearest_front) -> tuple[int, float, Car]:
    """One run of the example's loop: (steps, loop wall time s, final car)."""
    car = Car(*START)
    last = len(cx) - 1
    target, _ = search(car, cx, cy)
    t = 0.0
    xs, ys, yaws, vs, ts = [car.x], [car.y], [car.yaw], [car.v], [0.0]
    steps = 0
    t0 = time.perf_counter()
    while t <= MAX_TIME and target < last:
        accel = KP * (TARGET_SPEED - car.v)
        i, e_front = search(car, cx, cy)
        target = max(i, target)
        delta = wrap_angle(cyaw[target] - car.yaw) + np.arctan2(K * e_front, car.v)
        car.update(accel, delta)
        t += DT
        steps += 1
        xs.append(car.x)
        ys.append(car.y)
        yaws.append(car.yaw)
        vs.append(car.v)
        ts.append(t)
    return steps, time.perf_counter() - t0, car


def peer_update_cost(n: int = 20000) -> float:
    """Seconds of one ``Car.update`` (the peer's plant step) alone."""
    car = Car(0.0, 0.0, 0.1, 8.0)
    t0 = time.perf_counter()
    for _ in range(n):
        car.update(0.1, 0.05)
    return (time.perf_counter() - t0) / n


# ---- ours ---------------------------------------------------------------------------------------------

def write_course_csv(folder: Path) -> Path:
    cx, cy, _ = course()
    path = folder / "stanley_course.csv"
    with path.open("w") as f:
        f.write("x,y,v_kmh\n")
        for x, y in zip(cx, cy):
            f.write(f"{float(x)!r},{float(y)!r},30\n")
    return path


def ours_case(csv: Path, plant: str) -> dict:
    # max_sideslip 45 deg: the kinematic plant's CG sideslip is geometric, atan(lr*tan(delta)/L), 20.6 deg at 30 deg of steer
    start = {"initial_offset": START[1], "initial_heading": START[2], "initial_speed": 0.0, "max_lateral_error": 10.0, "max_time": MAX_TIME,
             "max_sideslip": math.radians(45.0), "loop": "compiled"}
    if plant == "kinematic-single-track":
        car = {"cg_to_front_axle": 1.015, "cg_to_rear_axle": WHEELBASE - 1.015, "max_steer_angle": MAX_STEER, "max_steer_rate": math.radians(1000.0)}
        return {"path": str(csv), "smooth_path": 0.0, "controller": "stanley", "gains": {"k": K, "softening_speed": 1e-3}, "plant": plant,
                "vehicle": car, "nominal": car, "observer": None, "sim": {**start, "control_dt": DT, "plant_dt": 0.01}}
    # the dual-track plant at its defaults (10 ms control, 1 ms plant, the default observer)
    return {"path": str(csv), "smooth_path": 0.0, "controller": "stanley", "gains": {"k": K}, "plant": plant,
            "sim": {**start, "loop": "auto"}}


def ours_run(pf, case: dict) -> tuple[int, float, str, int]:
    """(samples, loop wall time s, status, plant steps per sample)."""
    result = pf.run(**case)
    sim = result.case.sim
    return result.output.result.n_samples, float(result.output.result.wall_time_s), result.status, int(round(sim.control_dt / sim.plant_dt))


def peer_per_step(data, search, repeats: int) -> tuple[float, int, Car]:
    """Median us per control step of the peer over ``repeats`` runs, its steps, the last run's final car."""
    per = []
    for _ in range(repeats):
        steps, wall, car = peer_run(*data, search=search)
        per.append(wall / steps * 1e6)
    return statistics.median(per), steps, car


def ours_per_step(pf, case: dict, repeats: int) -> tuple[float, int, str, int]:
    """Median us per control step of ours over ``repeats`` runs: (us, samples, status, plant steps per sample)."""
    per = []
    for _ in range(repeats):
        samples, wall, status, substeps = ours_run(pf, case)
        per.append(wall / samples * 1e6)
    return statistics.median(per), samples, status, substeps


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeats", type=int, default=15)
    args = parser.parse_args()
    import pathfollow as pf
    from bench_plant import per_step_cost  # benchmarks/ is this script's own folder

    cx, cy, cyaw = course()
    arc = float(np.sum(np.hypot(np.diff(cx), np.diff(cy))))
    print(f"course: {len(cx)} points every {DS} m of the spline's parameter ({arc:.1f} m of arc), cpus {os.cpu_count()}, one process; load {os.getloadavg()[0]:.2f}")

    lists = (cx.tolist(), cy.tolist(), cyaw.tolist())
    peer_run(*lists)  # (warm the interpreter's caches)
    peer_per = {}
    for label, search, data in (("peer (the example: list search + np.hypot)", nearest_front, lists),
                                ("peer, search vectorised (one np.hypot over arrays)", nearest_front_vectorised, (cx, cy, cyaw))):
        load = os.getloadavg()[0]
        per, steps, car = peer_per_step(data, search, args.repeats)
        bound = peer_update_cost() * 1e6
        print(f"{label}: {per:.1f} us per control step (median of {args.repeats}, {steps} steps, end at ({car.x:.1f}, {car.y:.1f}) m, {car.v * 3.6:.1f} km/h);"
              f" bound (its plant alone: 1 Euler step x {bound:.2f} us) {bound:.2f} us; per step / bound {per / bound:.1f}; load {load:.2f} -> {os.getloadavg()[0]:.2f}")
        peer_per[search] = per

    # the course's own curvature steps at its ends want more steer rate than the dual-track's 25 deg/s: said once, not per run
    warnings.filterwarnings("once", category=UserWarning)
    with tempfile.TemporaryDirectory() as tmp:
        csv = write_course_csv(Path(tmp))
        for plant in ("kinematic-single-track", "dual-track"):
            case = ours_case(csv, plant)
            ours_run(pf, case)  # loads (or builds) the compiled loop: not timed
            load = os.getloadavg()[0]
            per, samples, status, substeps = ours_per_step(pf, case, args.repeats)
            step_us = per_step_cost(plant)
            bound = substeps * step_us
            sim = case["sim"]
            control = sim.get("control_dt", 0.01)
            print(f"ours, stanley on {plant} (control {1e3 * control:g} ms, plant {substeps} x RK4 {1e3 * control / substeps:g} ms, warm):"
                  f" {per:.2f} us per control step (median of {args.repeats}, {samples} samples, {status}); bound {substeps} x {step_us:.3f} us / 1 core"
                  f" = {bound:.2f} us; per step / bound {per / bound:.1f}; load {load:.2f} -> {os.getloadavg()[0]:.2f}")
            if plant == "kinematic-single-track":
                print(f"  ratio peer / ours on the kinematic plant: {peer_per[nearest_front] / per:.0f}x against the example (target >= 50x),"
                      f" {peer_per[nearest_front_vectorised] / per:.1f}x against its search vectorised")


if __name__ == "__main__":
    main()
