"""The readings of the paper's set-up that every experiment can run under (one definition).

The paper is ambiguous about what eq. 14 does to its own controllers and its Tables I and II
disagree (docs/paper-notes.md 1.4, 4, 5.5), so each experiment names a reading (below).
"""

from __future__ import annotations

import dataclasses
import math

from pathfollow.errors import unknown_name
from pathfollow.experiments.case import MATCHED_TIRE_SUFFIX, Case

# Readings (docs/paper-notes.md, "the rate limit breaks STA and SMC"), name -> steer rate limit
# (None: eq. 14's): "eq14" applies both limits as printed; "no-rate-limit" keeps the +-20 deg
# angle limit and lifts the 25 deg/s rate limit (on the plant and in the design data);
# "matched-tyres" is eq14 on plant tyres matched per axle to the design model's mu*Cf, mu*Cr
# (tyre "<preset>-matched", see case.plant_tires): the Table I/II mismatch taken out.
READINGS = {"eq14": None, "no-rate-limit": math.radians(1000.0), "matched-tyres": None}
MATCHED_TYRE_READINGS = ("matched-tyres",)


def check_reading(reading: str) -> None:
    if reading not in READINGS:
        raise unknown_name("--reading", reading, "reading", READINGS)


def apply_reading(case: Case, reading: str) -> Case:
    """``case`` under ``reading`` (a key of READINGS): the one definition every experiment uses."""
    check_reading(reading)
    rate = READINGS[reading]
    if reading in MATCHED_TYRE_READINGS and not case.tire.endswith(MATCHED_TIRE_SUFFIX):
        case = dataclasses.replace(case, tire=case.tire + MATCHED_TIRE_SUFFIX)
    if rate is None:
        return case
    return dataclasses.replace(case, vehicle=case.vehicle.replace(max_steer_rate=rate), nominal_vehicle=case.nominal_vehicle.replace(max_steer_rate=rate))
