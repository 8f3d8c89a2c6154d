"""The safe working volume of a correction model: its 95 % position bound on a regular grid.

What ``arreg lut volume`` writes and prints, and what a report calls (:func:`safe_volume` on a
loaded model, :func:`write_volume_file` on a model file; :mod:`.volume_slice` draws a slice).

* **Extent.** The box of the model's error bound (``model.bound.metadata["grid"]``): the
  training samples' box plus a 10 cm margin, for every method (the table's grid only covers
  the lut). Voxels are cubes of ``spacing_m``, centred in that box.
* **Support.** A voxel is inside when ``model.inside`` says its centre lies within the
  calibrated data (the lut: a cell whose 8 corners were computed from samples; the global
  methods: near a training sample). Outside, the bound is an extrapolation: the map makes no
  claim there (NaN here, :data:`OUTSIDE_MM` in the NRRD file, label 0 in the label map).
* **Orientation.** The bound depends on the receiver's orientation (the bound's orientation
  features, for every method), so the map holds, per voxel, a summary over the orientations the
  model was calibrated with (:data:`ORIENTATION_SAMPLES` of the bound's calibration rows, the
  training samples' own orientations, taken evenly): ``p95`` (the default: the bound of a
  reading held as 95 % of the calibration readings were held, or better), ``median``; or the
  bound at one orientation: ``identity`` or ``w,x,y,z``. Orientations the calibration never
  saw (a receiver held upside down in a session held level) get wider bounds than the map's.
  The bound's log-scale is a function of position plus one of orientation, so the summary is
  one factor per model; that is checked on probe voxels, and a bound that is not separable is
  summarised voxel by voxel instead (slower, same answer).

The check that the map's 2 mm region is safe on held-out data is in ``benchmarks/RESULTS.md``
("Safe working volume").
"""
from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from arreg.calib.correction import load_model
from arreg.calib.errors import InputError

THRESHOLDS_M = (0.001, 0.002, 0.005)
OUTSIDE_MM = 1000.0  # NRRD value of voxels outside the calibrated data (and the cap of any bound)
MAX_VOXELS = 8_000_000
ORIENTATION_SUMMARIES = ("p95", "median", "identity")
ORIENTATION_SAMPLES = 64
_SUMMARY_QUANTILE = {"p95": 0.95, "median": 0.5}
_CHUNK = 50_000
NO_BOUND = "no error bound; rebuild it with 'arreg lut build'"


@dataclass(frozen=True)
class Region:
    """The voxels inside the calibrated data where the bound is under ``threshold_m``."""

    threshold_m: float
    voxels: int
    litres: float
    fraction: float  # of the calibrated (inside) voxels
    bbox_min_m: tuple[float, float, float] | None  # voxel centres, transmitter frame; None when empty
    bbox_max_m: tuple[float, float, float] | None

    def to_json(self) -> dict:
        return {"threshold_m": self.threshold_m, "voxels": self.voxels, "litres": self.litres,
                "fraction_of_calibrated": self.fraction,
                "bbox_min_m": None if self.bbox_min_m is None else list(self.bbox_min_m),
                "bbox_max_m": None if self.bbox_max_m is None else list(self.bbox_max_m)}

    def line(self) -> str:
        head = (f"bound < {1000 * self.threshold_m:g} mm: {self.voxels} voxels, {self.litres:.1f} l, "
                f"{100 * self.fraction:.1f} % of the calibrated volume")
        if self.bbox_min_m is None:
            return head
        lo, hi = (", ".join(f"{1000 * v:.0f}" for v in b) for b in (self.bbox_min_m, self.bbox_max_m))
        return f"{head}, box ({lo}) .. ({hi}) mm"


