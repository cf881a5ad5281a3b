"""What each C port of a control law needs from pathfollow at export: its source file, gains and constants.

The laws' arithmetic is in ``pathfollow/fmi/c/law_*.c`` (1:1 ports of the Python step
functions, same operation order; equations in each file's header comment and in the
Python module it ports). This module only says, per controller:

- ``source``: the C file; ``n_state``: how many doubles of state it keeps;
- ``fixed``: the controller parameters that are constants of the FMU (baked into tables at
  export, e.g. the LQR weights behind the Riccati gain table); every other parameter is a
  tunable FMU parameter, as in the Python-hosted FMU;
- ``constants(controller)``: the C constants, taken from the controller after ``reset`` on
  the FMU's context through its public compiled form (``Controller.compiled``: the very
  numbers the simulator's compiled loop uses), so the C law sees the same doubles;
- ``diag_units``: units of the diagnostics (``diagnostic_names`` order).

The observer (``sto``, :mod:`pathfollow.observers.sideslip`) likewise: ``observer_constants``.
Python floats reach C as hexadecimal literals (``float.hex``): exact, no decimal rounding.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, NamedTuple

#: the sideslip observer's parameters in the FMU are prefixed (its k1, k2 would clash with sta's)
OBSERVER_PREFIX = "sto_"


class CLaw(NamedTuple):
    source: str
    n_state: int
    fixed: tuple[str, ...]  # ("*",): every parameter
    diag_units: tuple[str, ...]
    constants: Callable[[Any], dict[str, float]]
    tables: Callable[[Any], dict[str, list[float]]] = lambda controller: {}
    extra_sources: tuple[str, ...] = ()  # C files the law's source includes


def _stanley(controller) -> dict[str, float]:
    p = controller.compiled().params  # k, softening speed, yaw-rate gain, angle limit
    return {"PF_MAX_STEER_ANGLE": float(p[3])}


def _smc(controller) -> dict[str, float]:
    p = controller.compiled().params  # lam, min_speed, g_beta, g_yaw_rate, m/(mu Cf), alpha1, boundary layer, limit
    return {"PF_G_BETA": float(p[2]), "PF_G_YAW_RATE": float(p[3]), "PF_M_OVER_MU_CF": float(p[4]), "PF_MAX_STEER_ANGLE": float(p[7])}


def _sta(controller) -> dict[str, float]:
    p = controller.compiled().params  # lam, min_speed, g_beta, g_yaw_rate, m/(mu Cf), twist scale, k1, k2, limit, dt
    return {"PF_G_BETA": float(p[2]), "PF_G_YAW_RATE": float(p[3]), "PF_M_OVER_MU_CF": float(p[4]), "PF_TWIST_SCALE": float(p[5]),
            "PF_MAX_STEER_ANGLE": float(p[8])}


def _lqr(controller) -> dict[str, float]:
    from pathfollow.models.design_model import DesignCoefficients, understeer_gradient

    p = controller.compiled().params  # v0, dv, n, limit, feed-forward, m, Iz, lf, lr, mu Cf, mu Cr
    c = DesignCoefficients(*(float(x) for x in p[5:11]))
    return {"PF_LQR_V0": float(p[0]), "PF_LQR_DV": float(p[1]), "PF_MAX_STEER_ANGLE": float(p[3]), "PF_MASS": c[0], "PF_LF": c[2],
            "PF_LR": c[3], "PF_CR": c[5], "PF_UNDERSTEER_GRADIENT": float(understeer_gradient(c)), "PF_LQR_N": int(p[2])}


def _lqr_tables(controller) -> dict[str, list[float]]:
    return {"PF_LQR_TABLE": [float(x) for x in controller.compiled().tables[0]]}


def _sta_rate(controller) -> dict[str, float]:
    """The slot offsets of the packed vectors (the Python modules' constants: the C reads the same slots)."""
    from pathfollow.controllers.sta_rate import delay, filter, gain_ratio, lag, latency, law, tables, understeer

    out: dict[str, float] = {"PF_SR_N_TABLE": len(controller.compiled().tables[0])}
    for module in (law, understeer, filter, lag, latency, delay, gain_ratio, tables):
        prefix = "SR_" + module.__name__.rsplit(".", 1)[-1].upper() + "_"
        for name, value in vars(module).items():
            if name.isupper() and not name.startswith("_") and isinstance(value, (int, float)) and not isinstance(value, bool):
                out[prefix + name] = value
    return out


def _sta_rate_tables(controller) -> dict[str, list[float]]:
    law = controller.compiled()  # after reset: the packed parameters, the initial state, the feed-forward tables of the FMU's path
    return {"PF_SR_PACKED": [float(x) for x in law.params], "PF_SR_STATE0": [float(x) for x in law.state],
            "PF_SR_TAB": [float(x) for x in law.tables[0]], "PF_SR_TAY": [float(x) for x in law.tables[1]]}


def _sta_rate_n_state() -> int:
    from pathfollow.controllers.sta_rate.law import N_STATE

    return N_STATE


_SMC_UNITS = ("m/s", "rad", "rad", "-")
C_LAWS: dict[str, CLaw] = {
    "stanley": CLaw("law_stanley.c", 0, (), ("rad", "rad", "-"), _stanley),
    "smc": CLaw("law_smc.c", 0, (), _SMC_UNITS, _smc),
    "sta": CLaw("law_sta.c", 1, (), ("m/s", "rad", "rad", "rad", "-"), _sta),
    "sta-literal": CLaw("law_sta.c", 1, (), ("m/s", "rad", "rad", "rad", "-"), _sta),
    "lqr": CLaw("law_lqr.c", 0, ("q_lateral", "q_lateral_rate", "q_heading", "q_heading_rate", "r_steer", "min_speed", "max_speed", "n_speeds"),
                ("rad", "rad", "-"), _lqr, _lqr_tables),
    "sta-rate": CLaw("law_sta_rate.c", _sta_rate_n_state(), ("*",),
                     ("m/s^2", "m/s", "rad/s", "rad/s", "rad/s", "-", "rad s^2/m", "-", "s"), _sta_rate, _sta_rate_tables,
                     ("sta_rate_estimators.c", "sta_rate_latency.c", "sta_rate_preview.c")),
}


def observer_constants(observer) -> dict[str, float]:
    """The sto observer's model factors (nominal car) and period, from its compiled form after ``reset``."""
    _update, params, _state, _sync = observer.compiled()  # n11, n12, b1, n21, n22, b2, k1, k2, gamma, min_speed, dt
    names = ("PF_STO_N11", "PF_STO_N12", "PF_STO_B1", "PF_STO_N21", "PF_STO_N22", "PF_STO_B2")
    return {name: float(params[i]) for i, name in enumerate(names)}


def c_literal(value: float) -> str:
    """An exact C literal of a Python number (hexadecimal for floats: every bit kept; ints as ints;
    math.h's INFINITY and NAN for the non-finite, e.g. sta-rate's 'no sample yet' time)."""
    if isinstance(value, int):
        return str(int(value))
    value = float(value)
    if math.isnan(value):
        return "(NAN)"
    if math.isinf(value):
        return "(INFINITY)" if value > 0 else "(-INFINITY)"
    return f"({value.hex()})"
