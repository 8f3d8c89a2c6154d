"""Where each step of a run writes its files (documented in :mod:`arreg.app.demo`).

One folder per step; the report's files at the top. Every path is a property so the demo
(which writes) and the report (which reads) cannot disagree.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

TEST_SETS = ("test-1", "test-2", "test-3")
OUTDOORS = "outdoors"


@dataclass(frozen=True)
class RunLayout:
    root: Path

    @classmethod
    def at(cls, root: str | os.PathLike) -> "RunLayout":
        return cls(Path(root))

    # collection/: the crash-safe journal and its interchange CSV
    @property
    def collection(self) -> Path:
        return self.root / "collection"

    @property
    def journal(self) -> Path:
        return self.collection / "journal.sqlite"

    @property
    def samples_csv(self) -> Path:
        return self.collection / "samples.csv"

    # loop/: estimated auxiliary transforms
    @property
    def loop_json(self) -> Path:
        return self.root / "loop" / "loop.json"

    @property
    def aux_json(self) -> Path:
        return self.root / "loop" / "aux.json"

    # correction/: one model file per method
    @property
    def correction(self) -> Path:
        return self.root / "correction"

    def model(self, method: str) -> Path:
        return self.correction / f"{method}.npz"

    def models(self) -> dict[str, Path]:
        """Model files present, by method name (file stem), sorted with ``lut`` first."""
        found = sorted(self.correction.glob("*.npz")) if self.correction.is_dir() else []
        return dict(sorted(((p.stem, p) for p in found), key=lambda kv: (kv[0] != "lut", kv[0])))

    # evaluation/: independent test sets and outdoors, interchange CSVs
    @property
    def evaluation(self) -> Path:
        return self.root / "evaluation"

    def test_set(self, name: str) -> Path:
        return self.evaluation / f"{name}.csv"

    # camera/: intrinsics and head-to-camera results (JSON)
    @property
    def intrinsics_json(self) -> Path:
        return self.root / "camera" / "intrinsics.json"

    @property
    def head_camera_json(self) -> Path:
        return self.root / "camera" / "head_camera.json"

    # orientation/: the paper's §4.7 experiment at several positions (arreg.app.report.orientation)
    @property
    def orientation_study_json(self) -> Path:
        return self.root / "orientation" / "study.json"

    # pipeline/: the see-through run (arreg.app.pipeline.run.run_pipeline's out_dir)
    @property
    def pipeline(self) -> Path:
        return self.root / "pipeline"

    @property
    def throughput(self) -> Path:
        """``lut+vision`` alone, no recording (the demo's throughput step)."""
        return self.root / "throughput"

    @property
    def throughput_load_json(self) -> Path:
        """The machine's load around each throughput attempt (:mod:`arreg.app.demo.load`)."""
        return self.throughput / "load.json"

    @property
    def registration_json(self) -> Path:
        return self.pipeline / "registration.json"

    @property
    def registration_frames_csv(self) -> Path:
        return self.pipeline / "registration_frames.csv"

    @property
    def stills(self) -> Path:
        return self.pipeline / "stills"

    # trust/: the demo's model's error bound, drift check, safe volume and distortion-flag run
    @property
    def trust(self) -> Path:
        return self.root / "trust"

    @property
    def coverage_json(self) -> Path:
        """The 95 % bound against the actual residual on the held-out sets (``lut evaluate``'s numbers)."""
        return self.trust / "coverage.json"

    @property
    def drift_json(self) -> Path:
        """``lut check`` on a fresh session from the unchanged lab and from the cart lab."""
        return self.trust / "drift.json"

    def drift_session(self, lab: str) -> Path:
        return self.trust / f"drift-{lab}.csv"

    @property
    def volume_nrrd(self) -> Path:
        return self.trust / "volume.nrrd"

    @property
    def volume_json(self) -> Path:
        """``lut volume --json``: the regions under 1, 2 and 5 mm."""
        return self.trust / "volume.json"

    @property
    def volume_png(self) -> Path:
        return self.trust / "volume_slice.png"

    @property
    def distortion(self) -> Path:
        """The pipeline in the lab where a cart is wheeled in (``lut`` only): the flag's timeline."""
        return self.trust / "distortion"

    @property
    def distortion_json(self) -> Path:
        return self.distortion / "registration.json"

    @property
    def distortion_frames_csv(self) -> Path:
        return self.distortion / "registration_frames.csv"

    # top level: the report
    @property
    def figures(self) -> Path:
        return self.root / "figures"

    @property
    def report_html(self) -> Path:
        return self.root / "report.html"

    @property
    def metrics_json(self) -> Path:
        return self.root / "metrics.json"

    @property
    def demo_json(self) -> Path:
        return self.root / "demo.json"
