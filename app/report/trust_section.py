"""The report's "Trust" section: the demo model's 95 % error bound on held-out readings, the
drift check of the unchanged and the cart lab, the safe working volume and the distortion
flag's timeline (the demo's ``trust`` step, :mod:`arreg.app.demo.trust`; files in ``trust/``).

:func:`load_trust` reads what is there, :func:`trust_metrics` gives ``metrics["trust"]``,
:func:`trust_section` the HTML; each part whose file is absent says so.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from arreg.app.pipeline.frames_csv import FrameTable, read_frames
from arreg.app.report import html as h
from arreg.app.report.layout import RunLayout
from arreg.app.report.registration import load_json
from arreg.app.report.trust_plots import coverage_plot, distortion_timeline, flagged_mask

TIMELINE_COLUMNS = ("distortion_disagreement_mm", "distortion_threshold_mm", "distortion_true_error_mm")


@dataclass
class TrustInputs:
    """The trust step's files that exist (None for the others) and their paths for provenance."""

    coverage: dict | None = None
    drift: dict | None = None
    volume: dict | None = None
    volume_png: Path | None = None
    distortion: dict | None = None  # the flag run's registration.json
    frames: FrameTable | None = None  # its one variant's rows
    commands: list[str] = field(default_factory=list)  # the arreg command lines that make the same files
    inputs: list[Path] = field(default_factory=list)


def load_trust(layout: RunLayout) -> TrustInputs:
    out = TrustInputs()
    for name, path in (("coverage", layout.coverage_json), ("drift", layout.drift_json),
                       ("volume", layout.volume_json), ("distortion", layout.distortion_json)):
        if path.is_file():
            setattr(out, name, load_json(path))
            out.inputs.append(path)
    flag_provenance = layout.distortion / "provenance.json"
    if flag_provenance.is_file():
        out.inputs.append(flag_provenance)
    for d in (out.coverage, out.drift, out.volume, load_json(flag_provenance) if flag_provenance.is_file() else None):
        if d is not None:
            out.commands += list(d.get("provenance", d).get("commands", []))
    if layout.volume_png.is_file():
        out.volume_png = layout.volume_png
        out.inputs.append(layout.volume_png)
    if layout.distortion_frames_csv.is_file():
        tables = read_frames(layout.distortion_frames_csv)
        out.frames = next(iter(tables.values()), None)
        out.inputs.append(layout.distortion_frames_csv)
    return out


_DRIFT_KEYS = ("verdict", "expected", "samples", "used", "noisy", "outside", "mean_statistic", "mean_threshold",
               "exceedances", "exceedance_threshold", "max_statistic", "max_threshold", "mean_residual_m", "reasons",
               "error")


def trust_metrics(t: TrustInputs) -> dict:
    """``metrics["trust"]``: ``coverage`` (pooled and per set), ``drift`` (per lab), ``volume``
    (regions), ``distortion_flag`` (the flag run's own record); only the parts that exist."""
    out = {}
    if t.coverage is not None:
        out["coverage"] = {"method": t.coverage.get("method"), "pooled": t.coverage["pooled"],
                           "sets": {n: r.get("bound") for n, r in t.coverage.get("sets", {}).items()}}
    if t.drift is not None:
        out["drift"] = {lab: {k: c.get(k) for k in _DRIFT_KEYS} for lab, c in t.drift["checks"].items()}
    if t.volume is not None:
        out["volume"] = {k: t.volume.get(k) for k in ("method", "orientation", "spacing_m", "shape",
                                                       "calibrated_voxels", "calibrated_litres", "median_bound_m",
                                                       "regions")}
    if t.distortion is not None and isinstance(t.distortion.get("distortion_flag"), dict):
        out["distortion_flag"] = {**t.distortion["distortion_flag"], "lab": t.distortion.get("config", {}).get("lab"),
                                  "n_frames": t.distortion.get("n_frames"), "size": t.distortion.get("size")}
    return out


