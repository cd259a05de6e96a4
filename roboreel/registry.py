"""A small name -> object registry whose errors list what exists."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Generic, TypeVar

T = TypeVar("T")


class UnknownNameError(KeyError):
    """Raised for a name that is not registered; the message lists the known names."""

    def __str__(self) -> str:  # KeyError quotes its argument; we want the plain sentence
        return str(self.args[0])


class Registry(Generic[T]):
    """Maps names to objects (classes, functions); unknown names fail with the list of known ones.

    Args:
        kind: what the registry holds, used in error messages ("task", "oracle", ...).
        hint: a sentence appended to the unknown-name error (how to add one).
    """

    def __init__(self, kind: str, hint: str = ""):
        self.kind = kind
        self.hint = hint
        self._items: dict[str, T] = {}

    def register(self, name: str) -> Callable[[T], T]:
        """Decorator registering the decorated object under `name`."""

        def deco(obj: T) -> T:
            if name in self._items and self._items[name] is not obj:
                raise ValueError(f"{self.kind} {name!r} is registered twice")
            self._items[name] = obj
            return obj

        return deco

    def get(self, name: str) -> T:
        """Return the object registered as `name`, or raise `UnknownNameError` listing all names."""
        if name not in self._items:
            known = ", ".join(sorted(self._items)) or "(none)"
            msg = f"unknown {self.kind} {name!r}; known {self.kind}s: {known}."
            raise UnknownNameError(f"{msg} {self.hint}".strip())
        return self._items[name]

    def names(self) -> list[str]:
        """All registered names, sorted."""
        return sorted(self._items)

    def __contains__(self, name: str) -> bool:
        return name in self._items

    def __iter__(self) -> Iterator[str]:
        return iter(self.names())
