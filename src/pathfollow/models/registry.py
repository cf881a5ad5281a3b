"""Registry of vehicle models by name. Modules are imported on first use only."""

from __future__ import annotations

import importlib

from pathfollow.errors import ValidationError
from pathfollow.models.base import VehicleModel

_MODELS: dict[str, str] = {
    "linear-single-track": "pathfollow.models.linear_single_track",
    "nonlinear-single-track": "pathfollow.models.nonlinear_single_track",
    "dual-track": "pathfollow.models.dual_track",
}

DEFAULT_PLANT = "dual-track"


def model_names() -> list[str]:
    return list(_MODELS)


def get_model(name: str) -> VehicleModel:
    try:
        module = _MODELS[name]
    except KeyError:
        raise ValidationError("plant", name, f"unknown model; known: {', '.join(_MODELS)}") from None
    return importlib.import_module(module).MODEL