def _pct(v) -> str:
    return "—" if v is None else f"{100 * v:.1f} %"


def _num(v, digits: int = 2) -> str:
    return "—" if v is None else f"{v:.{digits}f}"


def _coverage_part(coverage: dict | None, fig_dir: Path) -> str:
    if coverage is None:
        return h.missing("no trust/coverage.json (the demo's trust step: the 95 % bound on the held-out sets)")
    p, o = coverage["pooled"]["position"], coverage["pooled"]["orientation"]
    caption = (f"{coverage.get('method')} model, {p['readings']} held-out readings: position coverage "
               f"{_pct(p['coverage'])} (target 93-97 %), sharpness {_num(p['sharpness'])} (median bound / median "
               f"residual, target <= 2), Spearman {_num(p['spearman'])}; orientation coverage {_pct(o['coverage'])}, "
               f"sharpness {_num(o['sharpness'])}. Points above the line are covered by their bound.")
    rows = [[name, _pct(b["position"]["coverage"]), _num(b["position"]["sharpness"]), _num(b["position"]["spearman"]),
             _num(b["position"]["median_bound_mm"]), _pct(b["orientation"]["coverage"]),
             _num(b["orientation"]["sharpness"]), _num(b["orientation"]["median_bound_deg"])]
            for name, r in coverage["sets"].items() if (b := r.get("bound"))]
    rows.append(["pooled", _pct(p["coverage"]), _num(p["sharpness"]), _num(p["spearman"]), _num(p["median_bound_mm"]),
                 _pct(o["coverage"]), _num(o["sharpness"]), _num(o["median_bound_deg"])])
    return ("<h3>The 95 % error bound on held-out readings</h3>"
            + h.image(coverage_plot(coverage["readings"], fig_dir / "trust_coverage.png"), caption)
            + h.table(["test set", "position coverage", "position sharpness", "position Spearman",
                       "median position bound (mm)", "orientation coverage", "orientation sharpness",
                       "median orientation bound (deg)"], rows))


def _drift_part(drift: dict | None) -> str:
    if drift is None:
        return h.missing("no trust/drift.json (the drift check on fresh sessions)")
    rows = []
    for lab, c in drift["checks"].items():
        if c.get("verdict") is None:
            rows.append([lab, c["expected"], "not checked", h.Raw(f"<i>{h.esc(c.get('error'))}</i>"), *["—"] * 7])
            continue
        mm = [f"{1000 * v:.2f}" for v in c["mean_residual_m"]]
        rows.append([lab, c["expected"], h.Raw(f"<b>{h.esc(c['verdict'])}</b>"), f"{c['used']} of {c['samples']}",
                     f"{c['mean_statistic']:.2f}", f"{c['mean_threshold']:.2f}", str(c["exceedances"]),
                     str(c["exceedance_threshold"]), _maybe(c.get("max_statistic")), _maybe(c.get("max_threshold")),
                     f"({', '.join(mm)})"])
    return ("<h3>Drift check (arreg lut check)</h3>"
            + h.note(f"A fresh session of {drift['samples']} samples from each lab (the same seed, so the same "
                     "operator poses), the quiet readings inside the table checked against the model: it says "
                     "recalibrate when the mean bound-normalised residual (Hotelling T), the count of readings beyond "
                     "their 95 % bound or the largest residual over its bound's scale reaches its threshold "
                     "(false-alarm rate <= 5 %).")
            + h.table(["lab", "expected", "verdict", "readings used", "mean statistic T", "T threshold",
                       "beyond their bound", "count threshold", "largest residual / scale", "its threshold",
                       "mean residual (mm)"], rows))


def _maybe(value) -> str:
    """A statistic a drift.json of an older run may lack."""
    return "—" if value is None else f"{value:.2f}"


