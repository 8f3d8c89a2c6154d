"""The report's orientation-dependence section: the paper's §4.7 experiment at several positions.

The demo's ``orientation`` step runs :func:`arreg.app.studies.orientation_dependence.fixed_position_study` on the
run's simulated lab and writes ``orientation/study.json`` with :func:`write_study`; the report
reads it back with :func:`load_study` (a malformed file is an InputError naming the field),
draws Figure 11 style maps for orientation *and* position error and the error against azimuth,
elevation and roll, and tabulates how much of what a position-only (3D) correction must leave
at each position a model of orientation explains.

``study.json`` (schema ``arreg.orientation-study/1``)::

    {"schema", "lab", "receiver_serial", "seed", "settings": {...},
     "angles_deg": [[azimuth, elevation, roll], ...],          # (K, 3) true orientations, degrees
     "positions": [{"stats": {...},                              # PositionStudy.stats
                    "position_error_mm": [...],                  # (K,)
                    "orientation_error_deg": [...]}, ...]}       # (K,)

Beside it the demo writes ``splits.json`` (:func:`splits_json_path`): ``{"seed", "splits": {split:
comparison}}`` as ``arreg orientation compare --json`` prints it (random and orientation split);
the section adds a small table of it when present.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from arreg.calib.errors import InputError
from arreg.app.studies import orientation_plots
from arreg.app.studies.orientation_dependence import PositionStudy
from arreg.app.report import html as h
from arreg.calib.json_output import write_json
from arreg.app.report.registration import load_json

STUDY_SCHEMA = "arreg.orientation-study/1"
ORIENTATION_AWARE_PREFIX = "orientation-"  # how the orientation-aware correction methods are named
ORIENTATION_AWARE_OTHERS = ("physics",)  # and the one that is not: the fitted measurement model
STAT_KEYS = ("position_m", "orientation_left_by_3d_deg", "position_left_by_3d_mm",
             "orientation_explained_by_orientation", "position_explained_by_orientation")


@dataclass
class OrientationStudy:
    """A study as read from ``study.json``: where it ran and one sweep per position."""

    lab: str
    receiver_serial: str
    seed: int | None
    settings: dict
    positions: list[PositionStudy]
    splits: dict | None = None  # splits.json beside study.json (None: not written)


def write_study(path: Path, lab, studies: list[PositionStudy], seed: int, settings: dict) -> Path:
    """Write ``studies`` (one orientation grid shared by every position) to ``path`` atomically."""
    write_json(path, {
        "schema": STUDY_SCHEMA, "lab": lab.name, "receiver_serial": lab.receiver_serial, "seed": int(seed),
        "settings": settings, "angles_deg": studies[0].angles_deg.tolist(),
        "positions": [{"stats": s.stats, "position_error_mm": s.position_error_mm.tolist(),
                       "orientation_error_deg": s.orientation_error_deg.tolist()} for s in studies]})
    return path


SPLIT_ROW_KEYS = ("evaluated", "position_mm", "position_vs_reference", "orientation_deg", "orientation_vs_reference")


def splits_json_path(study_json: Path) -> Path:
    """Where the demo writes the split comparison: ``splits.json`` beside ``study.json``."""
    return Path(study_json).parent / "splits.json"


def _load_splits(path: Path) -> dict | None:
    """``splits.json`` (None when absent); InputError naming the field when malformed."""
    if not path.is_file():
        return None
    data = load_json(path)
    splits = data.get("splits")
    if not isinstance(splits, dict) or not splits:
        raise InputError(path, "splits", "missing or empty (expected {split: comparison})")
    for name, c in splits.items():
        rows = c.get("methods") if isinstance(c, dict) else None
        if not isinstance(rows, list) or not rows or not all(
                isinstance(r, dict) and all(isinstance(r.get(k), (int, float)) for k in SPLIT_ROW_KEYS) for r in rows):
            raise InputError(path, f"splits.{name}.methods", f"expected rows with {', '.join(SPLIT_ROW_KEYS)}")
    return splits


def _array(path: Path, where: str, value, shape: tuple) -> np.ndarray:
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(path, where, "expected numbers") from None
    if a.shape != shape or not np.isfinite(a).all():
        want = " x ".join(map(str, shape))
        raise InputError(path, where, f"expected {want} finite numbers, got shape {' x '.join(map(str, a.shape))}")
    return a


def load_study(path: Path) -> OrientationStudy:
    """``study.json`` as written by :func:`write_study`; InputError naming the field when malformed."""
    data = load_json(path)
    if data.get("schema") != STUDY_SCHEMA:
        raise InputError(path, "schema", f"expected {STUDY_SCHEMA!r}, got {data.get('schema')!r}")
    raw = data.get("angles_deg")
    if not isinstance(raw, list) or not raw:
        raise InputError(path, "angles_deg", "missing or empty (expected [[azimuth, elevation, roll], ...])")
    angles = _array(path, "angles_deg", raw, (len(raw), 3))
    rows = data.get("positions")
    if not isinstance(rows, list) or not rows:
        raise InputError(path, "positions", "missing or empty")
    out = []
    for i, row in enumerate(rows):
        where = f"positions[{i}]"
        stats = row.get("stats") if isinstance(row, dict) else None
        if not isinstance(stats, dict) or any(k not in stats for k in STAT_KEYS):
            missing = [k for k in STAT_KEYS if not isinstance(stats, dict) or k not in stats]
            raise InputError(path, f"{where}.stats", f"missing {', '.join(missing)}")
        k = len(angles)
        out.append(PositionStudy(_array(path, f"{where}.stats.position_m", stats["position_m"], (3,)), angles,
                                 _array(path, f"{where}.position_error_mm", row.get("position_error_mm"), (k,)),
                                 _array(path, f"{where}.orientation_error_deg", row.get("orientation_error_deg"), (k,)),
                                 stats))
    seed = data.get("seed")
    return OrientationStudy(str(data.get("lab")), str(data.get("receiver_serial")),
                            seed if isinstance(seed, int) else None, data.get("settings") or {}, out,
                            _load_splits(splits_json_path(path)))


def _number(value) -> float | None:
    return float(value) if isinstance(value, (int, float)) and math.isfinite(value) else None


def orientation_metrics(study: OrientationStudy) -> dict:
    """The ``orientation`` entry of metrics.json (documented in :mod:`arreg.app.report.metrics`)."""
    positions = []
    for s in study.positions:
        st = s.stats
        positions.append({
            "position_m": s.position_m.tolist(), "orientations": len(s.angles_deg),
            "orientation_deg_mean": float(s.orientation_error_deg.mean()),
            "position_mm_mean": float(s.position_error_mm.mean()),
            "orientation_deg_rms_left_by_position_model": _number(st["orientation_left_by_3d_deg"]),
            "position_mm_rms_left_by_position_model": _number(st["position_left_by_3d_mm"]),
            "explained_fraction_orientation": _number(st["orientation_explained_by_orientation"]),
            "explained_fraction_position": _number(st["position_explained_by_orientation"])})
    out = {"lab": study.lab, "receiver_serial": study.receiver_serial, "seed": study.seed,
           "settings": study.settings, "positions": positions}
    if study.splits:
        out["splits"] = {name: {row["method"]: {k: _number(row[k]) for k in SPLIT_ROW_KEYS}
                                for row in c["methods"]} for name, c in study.splits.items()}
    return out


def _percent(fraction) -> float | None:
    return None if fraction is None else 100.0 * fraction


def aware_method_rows(metrics: dict) -> tuple[list[list], str | None]:
    """Orientation-aware methods against the paper's LUT on the held-out samples (the methods table)."""
    methods = metrics.get("methods") or {}
    aware = [m for m in methods if m.startswith(ORIENTATION_AWARE_PREFIX) or m in ORIENTATION_AWARE_OTHERS]
    if "lut" not in methods or not aware:
        have = ", ".join(methods) or "none"
        return [], f"no orientation-aware model (orientation-*) beside lut in correction/ (models scored: {have})"
    ref = methods["lut"]
    rows = []
    for name in ["lut", *aware]:
        m = methods[name]
        o, p = m["orientation_deg"]["after"]["mean"], m["position_mm"]["after"]["mean"]
        rows.append([name, o, o / ref["orientation_deg"]["after"]["mean"], o / m["orientation_deg"]["before"]["mean"],
                     p, p / ref["position_mm"]["after"]["mean"]])
    return rows, None


