"""Correcting tracker readings from calibration samples (paper §3.3, §4.2–§4.4).

One interface (:class:`~arreg.calib.correction.base.CorrectionModel`), one file format
(:mod:`arreg.calib.correction.model_file`), several methods. Each method is one module that
registers its class with :func:`~arreg.calib.correction.base.register`; a new ``--method`` is
a new module in this package, found automatically.
"""
from arreg.calib.correction.base import CorrectionModel, build_model, method_names
from arreg.calib.correction.model_file import load_model, save_model

__all__ = ["CorrectionModel", "build_model", "method_names", "load_model", "save_model"]