def _volume_part(volume: dict | None, png: Path | None) -> str:
    if volume is None:
        return h.missing("no trust/volume.json (the safe working volume, arreg lut volume)")
    rows = []
    for r in volume["regions"]:
        lo, hi = r.get("bbox_min_m"), r.get("bbox_max_m")
        box = "—" if lo is None else " × ".join(f"{1000 * a:.0f}..{1000 * b:.0f}" for a, b in zip(lo, hi))
        rows.append([f"< {1000 * r['threshold_m']:g} mm", str(r["voxels"]), f"{r['litres']:.1f}",
                     _pct(r["fraction_of_calibrated"]), box])
    s = volume.get("slice", {})
    parts = ["<h3>Safe working volume</h3>",
             h.note(f"The {volume.get('method')} model's 95 % position bound on a {1000 * volume['spacing_m']:g} mm grid "
                    f"in the transmitter frame ({volume.get('orientation')} over the calibration orientations); "
                    f"{volume['calibrated_litres']:.1f} l inside the calibrated data. trust/volume.nrrd opens in "
                    "3D Slicer (millimetres, transmitter axes = RAS).")]
    if png is not None:
        parts.append(h.image(png, f"axial slice z = {1000 * s.get('z_m', float('nan')):.0f} mm (transmitter z down): "
                                  "the bound with the 1, 2 and 5 mm contours; grey outside the calibrated data"))
    else:
        parts.append(h.missing("no trust/volume_slice.png"))
    parts.append(h.table(["bound", "voxels", "litres", "of the calibrated volume", "box x × y × z (mm)"], rows))
    return "".join(parts)


def _distortion_part(run: dict | None, frames: FrameTable | None, fig_dir: Path) -> str:
    if run is None or not isinstance(run.get("distortion_flag"), dict):
        return h.missing("no trust/distortion/registration.json with a distortion_flag (the flag's run)")
    d = run["distortion_flag"]
    t = d.get("truth") or {}
    parts = ["<h3>Dynamic-distortion flag</h3>",
             h.note(f"The see-through pipeline in {run.get('config', {}).get('lab')} ({run.get('n_frames')} frames, "
                    f"{'x'.join(map(str, run.get('size', [])))}, the {d.get('model')} model only): a frame is flagged "
                    f"when {d.get('rule')}. Against the truth, a frame is bad when its corrected reading's true error "
                    "exceeds 5 mm (targets: sensitivity and specificity >= 90 %, at most one frame late)."),
             h.table(["frames tested", "flagged", "bad (> 5 mm)", "good", "sensitivity", "specificity",
                      "crossings", "late crossings", "most frames late"],
                     [[str(d.get("frames_tested")), str(d.get("frames_flagged")), str(t.get("frames_bad", "—")),
                       str(t.get("frames_good", "—")), _pct(t.get("sensitivity")), _pct(t.get("specificity")),
                       str(t.get("crossings", "—")), str(t.get("crossings_late", "—")),
                       str(t.get("frames_late_max", "—"))]])]
    if frames is None:
        parts.append(h.missing("no trust/distortion/registration_frames.csv (the per-frame timeline)"))
    elif not all(c in frames.columns for c in TIMELINE_COLUMNS):
        parts.append(h.missing("the flag run's registration_frames.csv has no per-frame distortion columns "
                               "(written before they were recorded)"))
    else:
        caption = (f"Per frame: the true error, the disagreement and its threshold; {int(flagged_mask(frames).sum())} "
                   "flagged frames shaded")
        parts.append(h.image(distortion_timeline(frames, fig_dir / "trust_distortion.png"), caption))
    return "".join(parts)


def trust_section(t: TrustInputs, fig_dir: Path) -> str:
    parts = [_coverage_part(t.coverage, fig_dir), _drift_part(t.drift), _volume_part(t.volume, t.volume_png),
             _distortion_part(t.distortion, t.frames, fig_dir)]
    if t.commands:
        parts.append("<h3>Commands that make the same files</h3>" + h.preformatted("\n".join(t.commands)))
    return "".join(parts)
