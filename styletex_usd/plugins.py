"""Plug-ins by name: texture fields and guidances register themselves; presets and options name them.

A plug-in class joins its registry with a decorator in its own module::

    @FIELDS.register("uv_pyramid")
    class UVPyramidField(TextureField): ...

and ``FIELDS.find("uv_pyramid")`` returns it. Each registry lists the modules that hold the built-in
plug-ins and imports them on its first lookup, so importing a registry costs nothing and a
plug-in's dependencies (torch, diffusers) load only once a run asks for a plug-in. A new field or
guidance is one decorated class plus its module's line in ``modules``; the preset schema's choices
must list the same names (``tests/test_layers_and_plugins.py`` checks it).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Generic, TypeVar

from .errors import UsageError

T = TypeVar("T", bound=type)


class Registry(Generic[T]):
    def __init__(self, kind: str, *, option: str, modules: tuple[str, ...] | dict[str, str]) -> None:
        self.kind = kind  # "field", "guidance": said in errors
        self.option = option  # how a user names one, e.g. "--guidance {name}" or 'preset [field] type "{name}"'
        # Where the built-in plug-ins live, in the order their names are listed; given as {name:
        # module}, a lookup of a built-in imports its own module only (the painter never loads torch).
        self._module_of = dict(modules) if isinstance(modules, dict) else {}
        self.modules = tuple(dict.fromkeys(self._module_of.values())) if self._module_of else tuple(modules)
        self._classes: dict[str, T] = {}
        self._loaded = False

    def register(self, name: str) -> Callable[[T], T]:
        """Class decorator: make the class findable as ``name`` (and set its ``name`` attribute)."""

        def decorate(cls: T) -> T:
            known = self._classes.get(name)
            if known is not None and known.__qualname__ != cls.__qualname__:
                raise RuntimeError(f"two {self.kind}s are registered as {name!r}: {known!r} and {cls!r}")
            cls.name = name
            self._classes[name] = cls
            return cls

        return decorate

    def find(self, name: str) -> T:
        """The class registered as ``name``; a UsageError naming the option and the choices if none."""
        if name not in self._classes and name in self._module_of:
            importlib.import_module(self._module_of[name])
        if name not in self._classes:
            self._load()
        cls = self._classes.get(name)
        if cls is None:
            where = self.option.format(name=name)
            raise UsageError(f"{where}: unknown {self.kind}; choose one of {', '.join(self.names())}.")
        return cls

    def names(self) -> list[str]:
        """Every registered name, built-ins first in the order of ``modules``."""
        self._load()
        # By the position of each class's module in ``modules``, not by registration order: a
        # plug-in module imported early (by a test, by a user) must not reorder the choices.
        rank = {module: i for i, module in enumerate(self.modules)}
        return sorted(self._classes, key=lambda name: rank.get(self._classes[name].__module__, len(rank)))

    def _load(self) -> None:
        if not self._loaded:
            self._loaded = True
            for module in self.modules:
                importlib.import_module(module)
