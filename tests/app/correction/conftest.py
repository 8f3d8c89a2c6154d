"""Interchange CSVs of synthetic samples with a known receiver serial.

Shared by the library tests here and the ``arreg lut`` command's tests
(``tests/app/commands/test_lut.py`` imports :func:`write_samples_csv` from here).
"""
import numpy as np
import pytest

from arreg.calib.correction.synthetic import make_samples
from arreg.calib.readings_csv import Readings, write_readings


def write_samples_csv(path, samples, serial="RX-1"):
    """One tracker and one truth row per sample, ids from 100, with the serial in the comments."""
    n = len(samples)
    pos, quat = np.empty((2 * n, 3)), np.empty((2 * n, 4))
    pos[0::2], pos[1::2] = samples.tracker_position_m, samples.truth_position_m
    quat[0::2], quat[1::2] = samples.tracker_quat_wxyz, samples.truth_quat_wxyz
    write_readings(path, Readings(np.repeat(samples.sample_id + 100, 2), np.tile(["tracker", "truth"], n), pos, quat,
                                  ["lab: synthetic", "seed: 1", f"receiver_serial: {serial}"]))


@pytest.fixture(scope="module")
def csvs(tmp_path_factory):
    """A folder with train.csv (RX-1), test.csv (RX-1) and other.csv (RX-2)."""
    d = tmp_path_factory.mktemp("correction")
    write_samples_csv(d / "train.csv", make_samples(1500, seed=1, radius_m=0.5))
    write_samples_csv(d / "test.csv", make_samples(200, seed=2, radius_m=0.45))
    write_samples_csv(d / "other.csv", make_samples(50, seed=5, radius_m=0.4), serial="RX-2")
    return d
