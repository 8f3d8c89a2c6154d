"""The paper's published numbers (Livingston & State), printed beside ours.

Keys mirror ``metrics.json`` so a row can be looked up by the same path. Position in
millimetres, orientation in degrees, as the paper reports them.
"""
from __future__ import annotations

PAPER = {
    # §4.3, Figure 7: the table's own samples corrected (dependent sanity check).
    "dependent": {"position_mm": {"before": {"mean": 38.1, "max": 238.0}, "after": {"mean": 5.0, "max": 149.0}},
                  "orientation_deg": {"before": {"mean": 3.1, "max": 8.1}, "after": {"mean": 1.3, "max": 7.1}},
                  "samples": 5334},
    # §4.4, Figure 8: three independent test sets, 720 valid samples inside the table.
    "independent": {"position_mm": {"before": {"mean": 28.7, "max": 108.0}, "after": {"mean": 6.1, "max": 23.1}},
                    "orientation_deg": {"before": {"mean": 3.5, "max": 6.64}, "after": {"mean": 2.1, "max": 6.55}},
                    "samples": 720, "worse": {"position": 23, "orientation": 105, "both": 1},
                    "reduction_percent": {"position": 78.6, "orientation": 40.1}},
    # §4.5: outdoors, 87 samples within 1 m of the transmitter, uncorrected.
    "outdoors": {"position_mm": {"before": {"mean": 9.1, "max": 17.8}},
                 "orientation_deg": {"before": {"mean": 2.3, "max": 4.4}}, "samples": 87},
    # §4.2: table-resolution metric.
    "table_resolution": {"position_mm_mean": 4.7, "orientation_deg_mean": 0.56},
    # §4.1: noise cut-offs removed 1787 of 12801 samples.
    "collection": {"samples": 12801, "rejected": 1787},
    # §4.6 [Holloway95]: registration error per degree of orientation error at 500 mm.
    "holloway_mm_per_deg_at_500mm": 9.0,
}


def paper_value(path: str) -> float | None:
    """``paper_value("independent.position_mm.after.mean") -> 6.1``; None where the paper has no number."""
    node = PAPER
    for key in path.split("."):
        if not isinstance(node, dict) or key not in node:
            return None
        node = node[key]
    return node if isinstance(node, (int, float)) else None
