"""The stated ranges of step sizes, speeds and run lengths: one place, each with its reason.

A value outside is a ValidationError before any work, naming the range: a step of
100 s would "complete" a lane change with two samples, a step of 1e-9 s would not
finish in days, a speed of 1000 km/h is outside every model here.
"""

from __future__ import annotations

MAX_SPEED_KMH = 250.0
MAX_SPEED = MAX_SPEED_KMH / 3.6  # m/s
SPEED_REASON = "the vehicle, tyre and controller models are a passenger car's (a C-class car's top speed is about 250 km/h)"

PLANT_DT_RANGE = (1e-5, 0.01)  # s
PLANT_DT_REASON = "RK4 of the tyre and yaw modes needs <= 10 ms; below 10 us a run costs days for no accuracy"
CONTROL_DT_RANGE = (1e-4, 0.1)  # s
CONTROL_DT_REASON = "a controller sampled slower than 10 Hz drives blind through a lane change; faster than 10 kHz is no car's ECU"

MAX_RUN_TIME = 1e6  # s of simulated time (11.6 days): max_time and duration


def speed_kmh_text() -> str:
    return f"must be <= {MAX_SPEED_KMH:g} km/h ({MAX_SPEED:.2f} m/s): {SPEED_REASON}"
