"""The reference path (with its speed profile) and the cones of a case.

A path file (CSV, or a CommonRoad scenario with ``lanelets``) goes through the default loader:
a smoothing fit within ``path_smoothing`` (None: a tolerance from the points' noise; 0: the
points as given; paper-notes 2.1). Its speeds: the file's column, or the constant ``speed``; a
``scenario.speed_kmh`` parameter replaces them by a constant, ``scenario.speed_scale`` multiplies
them (a sweep axis on a path file); ``speed_profile = "auto"`` then caps them by the lateral
acceleration and the acceleration/braking passes of :mod:`pathfollow.paths.speed_profile`. Every
user path is checked for what the car cannot follow (a warning naming the arc length).
"""

from __future__ import annotations

from typing import Any

from pathfollow.errors import ValidationError, unknown_name

KMH = 3.6
# scenario.* parameters that mean something on a path file (the built-in scenarios check their own)
PATH_PARAMS = {
    "speed_kmh": "constant speed (km/h) replacing the file's speeds, as --speed-kmh",
    "speed_scale": "factor on the path's speeds (the file's column, or the constant); --speed-profile auto still caps them",
}
PROFILES = ("auto",)


def check_path_params(case: Any) -> None:
    """``scenario.*`` parameters of a path-file case: unknown names are an error naming the known ones."""
    from pathfollow.params.base import positive

    for key, value in case.scenario_params.items():
        if key not in PATH_PARAMS:
            raise unknown_name(f"scenario.{key}", value, "parameter for a path file", PATH_PARAMS, sort=True, name=key)
        positive(f"scenario.{key}", value)


def check_profile_fields(case: Any) -> None:
    from pathfollow.params.base import positive

    if case.speed_profile is not None and case.speed_profile not in PROFILES:
        raise ValidationError("speed_profile", case.speed_profile, f"must be one of {', '.join(PROFILES)} or None (the path's own speeds)")
    for name in ("profile_lat_accel", "profile_accel", "profile_decel"):
        value = getattr(case, name)
        if value is not None:
            positive(name, value)
    if case.path_smoothing is not None:
        from pathfollow.params.base import finite

        if finite("path_smoothing", case.path_smoothing) < 0:
            raise ValidationError("path_smoothing", case.path_smoothing, "must be >= 0 m (0: the points as given)")


def lat_accel_of(case: Any) -> float:
    """The profile's lateral-acceleration cap: ``profile_lat_accel``, else half the design car's mu g."""
    from pathfollow.paths.speed_profile import DEFAULT_LAT_SHARE
    from pathfollow.units import GRAVITY

    return case.profile_lat_accel if case.profile_lat_accel is not None else DEFAULT_LAT_SHARE * case.nominal_vehicle.friction * GRAVITY


def build_path_and_cones(case: Any):
    """The reference path (with speed profile) and cones of a case."""
    from pathfollow.paths.reference_path import ReferencePath

    check_profile_fields(case)
    if case.lanelets and case.path_file is None:
        raise ValidationError("--lanelet", ",".join(map(str, case.lanelets)), "needs --path with a CommonRoad scenario XML")
    if case.path_file is not None:
        check_path_params(case)
        kmh = case.scenario_params.get("speed_kmh", None if case.speed is None else case.speed * KMH)
    if case.path_file is not None and (case.lanelets or str(case.path_file).lower().endswith(".xml")):
        from pathfollow.paths.commonroad import lanelet_path

        path = lanelet_path(case.path_file, case.lanelets, None if kmh is None else kmh / KMH, smoothing=case.path_smoothing)
        return _user_path(case, path), None
    if case.path_file is not None:
        path = ReferencePath.from_csv(case.path_file, kmh, smoothing=case.path_smoothing)
        cones = None
        if case.cones_file is not None:
            from pathfollow.scenarios.base import Cones

            cones = Cones.from_csv(case.cones_file)
        path = _user_path(case, path)
        return (path if cones is None else cones.on_path(path)), cones
    if case.cones_file is not None:
        raise ValidationError("cones_file", case.cones_file, "cones go with a path file; a scenario brings its own")
    if case.scenario is None:
        raise ValidationError("scenario", None, "give a scenario name or a path file")
    from pathfollow.scenarios.registry import get_scenario

    params = dict(case.scenario_params)
    if case.speed is not None:
        params.setdefault("speed_kmh", case.speed * KMH)
    scenario = get_scenario(case.scenario, **params)
    path = scenario.path
    if case.path_smoothing:  # a built-in path is smoothed only when asked (None and 0: as built)
        from pathfollow.paths.feasibility import smooth_path

        path = smooth_path(path, case.path_smoothing)
    if case.path_smoothing or case.speed_profile is not None:
        path = _user_path(case, path)
    return (path if scenario.cones is None else scenario.cones.on_path(path)), scenario.cones


def _user_path(case: Any, path):
    """A user's path with its speeds scaled and profiled as the case asks, and a warning where the car cannot follow it."""
    from pathfollow.paths.feasibility import warn_undrivable

    scale = case.scenario_params.get("speed_scale") if case.path_file is not None else None
    if scale is not None:
        from pathfollow.params.limits import MAX_SPEED, speed_kmh_text

        if float(path.speed.max()) * scale > MAX_SPEED:
            raise ValidationError("scenario.speed_scale", scale, f"takes the path to {float(path.speed.max()) * scale * KMH:.4g} km/h; speeds {speed_kmh_text()}")
        path = path.with_speed(path.speed * scale)
    if case.speed_profile == "auto":
        from pathfollow.paths.speed_profile import DEFAULT_ACCEL, DEFAULT_DECEL, profiled

        path = profiled(path, lat_accel=lat_accel_of(case), accel=case.profile_accel or DEFAULT_ACCEL, decel=case.profile_decel or DEFAULT_DECEL)
    warn_undrivable(path, case.vehicle)
    return path


def check_scenario_key(case: Any, key: str, value: Any) -> None:
    """``scenario.<key>`` names a parameter of the case's scenario, or of a path file (:data:`PATH_PARAMS`)."""
    if case.path_file is not None:
        if key not in PATH_PARAMS:
            raise unknown_name(f"scenario.{key}", value, "parameter for a path file", PATH_PARAMS, sort=True, name=key)
        return
    if case.scenario is None:
        return
    from pathfollow.scenarios.registry import SCENARIOS

    known = [p.name for p in SCENARIOS[case.scenario].parameters]
    if key not in known and key != "speed_kmh":  # speed_kmh on a scenario with its own profile: its builder says why not
        raise unknown_name(f"scenario.{key}", value, f"parameter of {case.scenario}", known, sort=True, name=key)
