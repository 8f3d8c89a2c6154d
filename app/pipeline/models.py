"""The correction models of a run, by the names its variants use.

``raw``, ``vision``, ``raw+vision`` and ``raw+pnp`` need no model, so a calibration folder
without a ``*.npz`` runs them; only a variant that names a model needs it. A name with a file is that
model file (``arreg lut build``). In simulation a name without a file gets a quick model of
the method it names (or ``lut``) fitted on the simulated lab around where the head goes
(:meth:`~arreg.app.pipeline.sources.simulated.SimSource.quick_model`); elsewhere it is an
error naming the variant and the calibration folder, since a real lab's table must come from
a real collection.
"""
from __future__ import annotations

from arreg.app.pipeline.config import PipelineConfig
from arreg.app.pipeline.variants import model_bases
from arreg.calib.correction import load_model, method_names
from arreg.calib.correction.base import CorrectionModel
from arreg.calib.errors import InputError


def load_models(config: PipelineConfig, source) -> dict[str, CorrectionModel]:
    """Every model of ``config.models`` with a file, loaded, and in simulation every one without,
    fitted (``source`` is the run's); outside simulation a name without a file is an error only
    when a variant uses it, naming that variant (and the calibration folder the run reads).

    A name the variants use that ``config.models`` does not have at all is left to the variants'
    check (it names the known ones), except from a calibration folder, where the error names
    the missing ``NAME.npz``."""
    from arreg.app.pipeline.sources.simulated import SimSource

    models = {}
    for name, path in config.models.items():
        if path:
            models[name] = load_model(path)
        elif isinstance(source, SimSource):
            models[name] = source.quick_model(name if name in method_names() else "lut")
    names = config.variant_names()
    calib = config.files.get("calib")
    for name in model_bases(names):
        if name in models:
            continue
        variant = next(v for v in names if v.partition("+")[0] == name)
        if calib is not None:
            raise InputError(calib, f"variant {variant!r}",
                             f"needs correction model {name!r}: no {name}.npz in this calibration folder "
                             f"(add it, give --model {name}=FILE, or run model-free variants: raw, vision, "
                             "raw+vision, raw+pnp)")
        if name in config.models:
            raise InputError(None, f"variant {variant!r}",
                             f"needs correction model {name!r}: no model file given (use --model {name}=FILE)")
    return models
