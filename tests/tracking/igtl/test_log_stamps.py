"""The tracker log's optional t_sender_s column: written for readings with sender stamps, read back,
and a version-1 log unchanged."""
import io

import numpy as np
import pytest

from arreg.calib.errors import InputError
from arreg.tracking.fob.log import FORMAT_ID, FORMAT_ID_SENDER, LogWriter, read_log
from arreg.tracking.readings import TrackerReadings

Q = np.tile([1.0, 0, 0, 0], (3, 1))


def _batch(stamps=None):
    return TrackerReadings(np.array([1.0, 1.5, 2.0]), np.zeros(3, dtype=int), np.ones((3, 3)), Q,
                           t_sender_s=None if stamps is None else np.asarray(stamps, float))


def _write(tmp_path, batch, sender_stamps):
    path = tmp_path / "log.csv"
    with open(path, "w", encoding="utf-8") as f:
        LogWriter(f, {"port": "igtl://127.0.0.1:1/P", "device": "P"}, sender_stamps).write(batch)
    return path


def test_sender_stamps_round_trip_and_zero_is_not_set(tmp_path):
    path = _write(tmp_path, _batch([1.7e9 + 0.125, np.nan, 1.7e9 + 0.5]), True)
    text = path.read_text()
    assert f"# format={FORMAT_ID_SENDER}" in text and "qz,t_sender_s\n" in text and ",0.000000\n" in text
    log = read_log(path)
    np.testing.assert_array_equal(log.readings.t_sender_s, [1.7e9 + 0.125, np.nan, 1.7e9 + 0.5])
    assert log.meta["device"] == "P"


def test_a_version_1_log_is_unchanged_and_has_no_stamps(tmp_path):
    path = _write(tmp_path, _batch(), False)
    assert path.read_text().splitlines()[:1] == [f"# format={FORMAT_ID}"]
    assert "t_sender_s" not in path.read_text() and read_log(path).readings.t_sender_s is None


def test_batches_must_match_the_column():
    with pytest.raises(ValueError, match="lack sender stamps"):
        LogWriter(io.StringIO(), {}, sender_stamps=True).write(_batch())
    with pytest.raises(ValueError, match="have sender stamps"):
        LogWriter(io.StringIO(), {}).write(_batch([1, 2, 3]))


def test_a_stamp_column_under_the_old_id_is_a_one_line_error(tmp_path):
    path = _write(tmp_path, _batch([1, 2, 3]), True)
    path.write_text(path.read_text().replace(FORMAT_ID_SENDER, FORMAT_ID))
    with pytest.raises(InputError, match="line 7: header must be t_host_s,bird,x,y,z,qw,qx,qy,qz"):
        read_log(path)