def split_parts(splits: dict) -> list[str]:
    """The random and the orientation split side by side: a note and one small table."""
    rows = []
    for name, c in splits.items():
        for r in c["methods"]:
            rows.append([name, r["method"], r["evaluated"], r["position_mm"], r["position_vs_reference"],
                         r["orientation_deg"], r["orientation_vs_reference"]])
    region = (splits.get("orientation") or {}).get("train_region") or {}
    test = (splits.get("orientation") or {}).get("test_region") or {}
    where = (f"trained within {region['radius_deg']:g}° of {region['region'].split(':')[0]}, tested at "
             f"{test['radius_deg']:g}° or more from it" if region and test else "")
    return [h.note("Each method on two splits of independent operator sessions (arreg orientation compare): "
                   "random — training and test orientations drawn alike — and orientation — "
                   f"{where or 'training and test orientation regions apart'}, so every test orientation is at "
                   "least 40° from every training one. 'x the table's' is the ratio to the 3D table (lut) on the same "
                   "test samples (issue 17 targets on the orientation split: position ≤ 0.5 x, orientation ≤ 0.3 x)."),
            h.table(["split", "method", "test samples", "position error, mean (mm)", "x the table's",
                     "orientation error, mean (deg)", "x the table's"], rows)]


def mapped_positions(positions: list[PositionStudy]) -> list[int]:
    """Which sweeps get a Figure 11 map: the first (the volume's centre in the demo), the nearest to
    and the farthest from the transmitter. Every sweep is in the table and the error-vs-angle plot;
    a map per position would triple the report's size for little more to see."""
    ranges = [float(np.linalg.norm(s.position_m)) for s in positions]
    return list(dict.fromkeys([0, int(np.argmin(ranges)), int(np.argmax(ranges))]))


