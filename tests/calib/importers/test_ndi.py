import numpy as np
import pytest
from numpy.testing import assert_allclose

from arreg.calib import rotations as rot
from arreg.calib.auxiliary import AuxiliaryTransforms
from arreg.calib.errors import InputError
from arreg.calib.importers.ndi import PORT_FIELDS, read_ndi_tsv
from arreg.calib.transforms import Pose

HEADER = "\t".join(["Tools"] + (["Port No."] + list(PORT_FIELDS)) * 2)


def _group(port, frame, q, t_mm, state="OK"):
    if state != "OK":
        return [str(port), str(frame), "1", state] + [""] * 8
    return [str(port), str(frame), "1", "OK", *(repr(float(v)) for v in q), *(repr(float(v)) for v in t_mm), "0.12"]


def _write(tmp_path, rng, n=6, missing_row=None):
    q = rot.normalize(rng.normal(size=(n, 2, 4)))
    t = rng.uniform(-500, 500, (n, 2, 3))
    lines = [HEADER]
    for i in range(n):
        g2 = _group(2, i, q[i, 1], t[i, 1], "Missing" if i == missing_row else "OK")
        lines.append("\t".join(["2"] + _group(1, i, q[i, 0], t[i, 0]) + g2))
    path = tmp_path / "ndi.tsv"
    path.write_text("\n".join(lines) + "\n")
    return path, q, t


def test_ports_become_tracker_and_truth_in_metres(tmp_path, rng):
    path, q, t = _write(tmp_path, rng)
    r = read_ndi_tsv(path, tracker_port=1, truth_port=2)
    tracker, truth = r.of_source("tracker"), r.of_source("truth")
    assert_allclose(tracker.position_m, t[:, 0] / 1000)
    assert_allclose(tracker.quat_wxyz, q[:, 0])
    assert_allclose(truth.position_m, t[:, 1] / 1000, atol=1e-12)
    assert_allclose(rot.angle_between_deg(truth.quat_wxyz, q[:, 1]), 0, atol=1e-6)
    assert tracker.sample.tolist() == list(range(6))


def test_rows_per_sample_aux_and_missing_port(tmp_path, rng):
    path, q, t = _write(tmp_path, rng, missing_row=3)
    shift = AuxiliaryTransforms(Pose([0, 0, 0], rot.IDENTITY_WXYZ, "receiver", "tip"),
                                Pose([0.1, 0, 0], rot.IDENTITY_WXYZ, "base", "transmitter"))
    r = read_ndi_tsv(path, tracker_port=1, truth_port=2, aux=shift, rows_per_sample=2)
    # Rows 2 and 3 form sample 1; its truth reading in row 3 is Missing, row 2's is kept.
    assert np.bincount(r.of_source("tracker").sample).tolist() == [2, 2, 2]
    assert np.bincount(r.of_source("truth").sample).tolist() == [2, 1, 2]
    assert_allclose(r.of_source("truth").position_m[0], t[0, 1] / 1000 + [0.1, 0, 0], atol=1e-12)
    assert "0 dropped" in r.comments[0]


def _corrupt(tmp_path, rng, line, col, value=None, drop=False):
    path, _, _ = _write(tmp_path, rng)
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
    path, _, _ = _write(tmp_path, rng)
    with pytest.raises(InputError, match=r"truth port 7 not in file \(ports: 1, 2\)"):
        read_ndi_tsv(path, truth_port=7)
    (tmp_path / "e.tsv").write_text("")
    with pytest.raises(InputError, match="empty file"):
        read_ndi_tsv(tmp_path / "e.tsv")


def test_cli_import_ndi(tmp_path, rng, capsys):
    from arreg.app.cli import main
    path, _, t = _write(tmp_path, rng)
    assert main(["import", "ndi", str(path), "--tracker-port", "2", "--truth-port", "1", "-o", str(tmp_path / "o.csv"),
                 "--json"]) == 0
    assert '"samples": 6' in capsys.readouterr().out
    from arreg.calib.readings_csv import read_readings
    assert_allclose(read_readings(tmp_path / "o.csv").of_source("tracker").position_m, t[:, 1] / 1000)
