import numpy as np
import pytest
from numpy.testing import assert_allclose

from arreg.calib.errors import InputError
from arreg.calib.readings_csv import HEADER, Readings, read_readings, write_readings
from arreg.calib import rotations as rot
from arreg.calib.samples import summarize_samples

GOOD = "# made by a test\n" + ",".join(HEADER) + "\n0,tracker,0.1,0.2,0.3,1,0,0,0\n0,truth,0.1,0.2,0.3,1,0,0,0\n"


def write(tmp_path, text, name="r.csv"):
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def test_round_trip_is_exact(tmp_path, rng):
    n = 30
    r = Readings(np.repeat(np.arange(10), 3), np.tile(["tracker", "tracker", "truth"], 10),
                 rng.normal(size=(n, 3)), rot.normalize(rng.normal(size=(n, 4))), ["hello"])
    write_readings(tmp_path / "x.csv", r)
    back = read_readings(tmp_path / "x.csv")
    assert back.comments == ["hello"]
    assert (back.sample == r.sample).all() and (back.source == r.source).all()
    assert (back.position_m == r.position_m).all() and (back.quat_wxyz == r.quat_wxyz).all()


def test_good_file_parses(tmp_path):
    r = read_readings(write(tmp_path, GOOD))
    assert len(r) == 2 and r.comments == ["made by a test"]


@pytest.mark.parametrize("row, match", [
    ("0,tracker,0.1,0.2,0.3,1,0,0", "line 5: missing column"),
    ("0,tracker,0.1,0.2,0.3,1,0,0,0,7", "line 5: extra column"),
    ("0,tracker,0.1,abc,0.3,1,0,0,0", "line 5, field y: not a number"),
    ("0,tracker,0.1,nan,0.3,1,0,0,0", "line 5, field y: not finite"),
    ("0,tracker,0.1,0.2,inf,1,0,0,0", "line 5, field z: not finite"),
    ("0,tracker,0.1,0.2,0.3,1.01,0,0,0", "line 5, fields qw..qz: quaternion norm"),
    ("0,faro,0.1,0.2,0.3,1,0,0,0", "line 5, field source: unknown source 'faro'"),
    ("x1,tracker,0.1,0.2,0.3,1,0,0,0", "line 5, field sample: not an integer"),
])
def test_bad_rows_rejected_with_line_and_reason(tmp_path, row, match):
    path = write(tmp_path, GOOD + row + "\n")
    with pytest.raises(InputError, match=match) as info:
        read_readings(path)
    assert str(path) in str(info.value) and "\n" not in str(info.value)


def test_bad_header_and_empty(tmp_path):
    with pytest.raises(InputError, match="line 1: header must be"):
        read_readings(write(tmp_path, "a,b,c\n"))
    with pytest.raises(InputError, match="empty file"):
        read_readings(write(tmp_path, "# only a comment\n"))
    with pytest.raises(InputError, match="cannot open"):
        read_readings(tmp_path / "missing.csv")


def test_writer_is_atomic(tmp_path):
    target = tmp_path / "keep.csv"
    target.write_text("precious")
    bad = Readings([0], ["tracker"], [[0, 0, 0]], [[1, 0, 0, 0]])
    bad.position_m = None  # make the writer fail half way
    with pytest.raises(TypeError):
        write_readings(target, bad)
    assert target.read_text() == "precious"
    assert list(tmp_path.iterdir()) == [target]


def test_summarize_samples_averages_and_noise(rng):
    q = rot.quat_from_rotvec([0, 0, 0.1])
    pos = np.array([[0, 0, 0], [0.002, 0, 0], [0, 0, 0.0]])
    r = Readings([7, 7, 7, 7], ["tracker", "tracker", "truth", "tracker"], np.vstack([pos, [[0.001, 0, 0]]]),
                 np.tile(q, (4, 1)))
    s = summarize_samples(r)
    assert list(s.sample_id) == [7]
    assert_allclose(s.tracker_position_m[0], [0.001, 0, 0])
    assert s.tracker_noise_pos_m[0] == pytest.approx(0.002)
    assert s.n_tracker[0] == 3 and s.n_truth[0] == 1
    assert rot.angle_between_deg(s.truth_quat_wxyz[0], q) < 1e-9


def test_summarize_requires_both_sources():
    r = Readings([1], ["tracker"], [[0, 0, 0]], [[1, 0, 0, 0]])
    with pytest.raises(InputError, match="sample 1: has no truth rows"):
        summarize_samples(r)


def test_comment_fields_reads_key_value_lines_only():
    from arreg.calib.readings_csv import comment_fields
    fields = comment_fields(["made by a test", "lab: unc-lab", "receiver_serial: RX-1", "lab: other",
                             "x,y,z metres: in the transmitter frame"])
    assert fields == {"lab": "unc-lab", "receiver_serial": "RX-1"}


def test_written_files_get_ordinary_permissions(tmp_path):
    import os
    write_readings(tmp_path / "p.csv", Readings([0], ["tracker"], [[0, 0, 0]], [[1, 0, 0, 0]]))
    umask = os.umask(0)
    os.umask(umask)
    assert (tmp_path / "p.csv").stat().st_mode & 0o777 == 0o666 & ~umask
