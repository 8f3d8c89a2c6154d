import numpy as np
import pytest
from numpy.testing import assert_allclose

from arreg.calib import rotations as rot
from arreg.calib.auxiliary import AuxiliaryTransforms
from arreg.calib.errors import InputError
from arreg.calib.importers.ndi import read_ndi_tsv
from arreg.calib.transforms import Pose

from .conftest import ndi_tsv


def test_ports_become_tracker_and_truth_in_metres(tmp_path, rng):
    path, q, t = ndi_tsv(tmp_path, rng)
    r = read_ndi_tsv(path, tracker_port=1, truth_port=2)
    tracker, truth = r.of_source("tracker"), r.of_source("truth")
    assert_allclose(tracker.position_m, t[:, 0] / 1000)
    assert_allclose(tracker.quat_wxyz, q[:, 0])
    assert_allclose(truth.position_m, t[:, 1] / 1000, atol=1e-12)
    assert_allclose(rot.angle_between_deg(truth.quat_wxyz, q[:, 1]), 0, atol=1e-6)
    assert tracker.sample.tolist() == list(range(6))


def test_rows_per_sample_aux_and_missing_port(tmp_path, rng):
    path, q, t = ndi_tsv(tmp_path, rng, missing_row=3)
    shift = AuxiliaryTransforms(Pose([0, 0, 0], rot.IDENTITY_WXYZ, "receiver", "tip"),
                                Pose([0.1, 0, 0], rot.IDENTITY_WXYZ, "base", "transmitter"))
    r = read_ndi_tsv(path, tracker_port=1, truth_port=2, aux=shift, rows_per_sample=2)
    # Rows 2 and 3 form sample 1; its truth reading in row 3 is Missing, row 2's is kept.
    assert np.bincount(r.of_source("tracker").sample).tolist() == [2, 2, 2]
    assert np.bincount(r.of_source("truth").sample).tolist() == [2, 1, 2]
    assert_allclose(r.of_source("truth").position_m[0], t[0, 1] / 1000 + [0.1, 0, 0], atol=1e-12)
    assert "0 dropped" in r.comments[0]


def _corrupt(tmp_path, rng, line, col, value=None, drop=False):
    path, _, _ = ndi_tsv(tmp_path, rng)
    lines = path.read_text().splitlines()
    cells = lines[line - 1].split("\t")
    if drop:
        del cells[col]
    else:
        cells[col] = value
    lines[line - 1] = "\t".join(cells)
    path.write_text("\n".join(lines))
    return path


@pytest.mark.parametrize("line, col, value, drop, match", [
    (3, 7, "nan", False, r"line 3, field Port 1 Qy \(column 8\): not finite"),
    (4, 22, "abc", False, r"line 4, field Port 2 Ty \(column 23\): not a number"),
    (5, 4, None, True, r"line 5: expected 25 fields, got 24"),
    (2, 5, "3.0", False, r"line 2, fields Port 1 Q0..Qz: quaternion norm"),
    (1, 15, "Frames", False, r"line 1, column 14: port group 2 must be"),
])
def test_malformed_files_name_line_and_field(tmp_path, rng, line, col, value, drop, match):
    path = _corrupt(tmp_path, rng, line, col, value, drop)
    with pytest.raises(InputError, match=match):
        read_ndi_tsv(path)


def test_unknown_port_and_empty_file(tmp_path, rng):
    path, _, _ = ndi_tsv(tmp_path, rng)
    with pytest.raises(InputError, match=r"truth port 7 not in file \(ports: 1, 2\)"):
        read_ndi_tsv(path, truth_port=7)
    (tmp_path / "e.tsv").write_text("")
    with pytest.raises(InputError, match="empty file"):
        read_ndi_tsv(tmp_path / "e.tsv")
