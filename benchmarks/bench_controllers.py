"""Per-call compute time of every registered controller (median, p99, microseconds).

Run: python benchmarks/bench_controllers.py [n_calls]
Controllers whose module does not import yet are skipped (and listed).
"""

from __future__ import annotations

import math
import sys
import time

import numpy as np

from pathfollow.controllers.base import ControlContext, Measurement
from pathfollow.controllers.registry import controller_class, controller_names, make_controller
from pathfollow.controllers.sta_rate.params import LAW_0_4_0
from pathfollow.params.vehicle import C_CLASS
from pathfollow.paths.reference_path import ReferencePath


# median compute-time targets (issue 10: sta-rate <= 5 us, its options included; issue 24: sta-rate with its
# reference and preview plans <= 10 us median, <= 25 us p99)
TARGETS_US = {"sta-rate": 5.0, "sta-rate@swerve": 10.0, "sta-rate-0.4.0": 5.0, "sta-rate+est": 5.0, "sta-rate+filter": 5.0,
              "sta-rate+preview": 10.0}
TARGETS_P99_US = {"sta-rate": 25.0, "sta-rate@swerve": 25.0, "sta-rate+preview": 25.0}
# non-default variants timed beside the registered defaults: label -> (controller, parameters)
VARIANTS = {"sta-rate@swerve": ("sta-rate", {}),
            "sta-rate-0.4.0": ("sta-rate", LAW_0_4_0),
            "sta-rate+est": ("sta-rate", {"understeer_estimation": True}),
            "sta-rate+filter": ("sta-rate", {"filter_time_ay": 0.02, "filter_time_error": 0.05}),
            "sta-rate+preview": ("sta-rate", {"rate_feasible_preview": True, **LAW_0_4_0})}
# variants timed on their own path: the preview's cost grows with its horizon, which grows with the range of
# eq. 8's steer over the path; on curves of +-1/20 m that range is the whole angle range (the horizon cap); the
# default's reference is planned where the swerve's steps ask more than J
WORST_CASE_PATH = {"sta-rate+preview", "sta-rate@swerve"}


def measurements(n: int) -> list[Measurement]:
    out = []
    for k in range(n):
        t = 0.01 * k
        e = 0.3 * math.cos(1.5 * t)
        out.append(Measurement(t, 15.0 * t, e, 0.01 * math.sin(t), 15.0, 0.05, 0.1, 1.5, -0.01, 0.02, 15.0 * t, e, 0.01 * math.sin(t),
                               -0.45 * math.sin(1.5 * t), 1 / 150.0, 15.0, e + 0.01, 0.01 * math.sin(t), 15.0 * t + 1.015))
    return out


def main(n: int = 5000) -> None:
    path = ReferencePath.from_curvature(np.array([0.0, 2000.0]), np.array([1 / 150.0, 1 / 150.0]), 15.0)
    ctx = ControlContext(path=path, vehicle=C_CLASS, control_dt=0.01)
    ms = measurements(n)
    perf = time.perf_counter_ns
    print(f"{'controller':16s} {'median_us':>10s} {'p99_us':>10s}  calls")
    runs = [(name, controller_class(name)()) for name in controller_names()]
    runs += [(label, make_controller(name, gains)) for label, (name, gains) in VARIANTS.items()]
    swerve = ReferencePath.from_curvature(np.array([0.0, 100.0, 1000.0, 1100.0, 2000.0]), np.array([1 / 20.0, 1 / 20.0, -1 / 20.0, -1 / 20.0, 0.0]), 15.0)
    for name, ctl in runs:
        ctl.reset(ctx if name not in WORST_CASE_PATH else ControlContext(path=swerve, vehicle=C_CLASS, control_dt=0.01))
        calls = ms if not name.startswith(("mpc", "ltv")) else ms[: min(n, 300)]
        for m in calls[:50]:
            ctl.compute(m)
        times = np.empty(len(calls))
        for i, m in enumerate(calls):
            t0 = perf()
            ctl.compute(m)
            times[i] = (perf() - t0) * 1e-3
        print(f"{name:16s} {np.median(times):10.2f} {np.percentile(times, 99):10.2f}  {len(calls)}")
        if name in TARGETS_US:
            verdict = "ok" if np.median(times) <= TARGETS_US[name] else "OVER"
            print(f"{'':16s} target median <= {TARGETS_US[name]:g} us: {verdict}")
        if name in TARGETS_P99_US:
            verdict = "ok" if np.percentile(times, 99) <= TARGETS_P99_US[name] else "OVER"
            print(f"{'':16s} target p99 <= {TARGETS_P99_US[name]:g} us: {verdict}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 5000)