def coil_triad_rotation_deg(lab_name: str) -> float | None:
    """The angle (deg) of the rotation in the simulated receiver's coil matrix (its polar factor):
    how far the coil triad sits turned in its housing; None for a lab not packaged with arreg."""
    from arreg.tracking.resources import lab_path
    from arreg.tracking.sim.lab import Lab

    try:
        coils = np.asarray(Lab.from_toml(lab_path(lab_name)).receiver.coil_matrix, float)
    except (OSError, ValueError, KeyError, InputError):
        return None
    u, _, vt = np.linalg.svd(coils)
    rotation = u @ vt
    return float(np.degrees(np.arccos(np.clip((np.trace(rotation) - 1) / 2, -1.0, 1.0))))


def left_by_3d_note(study: OrientationStudy, rows: list[dict]) -> str:
    """Why the orientation error a position-only table leaves is (nearly) the same at every position."""
    left = [p["orientation_deg_rms_left_by_position_model"] for p in rows]
    left = [v for v in left if v is not None]
    if len(left) < 2:
        return ""
    lo, hi = min(left), max(left)
    triad = coil_triad_rotation_deg(study.lab)
    spread = f"{lo:.2f}" if f"{lo:.2f}" == f"{hi:.2f}" else f"{lo:.2f}-{hi:.2f}"
    text = (f"The orientation error a position-only table leaves is {spread} deg RMS at every position. "
            if hi - lo < 0.1 * hi else f"The orientation error a position-only table leaves ranges {lo:.2f}-{hi:.2f} "
                                       "deg RMS over the positions. ")
    if hi - lo < 0.1 * hi:
        text += ("That is real, not a fault of the table: most of it is a fixed rotation of the receiver's coil triad "
                 "in its housing" + (f" ({triad:.2f} deg in {study.lab}'s receiver)" if triad is not None else "")
                 + ". A rotation fixed in the receiver's frame turns with the receiver in the transmitter's frame, so "
                   "over the same sweep of orientations it leaves the same RMS about its mean wherever the sweep is "
                   "made (a little less than the rotation itself, since the sweep does not cover every direction); "
                   "the field's distortion adds little to it. A table indexed by position cannot remove it; the "
                   "orientation-aware corrections can.")
    return h.note(text)


