"""``arreg sim survey``: the simulated lab's tracker errors beside the paper's, as one result.

The figures are :func:`arreg.tracking.sim.survey.run_survey`'s; this module gives them a type,
their JSON form and the text tables the command prints.
"""
from __future__ import annotations

import os
from dataclasses import asdict, dataclass

from arreg.tracking.resources import lab_path
from arreg.tracking.sim.lab import Lab
from arreg.tracking.sim.survey import run_survey

# (JSON key, printed label) of the statistics shown beside the paper's
_ROWS = (("mean_position_mm", "mean position (mm)"), ("max_position_mm", "max position (mm)"),
         ("mean_orientation_deg", "mean orientation (deg)"), ("max_orientation_deg", "max orientation (deg)"))


@dataclass(frozen=True)
class LabSurvey:
    """One lab's survey; every dict is in :func:`~arreg.tracking.sim.survey.run_survey`'s layout."""

    lab: str
    receiver_serial: str
    seed: int
    region: str
    ours: dict  # n, mean/max position (mm) and orientation (deg) errors of single readings
    paper: dict  # the same as the paper reports them, with its label
    by_distance: list[dict]  # errors and noise metrics per distance band from the transmitter
    orientation_sweep: dict  # orientation error (deg) over azimuth x elevation at one position
    session: dict | None = None  # a collection session's quiet, averaged samples (when asked for)

    def to_json(self) -> dict:
        """The JSON form (``arreg sim survey --json``); ``session`` only when it was run."""
        out = asdict(self)
        if self.session is None:
            del out["session"]
        return out

    def lines(self) -> list[str]:
        """The text tables ``arreg sim survey`` prints."""
        o, p = self.ours, self.paper
        out = [f"lab {self.lab}  receiver {self.receiver_serial}  region {self.region}  {o['n']} poses  seed {self.seed}",
               f"{'':22s}{'simulated':>12s}  {p['label']}"]
        out += [f"{label:22s}{o[key]:12.1f}  {p[key]:.1f}" for key, label in _ROWS]
        out.append("\nby distance from the transmitter (single readings; noise = 11-reading bounding-box diagonal, "
                   "still receiver)")
        out.append(f"{'range m':>9s} {'pos mm':>7s} {'max':>6s} {'ori deg':>7s} {'max':>5s} {'noise mm':>8s} {'p90':>5s} "
                   f"{'ori noise':>9s} {'>cutoff':>7s}")
        for b in self.by_distance:
            lo, hi = b["range_m"]
            out.append(f"{lo:4.1f}-{hi:3.1f} {b['mean_position_mm']:7.1f} {b['max_position_mm']:6.1f} "
                       f"{b['mean_orientation_deg']:7.2f} {b['max_orientation_deg']:5.1f} "
                       f"{b['median_noise_position_mm']:8.2f} {b['p90_noise_position_mm']:5.1f} "
                       f"{b['median_noise_orientation']:9.4f} {100 * b['over_cutoff_fraction']:6.1f}%")
        s = self.orientation_sweep
        out.append(f"\norientation error (deg) at fixed position {s['position_m']} m, roll 0, noise-free "
                   f"(spread {s['range_deg']:.2f} deg):")
        out.append("elev\\azim " + "".join(f"{a:7.0f}" for a in s["azimuths_deg"]))
        out += [f"{el:9.0f} " + "".join(f"{v:7.2f}" for v in row)
                for el, row in zip(s["elevations_deg"], s["error_deg"])]
        if self.session is not None:
            out += self._session_lines()
        return out

    def _session_lines(self) -> list[str]:
        so, sp = self.session["ours"], self.session["paper"]
        out = [f"\ncollection session: {so['samples']} samples, {so['rejected']} rejected by the noise cut-offs "
               f"({100 * so['rejected'] / so['samples']:.1f} %; paper 1787 of 12801 = 14.0 %), "
               f"{so['n']} kept, readings averaged",
               f"{'':22s}{'simulated':>12s}  {(sp or {}).get('label', '(no paper reference)')}"]
        out += [f"{label:22s}{so[key]:12.1f}  {sp[key]:.1f}" if sp else f"{label:22s}{so[key]:12.1f}"
                for key, label in _ROWS]
        return out


def survey_lab(lab: str | os.PathLike = "unc-lab", poses: int = 720, seed: int = 0,
               session_samples: int = 0) -> LabSurvey:
    """Survey the lab (a TOML path, or a name under ``assets/labs``) at ``poses`` random poses;
    ``session_samples`` > 0 also simulates a collection session of that many samples."""
    return LabSurvey(**run_survey(Lab.from_toml(lab_path(os.fspath(lab))), poses, seed, session_samples))
