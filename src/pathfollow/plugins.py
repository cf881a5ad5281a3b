"""Your own code on the command line: ``pathfollow --plugin my_controllers.py controllers``.

A plugin is a Python file or an importable module name; importing it runs its
``register_controller(...)`` (or ``register_metric``...) calls, so what it registers is
found by name by every command. Workers started by fork inherit it.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
from types import ModuleType

from pathfollow.errors import ValidationError


def load_plugin(spec: str) -> ModuleType:
    """Import ``spec``: a ``.py`` file (by path) or a module name."""
    if spec.endswith(".py") or "/" in spec or "\\" in spec:
        from pathfollow.io import check_input_file

        path = check_input_file("--plugin", spec)
        name = f"pathfollow_plugin_{path.stem}"
        if name in sys.modules and getattr(sys.modules[name], "__file__", None) == str(path.resolve()):
            return sys.modules[name]  # loaded once per process: its registrations are made already
        module_spec = importlib.util.spec_from_file_location(name, path.resolve())
        if module_spec is None or module_spec.loader is None:
            raise ValidationError("--plugin", spec, "cannot be imported as a Python file")
        module = importlib.util.module_from_spec(module_spec)
        sys.modules[name] = module  # picklable by reference in this process and forked workers
        try:
            module_spec.loader.exec_module(module)
        except Exception as exc:  # the plugin's own failure: exit 2 naming it, the error and where
            sys.modules.pop(name, None)
            raise _failed(spec, exc) from exc
        return module
    try:
        return importlib.import_module(spec)
    except ModuleNotFoundError as exc:
        if exc.name != spec.split(".")[0] and exc.name != spec:
            raise _failed(spec, exc) from exc  # the plugin itself failed to import something
        raise ValidationError("--plugin", spec, "no such module (give a .py file or an importable module name)") from None
    except Exception as exc:
        raise _failed(spec, exc) from exc


def _failed(spec: str, exc: Exception) -> ValidationError:
    """The plugin's import failed: its error and the line it came from (the innermost frame)."""
    import traceback

    frames = traceback.extract_tb(exc.__traceback__)
    where = f" at {frames[-1].filename}:{frames[-1].lineno}" if frames else ""
    return ValidationError("--plugin", spec, f"failed to import: {type(exc).__name__}: {exc}{where}")
