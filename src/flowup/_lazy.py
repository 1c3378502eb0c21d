"""Lazy re-exports of a stage package (PEP 562), as ``lazy_loader.attach`` does.

A stage package re-exports the public names of its submodules. Imported eagerly, that
makes ``import flowup.flow.io`` (a reader of flow artifacts) import the whole solver,
scipy.sparse and pyamg too, and ``flowup.fit.units`` scipy.stats and pandas: about a
second of every workflow job that only reads an artifact. With :func:`attach` a name is
imported from its submodule on first access, so ``from flowup.flow import solve_stokes``
works as before and costs the same, while a job pays only for what it uses.
"""

from __future__ import annotations

import importlib
import pkgutil
import sys
from collections.abc import Callable, Mapping, Sequence
from typing import Any


def attach(package: str, exports: Mapping[str, Sequence[str]]
           ) -> tuple[Callable[[str], Any], Callable[[], list[str]], list[str]]:
    """``__getattr__``, ``__dir__`` and ``__all__`` of ``package``.

    ``exports`` maps a module (absolute name) to the names it provides. An unknown name
    that is a submodule of ``package`` is imported as such; any other raises
    AttributeError, as for an eager package. No exported name may be a submodule's name:
    importing that submodule would bind the module over it.

    >>> getattr_, dir_, all_ = attach("flowup.fit", {"flowup.fit.units": ["SI_UNITS"]})
    >>> all_
    ['SI_UNITS']
    >>> getattr_("SI_UNITS")
    'm^2/(Pa s)'
    >>> getattr_("no_such_name")
    Traceback (most recent call last):
    ...
    AttributeError: module 'flowup.fit' has no attribute 'no_such_name'
    """
    where = {name: module for module, names in exports.items() for name in names}
    submodules = {m.name for m in pkgutil.iter_modules(sys.modules[package].__path__)}
    if clash := sorted(submodules & set(where)):
        raise ValueError(f"{package}: exported names {clash} are also submodules")

    def __getattr__(name: str) -> Any:
        if name in submodules:
            return importlib.import_module(f"{package}.{name}")
        if name not in where:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(where[name]), name)
        setattr(sys.modules[package], name, value)  # later look-ups skip __getattr__
        return value

    def __dir__() -> list[str]:
        return sorted(set(vars(sys.modules[package])) | set(where))

    return __getattr__, __dir__, list(where)
