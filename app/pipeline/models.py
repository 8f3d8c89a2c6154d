"""The correction models of a run, by the names its variants use.

A name with a file is that model file (``arreg lut build``). In simulation a name without a
file gets a quick model of the method it names (or ``lut``) fitted on the simulated lab
around where the head goes (:meth:`~arreg.app.pipeline.sources.simulated.SimSource.quick_model`);
elsewhere it is an error, since a real lab's table must come from a real collection.
"""
from __future__ import annotations

from arreg.app.pipeline.config import PipelineConfig
from arreg.calib.correction import load_model, method_names
from arreg.calib.correction.base import CorrectionModel
from arreg.calib.errors import InputError


def load_models(config: PipelineConfig, source) -> dict[str, CorrectionModel]:
    """Every model of ``config.models``, loaded or (simulation) fitted; ``source`` is the run's."""
    from arreg.app.pipeline.sources.simulated import SimSource

    models = {}
    for name, path in config.models.items():
        if path:
            models[name] = load_model(path)
        elif isinstance(source, SimSource):
            models[name] = source.quick_model(name if name in method_names() else "lut")
        else:
            raise InputError(None, f"model {name!r}", "no model file given (put NAME.npz in --calib or use --model)")
    return models
