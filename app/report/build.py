"""``build_report(run_dir)``: read a run directory, write ``report.html`` and ``metrics.json``.

The run directory layout is :mod:`arreg.app.demo`'s (and :class:`arreg.app.report.layout.RunLayout`'s).
A step whose files are absent gives a section saying so (and an entry in
``metrics["missing"]``); a file that exists but is malformed raises InputError and
nothing is written.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

from arreg.calib.atomic_write import atomic_write
from arreg.calib.errors import InputError
from arreg.app.progress import progress
from arreg.app.report import html as h
from arreg.app.report.abstract import abstract
from arreg.app.report.calibration import calibration_metrics, load_calibration
from arreg.app.report.calibration_sections import correction_results, data_views, methods_table
from arreg.app.report.layout import RunLayout
from arreg.app.report.metrics import get, write_metrics
from arreg.app.report.orientation import load_study, orientation_metrics, orientation_section
from arreg.app.report.camera_section import camera_section
from arreg.app.report.loop_section import loop_section
from arreg.app.report.provenance_section import provenance_section
from arreg.app.report.registration_section import registration_section
from arreg.app.report.targets_section import targets_section
from arreg.app.report.trust_section import load_trust, trust_metrics, trust_section
from arreg.app.report.provenance import provenance
from arreg.app.pipeline.frames_csv import read_frames
from arreg.app.report.registration import load_json, load_summary, pipeline_metrics, registration_metrics
from arreg.app.report.targets import check_targets


@dataclass(frozen=True)
class Report:
    """The files written and the metrics they hold (``metrics.json``'s content)."""

    html_path: Path
    metrics_path: Path
    metrics: dict

    def to_json(self) -> dict:
        """The JSON form (``arreg report --json``): the paths, the targets and the missing sections."""
        return {"report": str(self.html_path), "metrics": str(self.metrics_path),
                "targets": self.metrics["targets"], "missing": self.metrics["missing"]}

    def lines(self) -> list[str]:
        """The summary ``arreg report`` prints: headline errors, misregistration, faults, targets."""
        m = self.metrics
        out = []
        for label, key in (("position mm, independent, before/after (mean)", "calibration.position_mm"),
                           ("orientation deg, independent, before/after (mean)", "calibration.orientation_deg")):
            node = get(m, key)
            if node:
                out.append(f"{label}: {node['before']['mean']:.2f} -> {node['after']['mean']:.2f}")
        for name, v in m.get("registration", {}).items():
            median = v.get("pixels", {}).get("median")
            out.append(f"registration {name:<24} median " + ("—" if median is None else f"{median:8.2f} px"))
        faults = get(m, "pipeline.faults")
        if faults:
            kinds = ", ".join(f"{k} {n}" for k, n in faults["frames_flagged"].items() if n)
            out.append(f"pipeline faults: {faults['frames_in']} frames in, {faults['frames_clean']} clean"
                       + (f"; flagged: {kinds}" if kinds else ""))
        for name, t in m["targets"].items():
            value = f"{t['value']:.2f}" if isinstance(t["value"], float) else t["value"]
            if t.get("load") is not None:
                value = f"{value} (1-minute load {t['load']:.2f})"
            out.append(f"target {name}: {value} (wanted {t['target']}) {_verdict(t)}")
        out += [f"missing {name}: {reason}" for name, reason in m["missing"].items()]
        out.append(f"report: {self.html_path}\nmetrics: {self.metrics_path}")
        return out


def _verdict(target: dict) -> str:
    """``met``, ``NOT met`` or the target's own ``not judged: ...`` (a run before verdicts: from ``met``)."""
    if target.get("met") is None:
        return target.get("verdict", "not judged")
    return "met" if target["met"] else "NOT met"


def _optional_json(path: Path, inputs: list[Path]) -> dict | None:
    if not path.is_file():
        return None
    inputs.append(path)
    return load_json(path)


def build_report(run_dir: str | os.PathLike, show_progress: bool = False) -> Report:
    """Compute every metric from the run's files, draw the figures, write the report."""
    layout = RunLayout.at(run_dir)
    if not layout.root.is_dir():
        raise InputError(run_dir, None, "not a run directory (no such folder)")
    with progress(disable=not show_progress) as bar:
        task = bar.add_task("report", total=6, status="loading calibration data", unit="steps")
        data = load_calibration(layout)
        inputs = list(data.inputs)
        config = load_json(layout.demo_json) if layout.demo_json.is_file() else None  # settings, not data: not hashed
        loop = _optional_json(layout.loop_json, inputs)
        intrinsics = _optional_json(layout.intrinsics_json, inputs)
        head_camera = _optional_json(layout.head_camera_json, inputs)
        summary = load_summary(layout.registration_json) if layout.registration_json.is_file() else None
        frames = read_frames(layout.registration_frames_csv) if layout.registration_frames_csv.is_file() else None
        study = load_study(layout.orientation_study_json) if layout.orientation_study_json.is_file() else None
        stills = sorted(layout.stills.glob("*.png")) if layout.stills.is_dir() else []
        inputs += [p for p in (layout.orientation_study_json, layout.registration_json,
                               layout.registration_frames_csv) if p.is_file()] + stills
        trust = load_trust(layout)
        inputs += trust.inputs

        bar.update(task, advance=1, status="scoring corrections")
        metrics = calibration_metrics(data)
        for key, value in (("loop", loop), ("intrinsics", intrinsics), ("head_camera", head_camera)):
            if value is not None:
                metrics[key] = value
        if study is not None:
            metrics["orientation"] = orientation_metrics(study)
        if summary is not None:
            metrics["registration"] = registration_metrics(summary)
            metrics["pipeline"] = pipeline_metrics(summary)
            throughput = layout.throughput / "registration.json"
            if throughput.is_file():
                alone = load_summary(throughput)
                figures_alone = {k: alone[k] for k in ("fps", "realtime_ratio", "latency_ms", "timing_ms")
                                 if k in alone}
                if layout.throughput_load_json.is_file():  # the machine's load beside the figure
                    figures_alone["load"] = load_json(layout.throughput_load_json)
                    inputs.append(layout.throughput_load_json)
                metrics["pipeline"]["throughput"] = {",".join(alone["variants"]): figures_alone}
                inputs.append(throughput)
        trusted = trust_metrics(trust)
        if trusted:
            metrics["trust"] = trusted
        metrics["targets"] = check_targets(metrics)
        metrics["missing"] = _missing(layout, metrics)

        fig_dir = layout.figures
        bar.update(task, advance=1, status="calibration figures")
        views = data_views(data, metrics, fig_dir)
        bar.update(task, advance=1, status="correction figures")
        results = correction_results(data, metrics, fig_dir)
        bar.update(task, advance=1, status="orientation and registration figures")
        orientation = orientation_section(study, metrics, fig_dir)
        registration = registration_section(summary, frames, stills, fig_dir, get(metrics, "pipeline.throughput"),
                                            layout.root)
        trusted_html = trust_section(trust, fig_dir)
        bar.update(task, advance=1, status="provenance (hashing inputs)")
        prov = provenance(inputs, layout.root, config)
        metrics["provenance"] = prov
        sections = [
            ("targets", "Targets", targets_section(metrics["targets"])),
            ("data", "Calibration data", views),
            ("correction", "Correction results and the paper's numbers", results),
            ("methods", "Methods on the same held-out data", methods_table(metrics)),
            ("orientation", "Orientation dependence", orientation),
            ("loop", "Transformation loop", loop_section(loop)),
            ("camera", "Camera and head-to-camera", camera_section(intrinsics, head_camera)),
            ("registration", "Misregistration by variant", registration),
            ("trust", "Trust: error bounds, drift, distortion", trusted_html),
            ("provenance", "Provenance", provenance_section(prov)),
        ]
        stamp = datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
        page = h.page("Correcting a magnetic tracker for AR registration: a simulated replication",
                      f"arreg report of {layout.root.resolve()}, written {stamp}", sections,
                      abstract(metrics, config, prov, stamp))
        write_metrics(layout.metrics_json, metrics)
        with atomic_write(layout.report_html, "w", encoding="utf-8") as handle:
            handle.write(page)
        bar.update(task, advance=1, status="done")
    return Report(layout.report_html, layout.metrics_json, metrics)


def _missing(layout: RunLayout, metrics: dict) -> dict[str, str]:
    wanted = {
        "collection": (layout.samples_csv, "collection"),
        "correction": (layout.model("lut"), "table_resolution"),
        "calibration": (layout.test_set("test-1"), "calibration"),
        "outdoors": (layout.test_set("outdoors"), "outdoors"),
        "orientation": (layout.orientation_study_json, "orientation"),
        "loop": (layout.loop_json, "loop"),
        "intrinsics": (layout.intrinsics_json, "intrinsics"),
        "head_camera": (layout.head_camera_json, "head_camera"),
        "registration": (layout.registration_json, "registration"),
        "trust_coverage": (layout.coverage_json, "trust.coverage"),
        "trust_drift": (layout.drift_json, "trust.drift"),
        "trust_volume": (layout.volume_json, "trust.volume"),
        "trust_distortion": (layout.distortion_json, "trust.distortion_flag"),
    }
    out = {}
    for name, (path, key) in wanted.items():
        if get(metrics, key) is None:
            rel = path.relative_to(layout.root)
            out[name] = f"no {rel}" if not path.is_file() else f"{rel} is there but an input it needs is not"
    return out
