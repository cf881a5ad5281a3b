"""Registry of vehicle models by name. Modules are imported on first use only.

Each target is a module's ``MODEL`` (a :class:`VehicleModel`); a user's own
model joins with ``MODELS.register(name, model)``.

Native models (``MODELS``) are compiled numba right-hand sides; the shared
conformance checks and every all-model test run over them (``model_names``).
External plants (``EXTERNAL_MODELS``, :mod:`pathfollow.models.external`) are
stepped in Python by the same simulator: ``commonroad-mb``, and any
``fmu:FILE.fmu`` (a co-simulation FMU, made on lookup). ``get_model`` finds all
of them; ``plant_names`` lists all.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from pathfollow.registry import Registry

if TYPE_CHECKING:  # an annotation only: naming the default plant (DEFAULT_PLANT) imports no numpy
    from pathfollow.models.base import VehicleModel

MODELS: Registry[VehicleModel] = Registry("plant", {
    "linear-single-track": "pathfollow.models.linear_single_track:MODEL",
    "nonlinear-single-track": "pathfollow.models.nonlinear_single_track:MODEL",
    "dual-track": "pathfollow.models.dual_track:MODEL",
    "kinematic-single-track": "pathfollow.models.kinematic_single_track:MODEL",
}, kind="model")

EXTERNAL_MODELS: Registry[Any] = Registry("plant", {
    "commonroad-mb": "pathfollow.models.commonroad_mb:MODELS",
    "commonroad-mb-vehicle1": "pathfollow.models.commonroad_mb:MODELS",
    "commonroad-mb-vehicle2": "pathfollow.models.commonroad_mb:MODELS",
    "commonroad-mb-vehicle3": "pathfollow.models.commonroad_mb:MODELS",
}, kind="external plant")

FMU_PREFIX = "fmu:"
DEFAULT_PLANT = "dual-track"


def model_names() -> list[str]:
    """The native (compiled) models."""
    return MODELS.names()


def plant_names() -> list[str]:
    """Every name ``--plant`` takes: native models, external plants and ``fmu:FILE.fmu``."""
    return MODELS.names() + EXTERNAL_MODELS.names() + [FMU_PREFIX + "FILE.fmu"]


def get_model(name: str):
    """The model or external plant of ``name``; an unknown name is a ValidationError listing the known ones."""
    if name in MODELS:
        return MODELS[name]
    if name in EXTERNAL_MODELS:
        return EXTERNAL_MODELS[name]
    if isinstance(name, str) and name.startswith(FMU_PREFIX):
        from pathfollow.models.fmu_plant import fmu_model

        return fmu_model(name[len(FMU_PREFIX):])
    from pathfollow.models.tyre_registry import is_plant_with_tyre, plant_with_tyre

    if is_plant_with_tyre(name):  # <plant>+<tyre model>: the plant compiled for another tyre model
        return plant_with_tyre(name)
    from pathfollow.errors import unknown_name

    raise unknown_name("plant", name, "model", plant_names())
