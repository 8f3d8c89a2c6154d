"""Build a correction model from an interchange CSV and write it as a model file.

``method="auto"`` cross-validates every method and setting first
(:mod:`arreg.calib.correction.auto_select`) and builds the one it chooses.
"""
from __future__ import annotations

import math
import os
from dataclasses import asdict, dataclass

from arreg.app.progress import progress
from arreg.calib.correction import build_model, save_model
from arreg.calib.correction.auto_select import FOLDS, candidates, select_method
from arreg.calib.correction.error_frame import DEFAULT_ERROR_FRAME
from arreg.calib.correction.provenance import provenance_of
from arreg.calib.correction.table_options import TableOptions
from arreg.calib.errors import InputError
from arreg.calib.noise_cutoffs import NoiseCutoffs
from arreg.calib.readings_csv import read_readings
from arreg.calib.samples import summarize_samples

AUTO = "auto"


@dataclass(frozen=True)
class BuiltModel:
    """The model file written and the model's metadata (build parameters, grid, provenance)."""

    output: str
    method: str
    metadata: dict
    bound: dict | None = None  # the error bound's metadata (quantiles, CV coverage), None without one

    def to_json(self) -> dict:
        """The JSON form (``arreg lut build --json``): the model's metadata, and the bound's under ``bound``."""
        return {**self.metadata, "bound": self.bound}

    def line(self) -> str:
        """One line; with ``--method auto``, then the cross-validated score of every candidate."""
        m, grid = self.metadata, self.metadata.get("grid")
        extra = f", grid {grid['shape']} with {grid['valid_points']} of {grid['points']} points computed" if grid else ""
        line = (f"{self.output}: {self.method} from {m['samples_used']} samples "
                f"({m['samples_rejected']} rejected as noisy){extra}")
        if self.bound:
            cv = self.bound["cv"]
            line += (f"; 95 % error bound from {self.bound['folds']}-fold blocked CV: coverage "
                     f"{100 * cv['pos_coverage']:.1f} % position, {100 * cv['ori_coverage']:.1f} % orientation, "
                     f"median bound {1000 * cv['pos_median_bound_m']:.2f} mm, "
                     f"{math.degrees(cv['ori_median_bound_rad']):.2f} deg")
        lines = [line]
        if "physics" in m and m["physics"].get("accepted"):
            lines[0] += f"; {physics_line(m['physics'])}"
            lines += physics_parameter_lines(m["physics"])
        if "auto" in m:
            lines += auto_lines(m["auto"])
        return "\n".join(lines)

    @property
    def warnings(self) -> list[str]:
        """What the user must know about the model (``physics`` fell back to a data-driven method)."""
        ph = self.metadata.get("physics")
        if ph and not ph.get("accepted"):
            return [f"physics: measurement model not used ({ph.get('reason')}); the model is {ph.get('method')}"]
        return []


def physics_line(physics: dict) -> str:
    """How much of the held-out error the measurement model and the residual method removed."""
    shares = physics.get("validation", {}).get("explained")
    if not shares:
        return "physics: measurement model fitted (no held-out check)"
    pos, ori = shares["position_mm"], shares["orientation_deg"]
    return (f"physics: held-out mean error {pos['raw']:.2f} -> {pos['after_physics']:.2f} -> "
            f"{pos['after_residual']:.2f} mm, {ori['raw']:.3f} -> {ori['after_physics']:.3f} -> "
            f"{ori['after_residual']:.3f} deg (raw -> measurement model -> + {physics.get('method')})")


def physics_parameter_lines(physics: dict) -> list[str]:
    """The fitted receiver and transmitter coil matrices and the floor image, each value with its
    standard deviation (from the fit's Jacobian), one matrix row per line."""
    params = physics.get("fit", {}).get("params", {})
    lines = []
    for name, label in (("receiver_C", "receiver coil matrix C"), ("transmitter_G", "transmitter coil matrix G")):
        rows = []
        for i in range(3):
            cells = []
            for j in range(3):
                p = params.get(f"{name}{i}{j}")
                if p is None and name == "transmitter_G" and i == j == 2 and {"transmitter_G00", "transmitter_G11"} <= set(params):
                    # calib/physics/measurement_model.py: G's mean diagonal is 1 (the common gain is C's)
                    cells.append(f"{3.0 - params['transmitter_G00']['value'] - params['transmitter_G11']['value']:+.5f} "
                                 "(3 - G00 - G11)")
                else:
                    cells.append("?" if p is None else f"{p['value']:+.5f} ± {p['std']:.5f}")
            rows.append("[" + ", ".join(cells) + "]")
        if any(f"{name}{i}{j}" in params for i in range(3) for j in range(3)):
            lines.append(f"  {label} (± 1 std): " + " ".join(rows))
    depth, k = params.get("floor_depth_m"), params.get("floor_coefficient")
    if depth and k:
        lines.append(f"  floor image: depth {depth['value']:.3f} ± {depth['std']:.3f} m, "
                     f"coefficient {k['value']:.3f} ± {k['std']:.3f}")
    if physics.get("background"):
        lines.append("  background field: affine in position (36 terms; values in --json)")
    return lines


