"""The report's targets table: each target by what it measures, our value, what is wanted."""
from __future__ import annotations

from arreg.app.report import html as h
from arreg.app.report.targets import MEASURES


def targets_section(targets: dict) -> str:
    if not targets:
        return h.missing("no targets could be checked (no calibration or pipeline results)")
    return h.table(["target", "metrics.json key", "ours", "wanted", ""],
                   [[MEASURES.get(k, k), k, t["value"], t["target"], h.verdict(t["met"])] for k, t in targets.items()])
