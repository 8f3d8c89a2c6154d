"""HTML sections about the tracker calibration: data views, correction results, methods table."""
from __future__ import annotations

from pathlib import Path

from arreg.app.report import figures
from arreg.app.report import html as h
from arreg.app.report.calibration import CalibrationData, dependent_samples, sample_errors
from arreg.app.report.paper import paper_value

STATS = ("mean", "median", "p95", "max")


def data_views(data: CalibrationData, metrics: dict, fig_dir: Path) -> str:
    """Figures 4-6 analogues and the table-resolution metric."""
    parts = []
    if data.training is None:
        return h.missing("no collection/samples.csv (the calibration samples)")
    c = metrics["collection"]
    parts.append(h.table(["", "samples", "rejected by the noise cut-offs"],
                         [["ours", c["samples"], c["rejected"]],
                          ["paper §4.1", c["paper"]["samples"], c["paper"]["rejected"]]]))
    parts.append(h.image(figures.error_vectors(data.training, fig_dir / "error_vectors.png"),
                         "Figure 5 analogue: the samples' position error vectors (true - measured), scaled x5"))
    parts.append(h.image(figures.noise_vs_distance(data.training, fig_dir / "noise_vs_distance.png"),
                         "Noise metric vs distance from the transmitter with the paper's cut-off (§3.2)"))
    ref = data.reference
    if ref is None or not hasattr(ref, "grid"):
        parts.append(h.missing("no correction/lut.npz: no table slices"))
        return "".join(parts)
    parts.append(h.image(figures.lut_slices(ref, fig_dir / "lut_slices.png"),
                         "Figure 6 analogue: the table's position correction on the y = 0 and x = 0 planes"))
    res = metrics.get("table_resolution", {})
    if "position_mm_mean" in res:
        parts.append(h.note("Table-resolution metric (§4.2): interpolated vs computed grid values."))
        parts.append(h.table(["", "position mm (mean)", "orientation deg (mean)", "grid points tested"],
                             [["ours", res["position_mm_mean"], res["orientation_deg_mean"], res["points"]],
                              ["paper", 4.7, 0.56, None]]))
    else:
        parts.append(h.missing(f"table-resolution metric: {res.get('unavailable', 'no table')}"))
    return "".join(parts)


def _before_after(result: dict, paper_key: str) -> str:
    rows = []
    for q, unit in (("position_mm", "mm"), ("orientation_deg", "deg")):
        for when in ("before", "after"):
            s = result[q][when]
            rows.append([f"{q.split('_')[0]} ({unit}) {when}", *(s[k] for k in STATS),
                         paper_value(f"{paper_key}.{q}.{when}.mean"), paper_value(f"{paper_key}.{q}.{when}.max")])
    return h.table(["", *STATS, "paper mean", "paper max"], rows)


