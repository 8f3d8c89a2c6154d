"""The correction methods by name: which module of this package holds each one.

Listing the names (``--method`` choices, built with the parser) must not import numpy,
scipy or numba, and using one method must not import the others: so the table below says
where each method lives, and :func:`method_class` imports only that module. The module's
class registers itself with :func:`register` when it is imported, which checks it against
the table (a test pins the two together: every registered class is in the table under its
``method`` name, and every entry names the module that registers it).

A method module that fails to import (a missing optional dependency, a broken install) is
named when its method is asked for; the other methods still work.

Adding a method: a module in this package whose :class:`CorrectionModel` subclass sets
``method`` and is decorated with :func:`register`, and a line in :data:`METHODS`.
"""
from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from arreg.calib.correction.base import CorrectionModel

PACKAGE = "arreg.calib.correction"

# method name -> module of this package that defines and registers it
METHODS = {
    "lut": "lut",
    "polynomial": "polynomial",
    "rbf-thin-plate": "rbf",
    "rbf-multiquadric": "rbf",
    "orientation-lut": "orientation_lut",
    "orientation-poly": "orientation_global",
    "physics": "physics",
}

_REGISTERED: dict[str, type["CorrectionModel"]] = {}


def method_names() -> list[str]:
    """Every method name, sorted; imports nothing."""
    return sorted(METHODS)


def register(cls: type["CorrectionModel"]) -> type["CorrectionModel"]:
    """Class decorator: the class serving its ``method`` name in :data:`METHODS`."""
    if not cls.method:
        raise ValueError(f"{cls.__name__} has no method name")
    expected = METHODS.get(cls.method)
    if expected is None or cls.__module__ != f"{PACKAGE}.{expected}":
        raise ValueError(f"{cls.__module__}.{cls.__name__} registers method {cls.method!r}, which "
                         f"{PACKAGE}.registry.METHODS " + (f"places in module {expected}" if expected else "does not list"))
    _REGISTERED[cls.method] = cls
    return cls


def method_class(name: str) -> type["CorrectionModel"]:
    """The class of method ``name``, importing its module (and only its module).

    Raises ValueError for a name not in the table, and for a method whose module fails to
    import, naming the module and why.
    """
    if name not in METHODS:
        raise ValueError(f"unknown correction method {name!r} (known: {', '.join(method_names())})")
    module = f"{PACKAGE}.{METHODS[name]}"
    try:
        importlib.import_module(module)
    except ImportError as exc:
        raise ValueError(f"correction method {name!r}: {module} failed to import "
                         f"({type(exc).__name__}: {exc})") from exc
    if name not in _REGISTERED:
        raise ValueError(f"correction method {name!r}: {module} does not register it")
    return _REGISTERED[name]