@dataclass(frozen=True)
class SafeVolume:
    """The 95 % position bound (m) on voxel centres ``origin_m + spacing_m * (i, j, k)`` in the
    transmitter frame; ``bound_m`` (nx, ny, nz) is NaN outside the calibrated data."""

    bound_m: np.ndarray
    inside: np.ndarray  # (nx, ny, nz) bool
    origin_m: np.ndarray  # (3,) centre of voxel (0, 0, 0)
    spacing_m: float
    orientation: str  # the summary or the quaternion it was computed at
    method: str

    @property
    def shape(self) -> tuple[int, int, int]:
        return tuple(self.bound_m.shape)

    def axes_m(self) -> list[np.ndarray]:
        """Voxel-centre coordinates along x, y, z (m)."""
        return [self.origin_m[k] + self.spacing_m * np.arange(self.shape[k]) for k in range(3)]

    def bound_at(self, position_m) -> np.ndarray:
        """(N,) the map's bound (m) at the voxel holding each position; NaN outside the grid or
        the calibrated data."""
        p = np.asarray(position_m, float).reshape(-1, 3)
        out = np.full(len(p), np.nan)
        ok = np.all(np.isfinite(p), axis=1)
        idx = np.zeros((len(p), 3), np.int64)
        idx[ok] = np.rint((p[ok] - self.origin_m) / self.spacing_m).astype(np.int64)
        ok &= np.all((idx >= 0) & (idx < np.array(self.shape)), axis=1)
        out[ok] = self.bound_m[idx[ok, 0], idx[ok, 1], idx[ok, 2]]
        return out

    def region(self, threshold_m: float) -> Region:
        mask = self.inside & (self.bound_m < threshold_m)
        n, calibrated = int(mask.sum()), int(self.inside.sum())
        box = (None, None)
        if n:
            ijk = np.argwhere(mask)
            box = tuple(tuple(float(v) for v in self.origin_m + self.spacing_m * f(ijk, axis=0)) for f in (np.min, np.max))
        return Region(float(threshold_m), n, n * self.spacing_m ** 3 * 1000.0, n / calibrated if calibrated else 0.0,
                      *box)

    def regions(self, thresholds_m=THRESHOLDS_M) -> list[Region]:
        return [self.region(t) for t in thresholds_m]

    def labels(self, thresholds_m=THRESHOLDS_M) -> np.ndarray:
        """(nx, ny, nz) uint8: 0 outside the calibrated data, 1 + the index of the first
        threshold the bound is under, ``len(thresholds_m) + 1`` above them all."""
        lab = np.where(self.inside, len(thresholds_m) + 1, 0).astype(np.uint8)
        for i, t in reversed(list(enumerate(thresholds_m))):
            lab[self.inside & (self.bound_m < t)] = i + 1
        return lab


def orientation_set(bound, orientation: str) -> np.ndarray:
    """(K, 4) the orientations ``orientation`` summarises (see the module docstring)."""
    if orientation in _SUMMARY_QUANTILE:
        q = bound.calibration["quat_wxyz"]
        return q[np.unique(np.linspace(0, len(q) - 1, min(ORIENTATION_SAMPLES, len(q))).astype(int))]
    if orientation == "identity":
        return np.array([[1.0, 0.0, 0.0, 0.0]])
    try:
        q = np.array([float(v) for v in orientation.split(",")])
    except ValueError:
        q = np.zeros(0)
    if q.shape != (4,) or not np.all(np.isfinite(q)) or np.linalg.norm(q) == 0:
        raise InputError(None, "--orientation", f"{orientation!r}: expected {', '.join(ORIENTATION_SUMMARIES)} "
                                                "or a quaternion w,x,y,z")
    return (q / np.linalg.norm(q))[None]


def _summary(per_orientation: np.ndarray, orientation: str) -> np.ndarray:
    """(K, N) bounds -> (N,) their summary over the K orientations."""
    if orientation in _SUMMARY_QUANTILE:
        return np.quantile(per_orientation, _SUMMARY_QUANTILE[orientation], axis=0)
    return per_orientation[0]


def _separable_factor(bound, quats: np.ndarray, orientation: str, probes_m: np.ndarray) -> float | None:
    """The summary's factor on the identity's bound when ``bound`` is a function of position
    times one of orientation on ``probes_m``; None when it is not."""
    at = np.stack([bound.predict(probes_m, np.broadcast_to(q, (len(probes_m), 4)))[0] for q in quats])
    ref = bound.predict(probes_m, np.broadcast_to([1.0, 0.0, 0.0, 0.0], (len(probes_m), 4)))[0]
    ratio = at / ref
    if not np.allclose(ratio, ratio[:, :1], rtol=1e-9, atol=0.0):
        return None
    return float(_summary(ratio[:, :1], orientation)[0])


