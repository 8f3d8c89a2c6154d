"""``arreg sim collect``: a simulated collection session written as an interchange CSV.

The operator takes ``samples`` samples (11 FOB + 3 Faro readings each) in the simulated lab;
the file's comment lines say where they came from (lab, seed, receiver serial, sample ids),
which is what ``arreg lut build`` copies into a model's provenance.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from arreg.app.progress import progress
from arreg.calib.errors import InputError
from arreg.calib.provenance import package_version
from arreg.calib.readings_csv import write_readings
from arreg.calib.samples import summarize_samples
from arreg.tracking.resources import lab_path
from arreg.tracking.sim.lab import Lab
from arreg.tracking.sim.operator import collect_readings
from arreg.tracking.sim.orientation_profiles import ORIENTATION_PROFILES

DEFAULT_PROFILE = "human"


@dataclass(frozen=True)
class SessionCsv:
    """What :func:`collect_session_csv` wrote."""

    output: str
    lab: str
    receiver_serial: str
    seed: int
    orientations: str
    samples: int
    rows: int
    quiet_samples: int  # pass the paper's noise cut-offs
    orientation_region: str | None = None  # e.g. "level:70" or "!level:110" (None: unrestricted)

    @property
    def rejected_samples(self) -> int:
        return self.samples - self.quiet_samples

    def to_json(self) -> dict:
        """The JSON form (``arreg sim collect --json``)."""
        return {"output": self.output, "lab": self.lab, "receiver_serial": self.receiver_serial, "seed": self.seed,
                "orientations": self.orientations, "samples": self.samples, "rows": self.rows,
                "quiet_samples": self.quiet_samples, "rejected_samples": self.rejected_samples,
                "orientation_region": self.orientation_region}

    def line(self) -> str:
        """The one-line summary ``arreg sim collect`` prints (to stderr: stdout may carry JSON)."""
        return (f"wrote {self.rows} rows ({self.samples} samples) to {self.output}; "
                f"{self.rejected_samples} samples fail the paper's noise cut-offs (paper: 1787 of 12801)")


def check_writable(output: str | os.PathLike) -> None:
    """InputError unless ``output`` can be created: checked before a session, not after it."""
    folder = Path(output).resolve().parent
    while not folder.exists():  # atomic_write creates missing folders: check the first existing one
        folder = folder.parent
    if not os.access(folder, os.W_OK):
        raise InputError(output, None, f"cannot write: {folder} is not writable")


def session_comments(lab, lab_file: Path, seed: int, first_sample: int, samples: int, orientations: str,
                     region=None) -> list[str]:
    """The CSV's ``# key: value`` lines (the default profile's unrestricted file keeps its original lines)."""
    comments = [f"arreg sim collect, arreg {package_version()}", f"lab: {lab.name}", f"lab_path: {lab_file}",
                f"seed: {seed}", f"receiver_serial: {lab.receiver_serial}",
                f"samples: {first_sample}..{first_sample + samples - 1}",
                "x,y,z metres in the transmitter frame; q receiver2transmitter (w,x,y,z); truth = Faro arm through the loop"]
    if orientations != DEFAULT_PROFILE:
        comments.insert(5, f"orientations: {orientations}")
    if region is not None:
        comments.insert(5, f"orientation_region: {region} (geodesic deg from roll,pitch,yaw "
                           f"{','.join(f'{v:g}' for v in region.center_rpy_deg)} deg)")
    return comments


def collect_session_csv(output: str | os.PathLike, samples: int, *, lab: str | os.PathLike = "unc-lab", seed: int = 0,
                        first_sample: int = 0, orientations: str = DEFAULT_PROFILE,
                        show_progress: bool = False, region=None) -> SessionCsv:
    """Simulate ``samples`` samples from id ``first_sample`` (sample k depends only on
    ``(seed, k)``, so sessions extend) and write them to ``output`` atomically.

    ``lab`` is a TOML path or a name under ``assets/labs``; ``orientations`` one of
    :data:`~arreg.tracking.sim.orientation_profiles.ORIENTATION_PROFILES`, restricted to ``region``
    (an :class:`~arreg.tracking.sim.orientation_region.OrientationRegion`) if given. InputError for a bad
    lab file or an output that cannot be written (checked before the session).
    """
    if orientations not in ORIENTATION_PROFILES:
        raise ValueError(f"unknown orientation profile {orientations!r}: expected one of {', '.join(ORIENTATION_PROFILES)}")
    lab_file = lab_path(os.fspath(lab))
    model = Lab.from_toml(lab_file)
    check_writable(output)
    with progress(disable=not show_progress) as bar:
        task = bar.add_task("collect", total=samples, status="", unit="samples")
        try:
            readings = collect_readings(model, samples, seed, first_sample,
                                        on_chunk=lambda n: bar.update(task, advance=n), profile=orientations,
                                        region=region)
        except ValueError as exc:
            if region is None:
                raise
            raise InputError(None, "--orientation-region", str(exc)) from None
    kept = int(summarize_samples(readings).quiet_mask().sum())
    try:
        write_readings(output, readings,
                       session_comments(model, lab_file, seed, first_sample, samples, orientations, region))
    except OSError as exc:
        raise InputError(output, None, f"cannot write: {exc.strerror or exc}") from None
    return SessionCsv(str(output), model.name, model.receiver_serial, seed, orientations, samples, len(readings), kept,
                      None if region is None else str(region))
