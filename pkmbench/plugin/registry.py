"""Typed plugin registries filled from entry points on first lookup."""

from __future__ import annotations

import re
import threading
import traceback
from collections.abc import Iterator
from typing import Any, Generic, TypeVar

from ..errors import ConfigError, UnknownNameError
from .problem import Problem
from .solver import Solver

__all__ = ["Registry", "problems", "solvers", "valid_name", "get_problem", "get_solver", "shipped_packages"]

T = TypeVar("T")


def shipped_packages() -> frozenset[str]:
    """The top-level packages of pkmbench's own distribution: the core and its built-in plugins
    (read from the installed metadata, so the core names none of them; just ``pkmbench`` when the
    metadata is missing, e.g. a checkout on ``sys.path``)."""
    global _SHIPPED
    if _SHIPPED is None:
        import importlib.metadata as md

        try:
            names = {n for n, dists in md.packages_distributions().items() if "pkmbench" in dists}
        except Exception:  # noqa: BLE001 - broken metadata of another distribution
            names = set()
        _SHIPPED = frozenset(names | {"pkmbench"})
    return _SHIPPED


_SHIPPED: frozenset[str] | None = None

#: a plugin name: letters, digits and ``._+-``, starting with a letter or digit (safe in file names)
_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._+-]{0,63}")


def valid_name(name: str) -> bool:
    """Whether ``name`` may name a plugin (it is used in paths, tables and plots)."""
    return isinstance(name, str) and _NAME.fullmatch(name) is not None and ".." not in name


class Registry(Generic[T]):
    """A name -> plugin class mapping for one plugin kind.

    Entry points of ``group`` are discovered on the first lookup, and each one is
    imported only when it is asked for (or listed). A plugin that fails to import
    (an exception, or ``sys.exit()`` at import) is kept in `failures` with its error and
    never breaks the others.
    """

    def __init__(self, kind: str, group: str, base: type) -> None:
        self.kind = kind
        self.group = group
        self.base = base
        self._classes: dict[str, type[T]] = {}
        self._pending: dict[str, Any] = {}  # name -> importlib.metadata.EntryPoint
        self.failures: dict[str, str] = {}
        #: name -> "distribution==version" of the package whose entry point registered it
        self.dists: dict[str, str] = {}
        self._discovered = False
        # lookups may come from several threads (a Dask worker runs several tasks at once)
        self._lock = threading.RLock()

    # -- registration ------------------------------------------------------
    def register(self, cls: type[T] | None = None, *, name: str | None = None) -> Any:
        """Register a class (usable as a decorator); a duplicate name is refused."""

        def deco(c: type[T]) -> type[T]:
            key = name or getattr(c, "name", "")
            if not key:
                raise ValueError(f"{self.kind} class {c.__name__} has no name")
            if not valid_name(key):
                raise ValueError(f"{self.kind} name {key!r} is not accepted; expected letters, digits "
                                 "and ._+- (no '..'), starting with a letter or digit")
            if key in self._classes and self._classes[key] is not c:
                raise ValueError(f"{self.kind} {key!r} is already registered")
            if not (isinstance(c, type) and issubclass(c, self.base)):
                raise TypeError(f"{self.kind} {key!r} must subclass {self.base.__name__}")
            self._classes[key] = c
            self._pending.pop(key, None)
            return c

        return deco(cls) if cls is not None else deco

    def _discover(self) -> None:
        if self._discovered:
            return
        with self._lock:
            if self._discovered:
                return
            from importlib.metadata import entry_points  # lazily: costs ~10 ms

            for ep in entry_points(group=self.group):
                if ep.name not in self._classes and ep.name not in self._pending:
                    self._pending[ep.name] = ep
            self._discovered = True  # only once complete: other threads wait on the lock

    def _load(self, name: str) -> type[T] | None:
        with self._lock:
            return self._load_locked(name)

    def _load_locked(self, name: str) -> type[T] | None:
        ep = self._pending.pop(name, None)
        if ep is None:
            return self._classes.get(name)
        try:
            if not valid_name(name):
                raise ValueError(f"name {name!r} is not accepted; expected letters, digits and ._+- "
                                 "(no '..'), starting with a letter or digit")
            cls = ep.load()
            if not (isinstance(cls, type) and issubclass(cls, self.base)):
                raise TypeError(f"{ep.value} is not a {self.base.__name__} subclass")
            if getattr(cls, "name", None) != name:
                raise TypeError(f"{ep.value} has name {getattr(cls, 'name', None)!r}, not {name!r}")
        except (Exception, SystemExit) as e:  # a broken plugin is reported, never fatal
            if isinstance(e, SystemExit):  # even one that calls sys.exit() at import
                last = f"{ep.value} called sys.exit({e.code!r}) when imported"
            else:
                last = traceback.format_exception_only(type(e), e)[-1].strip()
            self.failures[name] = last
            return None
        self._classes[name] = cls
        dist = getattr(ep, "dist", None)
        if dist is not None:
            self.dists[name] = f"{dist.name}=={dist.version}"
        return cls

    def reset(self) -> None:
        """Forget entry-point discoveries (classes registered by hand are dropped too)."""
        with self._lock:
            self._classes.clear()
            self._pending.clear()
            self.failures.clear()
            self.dists.clear()
            self._discovered = False

    # -- lookup ------------------------------------------------------------
    def names(self) -> list[str]:
        """Every known name, including those not imported yet (but not failed ones)."""
        self._discover()
        return sorted((set(self._classes) | set(self._pending)) - set(self.failures))

    def get(self, name: str) -> type[T]:
        """The class registered as ``name``; `UnknownNameError` lists close matches."""
        self._discover()
        cls = self._load(name)
        if cls is not None:
            return cls
        if name in self.failures:
            raise ConfigError(f"{self.kind} {name!r} failed to load: {self.failures[name]}")
        raise UnknownNameError(self.kind, name, self.names())

    def load_all(self) -> dict[str, type[T]]:
        """Import every plugin; return the ones that loaded (failures go to `failures`)."""
        self._discover()
        for name in list(self._pending):
            self._load(name)
        return dict(sorted(self._classes.items()))

    def __contains__(self, name: object) -> bool:
        return isinstance(name, str) and name in self.names()

    def __iter__(self) -> Iterator[str]:
        return iter(self.names())


problems: Registry[Any] = Registry("problem", "pkmbench.problems", Problem)
solvers: Registry[Any] = Registry("solver", "pkmbench.solvers", Solver)


def get_problem(name: str, **params: Any) -> Problem:
    """Instantiate the problem registered as ``name`` with validated ``params``."""
    return problems.get(name)(**params)


def get_solver(name: str, **options: Any) -> Solver:
    """Instantiate the solver registered as ``name`` with validated ``options``."""
    return solvers.get(name)(**options)

