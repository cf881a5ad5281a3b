"""The score ``pathfollow tune`` minimises: IWPEI (eq. 50) on FIXED normalisers per scenario.

Within a ``compare`` the paper's normalisers E = max(|e_trc|, |e_yawrate|) and D = |delta_f|max
are the largest over the runs compared (docs/paper-notes.md 7), so a run's IWPEI moves with
the other runs. A tuner compares a trial with every other trial, so it needs normalisers that
no run can move. They are defined once per scenario, from its reference alone (docs/paper-notes.md 7.1):

    E = max(max_s |V(s) kappa(s)|, 0.05)        the peak reference yaw rate (rad/s, read as a plain number)
    D = max(max_s |delta_ref(s)|, 0.01 rad)     the peak eq. 8 steady-state steer of the design model

with V the scenario's speed profile, kappa its curvature and delta_ref = L kappa + K V^2 kappa
(eq. 8, nominal Table I car). The floors keep a straight road finite. A run that did not complete
(off-path, spun, diverged, timeout, an error) scores the worst case

    W = w1 (e_max + E)/E + w2 (e_max + E)/(2 E) + w3 delta_max/D

the IWPEI of a car sitting at the off-path limit e_max (``sim.max_lateral_error``) with a
yaw-rate error E and full lock delta_max for the whole manoeuvre; a completed run's score is
capped at W, so no failure ever scores better than a completed run.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Mapping

from pathfollow.experiments.case import Case, build_path_and_cones, fixed_norm_of
from pathfollow.metrics.iwpei import DEFAULT_WEIGHTS


@dataclasses.dataclass(frozen=True)
class FixedNorm:
    """The fixed normalisers of one scenario and its worst-case score."""

    scenario: str
    norm_error: float
    norm_steer: float
    worst: float

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


def fixed_normalisers(case: Case) -> FixedNorm:
    """E, D and W of the case's scenario (its path, speed profile and design car): see the module docstring."""
    norm_error, norm_steer = fixed_norm_of(build_path_and_cones(case)[0], case)  # the E and D of every run's iwpei_pct
    w1, w2, w3 = DEFAULT_WEIGHTS
    e_max = case.sim.max_lateral_error
    worst = w1 * (e_max + norm_error) / norm_error + w2 * (e_max + norm_error) / (2.0 * norm_error) + w3 * case.nominal_vehicle.max_steer_angle / norm_steer
    return FixedNorm(case.scenario or str(case.path_file), norm_error, norm_steer, worst)


def run_score(metrics: Mapping[str, Any] | None, norm: FixedNorm) -> tuple[float, float | None]:
    """(score, fixed-normaliser IWPEI) of one run's metrics; a failed or missing run scores ``norm.worst``."""
    from pathfollow.metrics.summary import renormalise

    if not metrics or metrics.get("status") != "completed":
        return norm.worst, None
    value = renormalise(dict(metrics), norm.norm_error, norm.norm_steer).get("iwpei")
    if value is None:
        return norm.worst, None
    return min(float(value), norm.worst), float(value)
