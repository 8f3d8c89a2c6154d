"""The UNC MagTrack binary sample format.

A file is a sequence of fixed-size records, one per sample, no header:
``n_tracker`` FOB readings, then ``n_truth`` Faro readings, then the elapsed seconds. A
reading is 7 big-endian float64 ``x y z qx qy qz qw`` (metres, scalar-last quaternion).
FOB readings are ``receiver2transmitter``; Faro readings are ``tip2base`` and become
receiver poses through the user's :class:`~arreg.calib.auxiliary.AuxiliaryTransforms`.
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from arreg.calib.atomic_write import atomic_write
from arreg.calib.auxiliary import AuxiliaryTransforms
from arreg.calib.errors import InputError
from arreg.calib.readings_csv import QUAT_NORM_TOLERANCE, Readings

FIELDS = ("x", "y", "z", "qx", "qy", "qz", "qw")
DTYPE = np.dtype(">f8")
# Neither tracker reaches beyond a few metres; larger values mean the file is not in metres.
MAX_PLAUSIBLE_M = 20.0


def record_bytes(n_tracker: int = 11, n_truth: int = 3) -> int:
    return ((n_tracker + n_truth) * len(FIELDS) + 1) * DTYPE.itemsize


def _wxyz(xyzw: np.ndarray) -> np.ndarray:
    # The file is scalar-last; reorder columns only (no rotation library in between).
    return xyzw[..., [3, 0, 1, 2]]


def read_unc(path: str | os.PathLike, aux: AuxiliaryTransforms, n_tracker: int = 11, n_truth: int = 3
             ) -> tuple[Readings, np.ndarray]:
    """Parse a MagTrack file into interchange readings and per-sample elapsed seconds.

    Returns
    -------
    readings : per sample ``n_tracker`` tracker rows then ``n_truth`` truth rows, sample ids
        0, 1, …; truth already closed through ``aux`` into the transmitter frame.
    elapsed_s : shape (S,), the elapsed seconds stored with each sample.

    Raises
    ------
    InputError
        Empty file, a truncated last record, NaN/inf or a non-unit quaternion — naming the
        byte offset and field.
    """
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise InputError(path, None, f"cannot open: {exc.strerror}") from None
    size = record_bytes(n_tracker, n_truth)
    if not data:
        raise InputError(path, "byte 0", "empty file: no samples")
    n_samples, tail = divmod(len(data), size)
    if tail:
        raise InputError(path, f"byte {n_samples * size}",
                         f"truncated record: {tail} of {size} bytes "
                         f"({n_tracker} FOB + {n_truth} Faro readings of 7 float64, then elapsed seconds)")
    values = np.frombuffer(data, dtype=DTYPE).astype(float).reshape(n_samples, -1)
    bad = np.flatnonzero(~np.isfinite(values.reshape(-1)))
    if len(bad):
        field = _field_name(bad[0] % values.shape[1], n_tracker, values.shape[1])
        raise InputError(path, f"byte {bad[0] * DTYPE.itemsize}, {field}", f"not finite ({values.reshape(-1)[bad[0]]})")
    n_read = n_tracker + n_truth
    readings = values[:, :-1].reshape(n_samples, n_read, 7)
    with np.errstate(over="ignore"):  # a value near 1e308 (not a quaternion at all) gives norm inf: rejected below
        norms = np.linalg.norm(readings[..., 3:], axis=-1)
    off = np.argwhere(np.abs(norms - 1.0) > QUAT_NORM_TOLERANCE)
    if len(off):
        s, r = off[0]
        offset = (s * values.shape[1] + r * 7 + 3) * DTYPE.itemsize
        raise InputError(path, f"byte {offset}, {_field_name(r * 7 + 3, n_tracker, values.shape[1])}",
                         f"quaternion norm {norms[s, r]:.6f} is not 1 (tolerance 1e-3)")
    far = np.argwhere(np.abs(readings[..., :3]) > MAX_PLAUSIBLE_M)
    if len(far):
        s, r, c = far[0]
        offset = (s * values.shape[1] + r * 7 + c) * DTYPE.itemsize
        raise InputError(path, f"byte {offset}, {_field_name(r * 7 + c, n_tracker, values.shape[1])}",
                         f"{readings[s, r, c]:g} is not a plausible position in metres (millimetres?)")
    fob, faro = readings[:, :n_tracker], readings[:, n_tracker:]
    truth_pos, truth_quat = aux.receiver2transmitter_pq(faro[..., :3], _wxyz(faro[..., 3:]))
    ids = np.arange(n_samples)
    out = Readings(
        np.concatenate([np.repeat(ids, n_tracker), np.repeat(ids, n_truth)]),
        np.array(["tracker"] * (n_samples * n_tracker) + ["truth"] * (n_samples * n_truth)),
        np.concatenate([fob[..., :3].reshape(-1, 3), truth_pos.reshape(-1, 3)]),
        np.concatenate([_wxyz(fob[..., 3:]).reshape(-1, 4), truth_quat.reshape(-1, 4)]),
        [f"imported from UNC MagTrack {path.name}: {n_samples} samples, {n_tracker} FOB + {n_truth} Faro readings each"])
    order = np.argsort(out.sample, kind="stable")
    return out.subset(order), values[:, -1].copy()


def _field_name(index: int, n_tracker: int, n_values: int) -> str:
    """Name of the float64 at ``index`` within a record of ``n_values`` float64."""
    if index == n_values - 1:
        return "field elapsed seconds"
    reading, field = divmod(index, 7)
    device, number = ("FOB", reading) if reading < n_tracker else ("Faro", reading - n_tracker)
    return f"{device} reading {number} field {FIELDS[field]}"


def write_unc(path: str | os.PathLike, fob_position_m: ArrayLike, fob_quat_wxyz: ArrayLike,
              faro_position_m: ArrayLike, faro_quat_wxyz: ArrayLike, elapsed_s: ArrayLike) -> None:
    """Write a MagTrack file (used by tests and to hand data to UNC's tools).

    ``fob_*`` are (S, n_tracker, 3|4) ``receiver2transmitter``, ``faro_*`` are (S, n_truth, 3|4)
    ``tip2base``, ``elapsed_s`` is (S,).
    """
    def block(p, q):
        q = np.asarray(q, dtype=float)
        return np.concatenate([np.asarray(p, dtype=float), q[..., [1, 2, 3, 0]]], axis=-1)
    fob, faro = block(fob_position_m, fob_quat_wxyz), block(faro_position_m, faro_quat_wxyz)
    s = len(fob)
    rows = np.concatenate([fob.reshape(s, -1), faro.reshape(s, -1), np.asarray(elapsed_s, float).reshape(s, 1)], axis=1)
    with atomic_write(path, "wb") as handle:
        handle.write(rows.astype(DTYPE).tobytes())