def safe_volume(model, spacing_m: float = 0.02, orientation: str = "p95", on_chunk=None) -> SafeVolume:
    """The model's :class:`SafeVolume` (ValueError when it has no bound).

    ``on_chunk(done, total)`` reports progress in voxels.
    """
    if model.bound is None:
        raise ValueError(model.NO_BOUND)
    if not (np.isfinite(spacing_m) and spacing_m > 0):
        raise InputError(None, "--spacing-mm", f"must be positive, got {1000 * spacing_m:g}")
    b = model.bound
    quats = orientation_set(b, orientation)
    lo, hi = b.origin_m, b.origin_m + b.resolution_m * (np.array(b.shape) - 1)
    shape = (np.floor((hi - lo) / spacing_m + 1e-9).astype(int) + 1)
    if int(np.prod(shape)) > MAX_VOXELS:
        raise InputError(None, "--spacing-mm", f"{1000 * spacing_m:g} mm gives {int(np.prod(shape))} voxels over the "
                                               f"model's box (at most {MAX_VOXELS}): use a larger spacing")
    origin = lo + (hi - lo - spacing_m * (shape - 1)) / 2  # centred in the box
    axes = [origin[k] + spacing_m * np.arange(shape[k]) for k in range(3)]
    centres = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    n = len(centres)
    probes = np.concatenate([centres[np.linspace(0, n - 1, 61).astype(int)], [lo - 0.2, hi + 0.2, (lo + hi) / 2]])
    factor = _separable_factor(b, quats, orientation, probes) if len(quats) > 1 else None
    bound = np.empty(n)
    for start in range(0, n, _CHUNK):
        p = centres[start:start + _CHUNK]
        if factor is not None:
            bound[start:start + len(p)] = factor * b.predict(p, np.broadcast_to([1.0, 0.0, 0.0, 0.0], (len(p), 4)))[0]
        else:
            per = np.stack([b.predict(p, np.broadcast_to(q, (len(p), 4)))[0] for q in quats])
            bound[start:start + len(p)] = _summary(per, orientation)
        if on_chunk is not None:
            on_chunk(min(start + _CHUNK, n), n)
    inside = model.inside(centres)
    bound = np.where(inside, np.minimum(bound, OUTSIDE_MM / 1000.0), np.nan)
    label = orientation if orientation in ORIENTATION_SUMMARIES else ",".join(f"{v:.6g}" for v in quats[0])
    shape = tuple(int(v) for v in shape)
    return SafeVolume(bound.reshape(shape), inside.reshape(shape), origin, float(spacing_m), label, model.method)


@dataclass(frozen=True)
class RegionCheck:
    """Held-out readings against a region of the map: of those whose measured position lies in
    a voxel under ``threshold_m``, how many have a corrected position error under it. ``quiet``:
    the same over the readings that pass the paper's noise cut-offs (their truth is trustworthy)."""

    threshold_m: float
    readings: int
    in_region: int
    under_threshold: int
    quiet_in_region: int
    quiet_under_threshold: int

    @property
    def fraction(self) -> float:
        return self.under_threshold / self.in_region if self.in_region else float("nan")

    @property
    def quiet_fraction(self) -> float:
        return self.quiet_under_threshold / self.quiet_in_region if self.quiet_in_region else float("nan")

    def to_json(self) -> dict:
        return {"threshold_m": self.threshold_m, "readings": self.readings, "in_region": self.in_region,
                "under_threshold": self.under_threshold, "fraction": self.fraction,
                "quiet_in_region": self.quiet_in_region, "quiet_under_threshold": self.quiet_under_threshold,
                "quiet_fraction": self.quiet_fraction}


def check_region(volume: SafeVolume, model, samples, threshold_m: float = 0.002) -> RegionCheck:
    """:class:`RegionCheck` of ``volume`` (made from ``model``) on held-out ``samples`` (a
    :class:`~arreg.calib.samples.SampleSet` the model did not see)."""
    corrected, _ = model.correct(samples.tracker_position_m, samples.tracker_quat_wxyz)
    error = np.linalg.norm(corrected - samples.truth_position_m, axis=1)
    in_region = volume.bound_at(samples.tracker_position_m) < threshold_m
    under = in_region & (error < threshold_m)
    quiet = samples.quiet_mask()
    return RegionCheck(float(threshold_m), len(samples), int(in_region.sum()), int(under.sum()),
                       int((in_region & quiet).sum()), int((under & quiet).sum()))


