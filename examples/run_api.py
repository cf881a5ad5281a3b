"""The Python API in a few lines: one run, a comparison, a sweep and your own controller.

    python examples/run_api.py          (writes out/api/)
"""

import sys
from pathlib import Path

import pathfollow as pf

sys.path.insert(0, str(Path(__file__).parent))
import my_controller  # noqa: E402,F401  (registers "feedforward-pd")

r = pf.run(scenario="dlc-120", controller="sta-rate")
print(r.status, f"IWPEI {r.metrics['iwpei']:.4f}", f"max |e| {r.trace['lateral_error'].abs().max():.3f} m")
r.plot("out/api/dlc-120.png")

c = pf.compare(scenario="iso3888-1", controllers=["stanley", "sta-rate", "feedforward-pd"], speed_kmh=60)
print(c.table[["controller", "status", "iwpei", "max_abs_lateral_error_m"]].to_string(index=False))

s = pf.sweep({"plant.mass": [1270, 1670], "plant.tire": ["A", "B"]}, scenario="dlc-120", controller="sta-rate", workers=2)
print(s[["plant.mass", "plant.tire", "status", "iwpei"]].to_string(index=False))
if r.status != "completed" or set(c.table["status"]) != {"completed"} or set(s["status"]) != {"completed"}:
    sys.exit(1)
