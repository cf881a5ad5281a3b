"""Named registries: controllers, plant models, scenarios, faults, observers, metrics.

A :class:`Registry` maps a name to a target: the object itself, or a lazy
``"module:attribute"`` string imported on first lookup (so listing names costs
no import; an attribute that is a dict is a module's table, and the entry of
the name is taken from it). Every registry has the same lookup (``registry[name]``) and the
same error: an unknown name is a
:class:`~pathfollow.errors.ValidationError` naming the field and listing the
known names. An ImportError of a registered module is never caught: a target
that fails to import is a broken installation, not an unavailable option.
"""

from __future__ import annotations

import importlib
from typing import Any, Generic, Iterator, Mapping, TypeVar

from pathfollow.errors import ValidationError, unknown_name

T = TypeVar("T")


class Registry(Mapping[str, T], Generic[T]):
    """Name -> object, with lazy ``"module:attribute"`` targets.

    ``field`` names what the name selects in error messages (``controller``,
    ``plant``, ``scenario``, ``--fault``...). Iteration yields the names in
    registration order; ``registry[name]`` resolves (and caches) the target.
    """

    def __init__(self, field: str, targets: Mapping[str, Any] | None = None, *, kind: str | None = None) -> None:
        self.field = field
        self.kind = kind or field
        self._targets: dict[str, Any] = {}
        self._resolved: dict[str, T] = {}
        for name, target in (targets or {}).items():
            self.register(name, target)

    def register(self, name: str, target: Any, *, replace: bool = False) -> Any:
        """Add ``name`` -> ``target`` (an object or ``"module:attribute"``); returns ``target``."""
        if not isinstance(name, str) or not name.strip():
            raise ValidationError(f"{self.kind} name", name, "must be a non-empty string")
        if name in self._targets and not replace:
            raise ValidationError(self.field, name, f"already registered ({self._describe(self._targets[name])}); pass replace=True to override")
        if isinstance(target, str) and ":" not in target:
            raise ValidationError(f"{self.kind} target", target, "a lazy target must be 'module:attribute'")
        self._targets[name] = target
        self._resolved.pop(name, None)
        return target

    def unregister(self, name: str) -> None:
        self._check(name)
        del self._targets[name]
        self._resolved.pop(name, None)

    def target(self, name: str) -> Any:
        """The registered target unresolved: the object or its ``"module:attribute"`` string."""
        self._check(name)
        return self._targets[name]

    def names(self) -> list[str]:
        return list(self._targets)

    def __getitem__(self, name: str) -> T:
        if isinstance(name, str) and name in self._resolved:
            return self._resolved[name]
        target = self.target(name)
        if isinstance(target, str):
            module, _, attr = target.partition(":")
            obj = getattr(importlib.import_module(module), attr)  # ImportError and AttributeError propagate
            if isinstance(obj, dict):  # a module's table of several entries: take this one's
                obj = obj[name]
        else:
            obj = target
        self._resolved[name] = obj
        return obj

    def __contains__(self, name: object) -> bool:
        return isinstance(name, str) and name in self._targets

    def __iter__(self) -> Iterator[str]:
        return iter(list(self._targets))

    def __len__(self) -> int:
        return len(self._targets)

    def __repr__(self) -> str:
        return f"Registry({self.field!r}, {self.names()!r})"

    def _check(self, name: Any) -> None:
        if not isinstance(name, str) or name not in self._targets:
            raise unknown_name(self.field, name, self.kind, self._targets)

    @staticmethod
    def _describe(target: Any) -> str:
        return target if isinstance(target, str) else f"{getattr(target, '__module__', '?')}:{getattr(target, '__qualname__', repr(target))}"