@dataclass(frozen=True)
class VolumeFile:
    """What :func:`write_volume_file` wrote, and the regions under each threshold."""

    model_file: str
    output: str
    labels_output: str | None
    volume: SafeVolume
    regions: tuple[Region, ...]

    def to_json(self) -> dict:
        v = self.volume
        return {"model": self.model_file, "output": self.output, "labels_output": self.labels_output,
                "method": v.method, "orientation": v.orientation, "frame": "transmitter",
                "nrrd_space": "right-anterior-superior (= transmitter x, y, z)", "shape": list(v.shape),
                "spacing_m": v.spacing_m, "origin_m": v.origin_m.tolist(), "outside_value_mm": OUTSIDE_MM,
                "calibrated_voxels": int(v.inside.sum()),
                "calibrated_litres": float(v.inside.sum() * v.spacing_m ** 3 * 1000.0),
                "median_bound_m": float(np.nanmedian(v.bound_m)) if v.inside.any() else None,
                "regions": [r.to_json() for r in self.regions]}

    def lines(self) -> list[str]:
        v = self.volume
        calibrated = int(v.inside.sum())
        out = [f"{self.output}: {v.method} 95 % position bound ({v.orientation} orientation), "
               f"{'x'.join(map(str, v.shape))} voxels of {1000 * v.spacing_m:g} mm in the transmitter frame, "
               f"{calibrated} inside the calibrated data ({calibrated * v.spacing_m ** 3 * 1000.0:.1f} l)"]
        out += ["  " + r.line() for r in self.regions]
        if self.labels_output:
            out.append(f"{self.labels_output}: label map (0 outside, 1 < 1 mm, 2 < 2 mm, 3 < 5 mm, 4 above)")
        return out


def write_volume_file(model_file: str | os.PathLike, output: str | os.PathLike, spacing_mm: float = 20.0,
                      orientation: str = "p95", labels_output: str | os.PathLike | None = None,
                      on_chunk=None) -> VolumeFile:
    """Write the model's safe volume to ``output`` as an NRRD file 3D Slicer opens (bound in mm,
    float32, :data:`OUTSIDE_MM` outside the calibrated data), and optionally its label map.

    NRRD ``space`` is right-anterior-superior with the identity as directions: a voxel at
    transmitter ``(x, y, z)`` mm lies at Slicer's RAS ``(x, y, z)``, where Slicer also puts the
    transforms ``arreg serve`` streams, so the map and the tracked receiver line up. InputError
    (nothing written) for a model without a bound, bad options, or an output that cannot be written.
    """
    from arreg.calib.nrrd import write_nrrd

    model = load_model(model_file)
    if model.bound is None:
        raise InputError(model_file, None, NO_BOUND)
    volume = safe_volume(model, spacing_mm / 1000.0, orientation, on_chunk)
    mm = 1000.0
    directions = np.eye(3) * volume.spacing_m * mm
    fields = {"arreg_quantity": "95 % bound on the corrected position error (mm)",
              "arreg_frame": "transmitter (x forward, y right, z down) = NRRD RAS axes",
              "arreg_orientation": volume.orientation, "arreg_method": volume.method,
              "arreg_outside_value": repr(OUTSIDE_MM)}
    values = np.where(volume.inside, volume.bound_m * mm, OUTSIDE_MM).astype(np.float32)
    targets = [output] + ([labels_output] if labels_output is not None else [])
    if len(set(map(os.path.abspath, map(os.fspath, targets)))) < len(targets):
        raise InputError(output, None, "the volume and --labels must be different files")
    for target in targets:  # before writing either: never a volume without the label map asked for
        _check_writable(target)
    _write(write_nrrd, output, values, volume.origin_m * mm, directions, fields=fields,
           comments=[f"arreg lut volume {os.fspath(model_file)}"])
    if labels_output is not None:
        _write(write_nrrd, labels_output, volume.labels(), volume.origin_m * mm, directions,
               fields={**fields, "arreg_quantity": "0 outside, 1 < 1 mm, 2 < 2 mm, 3 < 5 mm, 4 above"},
               comments=[f"arreg lut volume {os.fspath(model_file)} (label map)"])
    return VolumeFile(os.fspath(model_file), os.fspath(output),
                      None if labels_output is None else os.fspath(labels_output), volume, tuple(volume.regions()))


def _check_writable(target) -> None:
    """InputError unless ``target`` can be created (atomic_write makes missing folders)."""
    path = os.path.abspath(os.fspath(target))
    if os.path.isdir(path):
        raise InputError(target, None, "cannot write: is a directory")
    folder = os.path.dirname(path)
    while not os.path.exists(folder):
        folder = os.path.dirname(folder)
    if not os.path.isdir(folder) or not os.access(folder, os.W_OK):
        raise InputError(target, None, f"cannot write: {folder} is not a writable folder")


def _write(writer, target, *args, **kwargs) -> None:
    try:
        writer(target, *args, **kwargs)
    except OSError as exc:
        raise InputError(target, None, f"cannot write: {exc.strerror or exc}") from None
