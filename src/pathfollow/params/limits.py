"""The stated ranges of step sizes, speeds and run lengths: one place, each with its reason.

A value outside is a ValidationError before any work, naming the range: a step of
100 s would "complete" a lane change with two samples, a step of 1e-9 s would not
finish in days, a speed of 1000 km/h is outside every model here.
"""

from __future__ import annotations

import math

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


# Physical fields: valid numbers that are no car's are most often a unit mixed up (issue 29 item 7):
# max_steer_rate=25 (a deg/s habit) is 1432 deg/s and silently removed the rate limit, mass=1.47
# (tonnes) ran a 1.47 kg car, --steer-lag 100 (ms) a 100 s lag. Each range is wide for a passenger
# car and holds every value in use (robustness plants 1000-2200 kg, lags <= 0.2 s, latencies <= 0.1 s,
# the no-rate-limit reading's 1000 deg/s); the error says which unit mix-up the value looks like.
MASS_RANGE = (300.0, 5000.0)  # kg: a microcar to a loaded van
MASS_REASON = "a passenger car's mass in kg"
MAX_STEER_RATE = math.radians(1000.0)  # rad/s: the no-rate-limit reading's value; no power steering turns the road wheels faster
MAX_STEER_ANGLE = math.pi / 2  # rad, open: tan() of the steer
LAG_MAX = 1.0  # s: a steering actuator lag or a measurement latency beyond a second is no car's
LAG_REASON = "a steering actuator or sensor chain slower than 1 s is no car's"


# the likely mix-up of a value outside its range ("" where none is likely: a negative value)
def mass_mixup(value: float) -> str:
    return f"{value:g} kg is no car: give kg ({value * 1000:g} if you meant {value:g} t)" if 0 < value < MASS_RANGE[0] else ""


def rate_mixup(value: float) -> str:
    return f"{value:g} rad/s is {math.degrees(value):.0f} deg/s: give rad/s ({math.radians(value):.3g} is {value:g} deg/s)" if value > 0 else ""


def angle_mixup(value: float) -> str:
    return f"{value:g} rad is {math.degrees(value):.0f} deg: give rad ({math.radians(value):.3g} is {value:g} deg)" if value > 0 else ""


def seconds_mixup(value: float) -> str:
    return f"{value:g} s: give seconds ({value / 1000:g} is {value:g} ms)" if value > 0 else ""

MIN_PATH_LENGTH = 1.0  # m: a path file shorter than this "completed" after one sample (100 points 1 um apart)


LENGTH_REASON = "a road vehicle's dimension"


def metres_mixup(value: float) -> str:
    """A length given in mm or cm instead of m."""
    if 100.0 <= value <= 20000.0:  # a car's lengths in mm
        return f"{value:g} m is no car's: give metres ({value / 1000.0:g} if you meant {value:g} mm)"
    return ""