def orientation_section(study: OrientationStudy | None, metrics: dict, fig_dir: Path) -> str:
    """§4.7 at several positions: the table of explained variance, Figure 11 maps, error vs angles."""
    if study is None:
        return h.missing("no orientation/study.json (the §4.7 experiment at several positions; demo step "
                         "'orientation')")
    rows = [[i, np.round(p["position_m"], 2).tolist(), p["orientation_deg_mean"],
             p["orientation_deg_rms_left_by_position_model"], _percent(p["explained_fraction_orientation"]),
             p["position_mm_mean"], p["position_mm_rms_left_by_position_model"],
             _percent(p["explained_fraction_position"])] for i, p in enumerate(metrics["orientation"]["positions"])]
    n = len(study.positions[0].angles_deg)
    parts = [h.note(f"The paper's §4.7 experiment (one position, many orientations) on the simulated {study.lab} "
                    f"(receiver {study.receiver_serial}) at {len(study.positions)} positions, {n} true orientations "
                    "each (azimuth x elevation x roll grid), still samples with the lab's noise. At a fixed "
                    "position a position-indexed (3D) table can remove only the mean error: the RMS about that mean "
                    "is what it must leave. 'explained' is the share of that variance a ridge model linear in "
                    "orientation features explains on held-out orientations (cross-validated, so reading noise does "
                    "not count). The paper found orientation error depends on orientation and left open whether "
                    "position error does."),
             h.table(["#", "position (m)", "orientation error, mean (deg)",
                      "orientation error left by a position-only table (deg RMS)",
                      "of which explained by orientation (%)", "position error, mean (mm)",
                      "position error left by a position-only table (mm RMS)", "of which explained by orientation (%)"],
                     rows),
             left_by_3d_note(study, metrics["orientation"]["positions"])]
    method_rows, why_not = aware_method_rows(metrics)
    if method_rows:
        parts.append(h.note("Orientation-aware corrections on the same held-out samples as the methods table "
                            "(targets: orientation ≤ 0.5 x lut and ≤ 25 % of uncorrected; "
                            "position ≤ 0.6 x lut)."))
        parts.append(h.table(["method", "orientation error, mean (deg)", "x the table's", "x uncorrected",
                              "position error, mean (mm)", "x the table's"], method_rows))
    else:
        parts.append(h.missing(why_not))
    if study.splits:
        parts += split_parts(study.splits)
    for path in orientation_plots.plot_error_maps(study.positions, fig_dir, mapped_positions(study.positions)):
        i = int(path.stem.rsplit("_", 1)[1])
        parts.append(h.image(path, f"Figure 11 analogue at position {i} "
                                   f"{np.round(study.positions[i].position_m, 3).tolist()} m: orientation and "
                                   "position error over true azimuth and elevation, roll 0"))
    parts.append(h.image(orientation_plots.plot_error_vs_angles(study.positions, fig_dir),
                         "Orientation and position error against true azimuth, elevation and roll, every position "
                         "(positions numbered as in the table)"))
    return "".join(parts)
