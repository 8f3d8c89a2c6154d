"""Before/after errors of a model file on the samples of an interchange CSV."""
from __future__ import annotations

import os
from dataclasses import dataclass

from arreg.calib.correction import load_model
from arreg.calib.correction.evaluate import evaluate
from arreg.calib.correction.provenance import receiver_serial_mismatch
from arreg.calib.readings_csv import read_readings
from arreg.calib.samples import summarize_samples

_STATS = ("mean", "median", "p95", "max")


@dataclass(frozen=True)
class ModelEvaluation:
    """:func:`arreg.calib.correction.evaluate.evaluate`'s result for one model on one CSV."""

    samples_csv: str
    result: dict  # evaluate()'s layout: position_mm / orientation_deg before/after, worse, counts
    warnings: tuple[str, ...] = ()

    def to_json(self) -> dict:
        """The JSON form (``arreg lut evaluate --json``)."""
        return self.result

    def lines(self) -> list[str]:
        """The table ``arreg lut evaluate`` prints."""
        r = self.result
        out = [f"{r['method']} ({r['error_frame']} error frame) on {self.samples_csv}: {r['evaluated']} samples "
               f"evaluated ({r['inside']} inside, {r['outside']} outside)",
               f"{'':16}" + "".join(f"{k:>9}" for k in _STATS)]
        for q, unit in (("position_mm", "mm"), ("orientation_deg", "deg")):
            for when in ("before", "after"):
                s = r[q][when]
                out.append(f"{q.split('_')[0][:3]} {unit:>3} {when:<7}" + "".join(f"{s[k]:9.2f}" for k in _STATS))
        w = r["worse"]
        out.append(f"made worse: position {w['position']}, orientation {w['orientation']}, both {w['both']}")
        b = r.get("bound")
        if b is None:
            out.append("no error bound (rebuild the model with 'arreg lut build' to get one)")
        else:
            bp, bo = b["position"], b["orientation"]
            quiet = f" over the {b['samples']} quiet samples" if "samples" in b else ""
            out.append(f"95 % bound{quiet}: coverage position {100 * bp['coverage']:.1f} %, orientation "
                       f"{100 * bo['coverage']:.1f} %; sharpness (median bound / median residual) "
                       f"{bp['sharpness']:.2f}, {bo['sharpness']:.2f}; Spearman {bp['spearman']:.2f}, "
                       f"{bo['spearman']:.2f}; median bound {bp['median_bound_mm']:.2f} mm, {bo['median_bound_deg']:.2f} deg")
        return out


def evaluate_csv(model_file: str | os.PathLike, samples_csv: str | os.PathLike,
                 include_outside: bool = False) -> ModelEvaluation:
    """Errors of the measured and the corrected poses against truth over the samples inside
    the model (all of them with ``include_outside``)."""
    model = load_model(model_file)
    readings = read_readings(samples_csv)
    warning = receiver_serial_mismatch(model.metadata, readings, samples_csv)
    result = evaluate(model, summarize_samples(readings, samples_csv), include_outside=include_outside)
    return ModelEvaluation(os.fspath(samples_csv), result, (warning,) if warning else ())
