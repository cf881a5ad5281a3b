"""Cross-validation of dual-track against CommonRoad's multi-body model, in and beyond the linear range.

One car in both plants: CommonRoad's vehicle 1 (mass, yaw inertia, geometry and
its tyre's pure-slip curves) in our terms (``dual_track_equivalent``), mapped
back for commonroad-mb (``adapt_vehicle``; vehicle 1's suspension). Open-loop
step steer at 20 m/s from 0.25 to 8 deg road-wheel angle; prints the steady
yaw-rate gain, 90 % response time, overshoot, lateral acceleration and sideslip
of each, and writes docs/figures/commonroad/{gain,response,handling,traces}.png.

Run: python benchmarks/commonroad_cross_validation.py [OUT_DIR]
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

from pathfollow.experiments.cross_validation import commonroad_pair, step_response
from pathfollow.reports import commonroad_figures as figures

SPEED = 20.0
STEERS_DEG = (0.25, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 5.0, 6.0, 8.0)
TRACE_STEERS_DEG = (0.5, 3.0, 6.0)


def main() -> None:
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).resolve().parents[1] / "docs" / "figures" / "commonroad"
    plants = commonroad_pair(1)
    rows, traces = [], []
    for deg in STEERS_DEG:
        for plant in plants:
            row, result = step_response(plant, math.radians(deg), SPEED)
            rows.append(row)
            if result.status != "completed":
                print(f"{deg:5.2f} deg {plant.model}: {result.status}: {result.message} (max |ay| {max(abs(result['ay'])) / 9.80665:.2f} g)")
            if deg in TRACE_STEERS_DEG:
                traces.append((plant.model, row.steer, result))
    print(f"step steer at {SPEED:g} m/s, CommonRoad vehicle 1 in both plants")
    print(f"{'deg':>5} {'plant':14} {'status':11} {'gain 1/s':>9} {'resp ms':>8} {'overshoot':>9} {'ay g':>6} {'beta deg':>8}")
    for r in rows:
        print(f"{math.degrees(r.steer):5.2f} {r.plant:14} {r.status:11} {r.yaw_rate_gain:9.4f} {r.response_time * 1e3:8.1f} {r.overshoot:9.3f} {r.lateral_acceleration / 9.80665:6.3f} {math.degrees(r.sideslip):8.3f}")
    for deg in STEERS_DEG:
        a, b = (r for r in rows if abs(math.degrees(r.steer) - deg) < 1e-9)
        if b.status == "completed" and a.status == "completed":
            print(f"{deg:5.2f} deg: gain {100 * (b.yaw_rate_gain / a.yaw_rate_gain - 1):+6.2f} %, response time {100 * (b.response_time / a.response_time - 1):+6.2f} %")
    written = [
        figures.gain_figure(rows, out / "gain.png", SPEED),
        figures.response_figure(rows, out / "response.png", SPEED),
        figures.handling_figure(rows, out / "handling.png", SPEED),
        figures.traces_figure(traces, out / "traces.png"),
    ]
    print("wrote " + ", ".join(str(w) for w in written))


if __name__ == "__main__":
    main()
