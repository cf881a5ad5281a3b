"""pathfollow: autonomous-vehicle path-following (lateral) control toolkit.

Layers (data flows one way): params and paths -> models -> controllers and
observers -> sim -> metrics -> experiments -> reports and cli.

The Python API is here, imported on first use (``import pathfollow`` stays cheap:
no numpy-heavy module, numba, casadi or pandas is loaded until a name is used)::

    import pathfollow as pf
    r = pf.run(scenario="dlc-120", controller="sta-rate")
    r.status, r.metrics, r.trace, r.plot("run.png")
"""

__version__ = "0.4.0"

# public name -> "module:attribute", resolved by __getattr__ on first use
_LAZY = {
    "run": "pathfollow.api:run",
    "compare": "pathfollow.api:compare",
    "sweep": "pathfollow.api:sweep",
    "make_case": "pathfollow.api:make_case",
    "RunResult": "pathfollow.api:RunResult",
    "CompareResult": "pathfollow.api:CompareResult",
    "Case": "pathfollow.experiments.case:Case",
    "Controller": "pathfollow.controllers.base:Controller",
    "Measurement": "pathfollow.controllers.base:Measurement",
    "ControlContext": "pathfollow.controllers.base:ControlContext",
    "clip_steer": "pathfollow.controllers.base:clip_steer",
    "Params": "pathfollow.params.base:Params",
    "param": "pathfollow.params.base:param",
    "register_controller": "pathfollow.controllers.registry:register_controller",
    "controller_names": "pathfollow.controllers.registry:controller_names",
    "ValidationError": "pathfollow.errors:ValidationError",
    "check_controller": "pathfollow.testing:check_controller",
}

__all__ = ["__version__", *_LAZY]


def __getattr__(name: str):
    target = _LAZY.get(name)
    if target is None:
        raise AttributeError(f"module 'pathfollow' has no attribute {name!r}")
    import importlib

    module, _, attr = target.partition(":")
    value = getattr(importlib.import_module(module), attr)
    globals()[name] = value  # later lookups skip __getattr__
    return value


def __dir__():
    return sorted(__all__)