def auto_lines(auto: dict) -> list[str]:
    """The human summary of ``metadata["auto"]``: the choice, why, and every candidate's score."""
    width = max(len(c["name"]) for c in auto["candidates"])
    lines = [f"auto: chose {auto['chosen']}: {auto['reason']}",
             f"  cross-validated over {auto['folds']} folds of {auto['block_m']:g} m cubes, {auto['samples']} samples; "
             f"score = {auto['score']}",
             f"  {'candidate':{width}s}  {'score':>7s} {'± se':>7s} {'mm':>7s} {'deg':>7s} {'s':>6s}"]
    for c in auto["candidates"]:
        mark = "  <- chosen" if c["name"] == auto["chosen"] else ""
        if c["error"]:
            lines.append(f"  {c['name']:{width}s}  failed: {c['error']}")
        else:
            lines.append(f"  {c['name']:{width}s}  {c['score']:7.3f} {c['score_se']:7.3f} {c['position_mm']:7.3f} "
                         f"{c['orientation_deg']:7.3f} {c['seconds']:6.1f}{mark}")
    return lines


def method_params(method: str, table: TableOptions, degree: int | None) -> dict:
    """The parameters ``method`` takes from the command's options.

    ``lut`` takes the table options; ``polynomial`` its degree (None: chosen by held-out
    error); the orientation-aware methods sit on a 3D table whose options they take prefixed
    with ``lut_`` (and ``orientation-poly`` a degree when one is given), and so does ``physics``
    for the table under its measurement model; the RBFs take none.
    """
    options = asdict(table)
    if method == "lut":
        return options
    if method == "polynomial":
        return {"degree": degree}
    if method.startswith("orientation-") or method == "physics":
        extra = {"degree": degree} if method == "orientation-poly" and degree is not None else {}
        return {**{f"lut_{k}": v for k, v in options.items()}, **extra}
    return {}


def build_model_file(samples_csv: str | os.PathLike, output: str | os.PathLike, method: str = "lut", *,
                     table: TableOptions = TableOptions(), degree: int | None = None,
                     error_frame: str = DEFAULT_ERROR_FRAME, cutoffs: NoiseCutoffs = NoiseCutoffs(),
                     show_progress: bool = False) -> BuiltModel:
    """Average each sample of ``samples_csv``, reject noisy ones by ``cutoffs`` (paper §3.2),
    fit ``method`` and its 95 % error bound (the method refitted per cross-validation fold:
    ``show_progress`` shows those fits on stderr) and write the model to ``output`` atomically.

    ``method="auto"``: choose the method by cross-validation first (a progress bar on stderr
    when ``show_progress``); the choice and every candidate's score go in ``metadata["auto"]``.
    InputError for a bad CSV, or parameters the method refuses (named against the CSV).
    """
    readings = read_readings(samples_csv)
    samples = summarize_samples(readings, samples_csv)
    try:
        auto = None
        if method == AUTO:
            auto = select_auto(samples, table, error_frame, cutoffs, show_progress)
            method, params = auto.chosen.method, auto.chosen.params
        else:
            params = method_params(method, table, degree)
        with progress(disable=not show_progress) as bar:
            task = bar.add_task("error bound", total=None, status="cross-validation fits", unit="folds")

            def on_fold(done: int, total: int) -> None:
                bar.update(task, completed=done, total=total)

            model = build_model(method, samples, error_frame=error_frame, **asdict(cutoffs), on_fold=on_fold,
                                provenance=provenance_of(samples_csv, readings), **params)
    except ValueError as exc:
        raise InputError(samples_csv, None, str(exc)) from None
    if auto is not None:
        model.metadata["auto"] = auto.to_json()
    save_model(model, output)
    return BuiltModel(os.fspath(output), model.method, model.metadata,
                      None if model.bound is None else model.bound.metadata)


def select_auto(samples, table: TableOptions, error_frame: str, cutoffs: NoiseCutoffs, show_progress: bool):
    """:func:`~arreg.calib.correction.auto_select.select_method` behind a progress bar."""
    grid = candidates(asdict(table))
    with progress(disable=not show_progress) as bar:
        task = bar.add_task("auto", total=len(grid) * FOLDS, status="", unit="fits")
        return select_method(samples, asdict(table), error_frame=error_frame, cutoffs=asdict(cutoffs), grid=grid,
                             folds=FOLDS, on_fit=lambda name: bar.update(task, advance=1, status=name))
