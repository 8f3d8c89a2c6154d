import importlib
import inspect
import pkgutil
import subprocess
import sys

import pytest

import arreg.calib.correction as package
from arreg.calib.correction import registry
from arreg.calib.correction.base import CorrectionModel

HEAVY = ("numpy", "scipy", "numba")


def _methods_defined_in_modules() -> dict[str, str]:
    """``{method: module}`` for every class of the package that names a method of its own."""
    found = {}
    for info in pkgutil.iter_modules(package.__path__):
        module = importlib.import_module(f"{package.__name__}.{info.name}")
        for cls in vars(module).values():
            if (inspect.isclass(cls) and issubclass(cls, CorrectionModel) and cls.__module__ == module.__name__
                    and cls.__dict__.get("method")):
                assert cls.method not in found, f"{cls.method} defined twice"
                found[cls.method] = info.name
                assert registry.method_class(cls.method) is cls, f"{cls.__name__} is not registered"
    return found


def test_table_names_every_method_module_and_nothing_else():
    assert _methods_defined_in_modules() == registry.METHODS


def test_register_refuses_a_method_the_table_does_not_place_there():
    class Stray(CorrectionModel):
        method = "lut"

    with pytest.raises(ValueError, match="places in module lut"):
        registry.register(Stray)
    Stray.method = "spline"
    with pytest.raises(ValueError, match="does not list"):
        registry.register(Stray)


def test_a_method_that_fails_to_import_is_named_and_the_others_still_work(monkeypatch):
    # rbf.py imported afresh while its dependency is missing (None in sys.modules makes that import fail)
    monkeypatch.delitem(sys.modules, f"{package.__name__}.rbf", raising=False)
    monkeypatch.setitem(sys.modules, "scipy.interpolate", None)
    with pytest.raises(ValueError, match=r"'rbf-thin-plate'.*correction\.rbf failed to import .*scipy\.interpolate"):
        registry.method_class("rbf-thin-plate")
    assert registry.method_class("polynomial").method == "polynomial"
    assert "rbf-thin-plate" in registry.method_names()


def test_unknown_method_lists_the_known_ones():
    with pytest.raises(ValueError, match=r"unknown correction method 'spline' \(known: lut, "):
        registry.method_class("spline")


def _modules_after(code: str) -> list[str]:
    out = subprocess.run([sys.executable, "-c", f"{code}\nimport sys\nprint(' '.join(sorted(sys.modules)))"],
                         capture_output=True, text=True, check=True).stdout.split()
    return out


def test_listing_the_names_and_the_configure_time_constants_imports_nothing_heavy():
    modules = _modules_after("from arreg.calib.correction import method_names; method_names()\n"
                             "from arreg.calib.correction.error_frame import ERROR_FRAMES, DEFAULT_ERROR_FRAME\n"
                             "from arreg.calib.noise_cutoffs import MAX_NOISE_POS_M")
    assert not [m for m in HEAVY if m in modules]


def test_one_method_imports_its_own_module_only():
    modules = _modules_after("from arreg.calib.correction.registry import method_class; method_class('polynomial')")
    methods = {f"arreg.calib.correction.{m}" for m in registry.METHODS.values()}
    assert methods & set(modules) == {"arreg.calib.correction.polynomial"}
    assert "numba" not in modules