def correction_results(data: CalibrationData, metrics: dict, fig_dir: Path) -> str:
    """§4.3 dependent check, §4.4 independent tests, §4.5 outdoors, Figure 11 analogue."""
    ref = data.reference
    if ref is None:
        return h.missing("no correction/lut.npz (the paper's table)")
    parts = []
    if "dependent" in metrics:
        d = metrics["dependent"]
        parts.append(h.note(f"Dependent sanity check (§4.3): the table's own {d['evaluated']} quiet samples inside "
                            f"it (paper: 5334)."))
        parts.append(_before_after(d, "dependent"))
        parts.append(h.image(figures.error_vs_distance(sample_errors(ref, dependent_samples(data)),
                                                       "dependent samples", fig_dir / "dependent_vs_distance.png"),
                             "Figure 7 analogue: error vs distance before and after correction (dependent)"))
    else:
        parts.append(h.missing("dependent check: no training samples inside the table"))
    if "calibration" in metrics:
        c = metrics["calibration"]
        r, w = c["reduction_percent"], c["worse"]
        parts.append(h.note(f"Independent test sets {', '.join(c['test_sets'])} (§4.4): {c['evaluated']} quiet "
                            f"samples inside the table (paper: 720). Mean error removed: position "
                            f"{r['position']:.1f} % (paper 78.6 %), orientation {r['orientation']:.1f} % "
                            f"(paper 40.1 %). Made worse: position {w['position']} (paper 23), orientation "
                            f"{w['orientation']} (paper 105), both {w['both']} (paper 1)."))
        parts.append(_before_after(c, "independent"))
        errors = sample_errors(ref, data.held_out())
        parts.append(h.image(figures.error_vs_distance(errors, "independent test sets", fig_dir / "test_vs_distance.png"),
                             "Figure 8 analogue: error vs distance before and after correction (independent)"))
        parts.append(h.image(figures.orientation_vs_angles(errors, fig_dir / "orientation_vs_angles.png"),
                             "Figure 11 analogue: orientation error over the measured azimuth and elevation "
                             "(test samples at many positions; the paper held the position fixed)"))
    else:
        parts.append(h.missing("independent test sets: no evaluation/test-*.csv"))
    if "outdoors" in metrics:
        o = metrics["outdoors"]
        rows = [[f"outdoors, < {o['range_m']:g} m, uncorrected ({o['samples']} samples; paper 87)",
                 o["position_mm"]["before"]["mean"], o["position_mm"]["before"]["max"],
                 o["orientation_deg"]["before"]["mean"], o["orientation_deg"]["before"]["max"], "9.1 / 17.8 mm, 2.3 / 4.4 deg"]]
        if "calibration" in metrics:
            a = metrics["calibration"]
            rows.append(["lab, LUT-corrected (independent)", a["position_mm"]["after"]["mean"],
                         a["position_mm"]["after"]["max"], a["orientation_deg"]["after"]["mean"],
                         a["orientation_deg"]["after"]["max"], "6.1 / 23.1 mm, 2.1 / 6.55 deg"])
        parts.append(h.note("Outdoors (§4.5). The paper: corrected readings in the lab are more accurate than "
                            "uncorrected readings outside."
                            + (f" Ours: {'yes' if o.get('corrected_lab_better_than_outdoors') else 'no'}."
                               if "corrected_lab_better_than_outdoors" in o else "")))
        parts.append(h.table(["", "pos mean mm", "pos max mm", "ori mean deg", "ori max deg", "paper (mean / max)"], rows))
    else:
        parts.append(h.missing("outdoors: no evaluation/outdoors.csv"))
    return "".join(parts)


def methods_table(metrics: dict) -> str:
    """Every correction method on the same held-out samples."""
    methods = metrics.get("methods")
    if not methods:
        return h.missing("no models in correction/ or no independent test sets")
    rows = []
    for name, m in methods.items():
        p, o, w = m["position_mm"], m["orientation_deg"], m["worse"]
        rows.append([name, p["after"]["mean"], p["after"]["median"], p["after"]["max"],
                     o["after"]["mean"], o["after"]["median"], o["after"]["max"],
                     m["reduction_percent"]["position"], m["reduction_percent"]["orientation"],
                     w["position"], w["orientation"]])
    first = next(iter(methods.values()))
    rows.append(["(uncorrected)", first["position_mm"]["before"]["mean"], first["position_mm"]["before"]["median"],
                 first["position_mm"]["before"]["max"], first["orientation_deg"]["before"]["mean"],
                 first["orientation_deg"]["before"]["median"], first["orientation_deg"]["before"]["max"],
                 None, None, None, None])
    rows.append(["paper's LUT", 6.1, None, 23.1, 2.1, None, 6.55, 78.6, 40.1, 23, 105])
    return (h.note(f"{first['evaluated']} held-out samples (pooled independent test sets, inside the LUT), "
                   "the same for every method.")
            + h.table(["method", "pos mean mm", "median", "max", "ori mean deg", "median", "max",
                       "pos removed %", "ori removed %", "pos worse", "ori worse"], rows))
