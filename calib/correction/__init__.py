"""Correcting tracker readings from calibration samples (paper §3.3, §4.2–§4.4).

One interface (:class:`~arreg.calib.correction.base.CorrectionModel`), one file format
(:mod:`arreg.calib.correction.model_file`), several methods, each one module of this
package found by name through :mod:`arreg.calib.correction.registry`.

This file runs before any submodule, so it imports nothing: :func:`method_names` is
the registry's (no numpy), and the other names are imported on first use (PEP 562), which
keeps ``from arreg.calib.correction import method_names`` as light as a command's
``--help`` needs.
"""
from __future__ import annotations

import importlib

from arreg.calib.correction.registry import method_names

# re-exported name -> module of this package that defines it
_LAZY = {"CorrectionModel": "base", "build_model": "base", "load_model": "model_file", "save_model": "model_file"}

__all__ = ["CorrectionModel", "build_model", "method_names", "load_model", "save_model"]


def __getattr__(name: str):
    if name in _LAZY:
        value = getattr(importlib.import_module(f"{__name__}.{_LAZY[name]}"), name)
        globals()[name] = value  # later lookups skip this function
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
