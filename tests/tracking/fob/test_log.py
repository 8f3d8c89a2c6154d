"""The tracker log: batches in, one batch back, the file boundary's checks; recording into it."""
import numpy as np
import pytest
from numpy.testing import assert_allclose

from arreg.calib import rotations as rot
from arreg.calib.errors import InputError
from arreg.tracking.fob.driver import FobConfig, FobDriver
from arreg.tracking.fob.log import LogWriter, read_log, record_log
from arreg.tracking.readings import TrackerReadings

HEADER = "# format=arreg-fob-log-1\nt_host_s,bird,x,y,z,qw,qx,qy,qz\n"


def _batch(rng, n=5, t0=1.0) -> TrackerReadings:
    return TrackerReadings(t0 + 0.01 * np.arange(n), np.full(n, 2), rng.uniform(-1, 1, (n, 3)),
                           rot.canonical(rot.normalize(rng.normal(size=(n, 4)))))


def test_batches_written_are_the_batch_read_back(tmp_path, rng):
    a, b = _batch(rng), _batch(rng, 3, t0=2.0)
    path = tmp_path / "log.csv"
    with open(path, "w") as f:
        w = LogWriter(f, {"port": "sim://", "video_fps": "30.0"})
        w.write(a)
        w.write(b)
    assert w.rows == 8
    log = read_log(path)
    assert log.meta["port"] == "sim://" and log.meta["frame"] == "receiver2transmitter"
    assert isinstance(log.readings, TrackerReadings) and len(log) == 8 and log.readings.bird.tolist() == [2] * 8
    both = TrackerReadings.concat([a, b])
    assert_allclose(log.readings.t_host_s, both.t_host_s, atol=5e-7)
    assert_allclose(log.readings.position_m, both.position_m, atol=5e-7)
    assert_allclose(log.readings.quat_wxyz, both.quat_wxyz, atol=1e-6)
    assert_allclose(np.linalg.norm(log.readings.quat_wxyz, axis=1), 1.0, atol=1e-12)  # normalised at the boundary


def test_writer_refuses_readings_it_cannot_hold(rng):
    import io

    w = LogWriter(io.StringIO(), {})
    batch = _batch(rng)
    with pytest.raises(ValueError, match="position and orientation"):
        w.write(TrackerReadings(batch.t_host_s, batch.bird, batch.position_m, None))
    with pytest.raises(ValueError, match="not tip2base"):
        w.write(TrackerReadings(batch.t_host_s, batch.bird, batch.position_m, batch.quat_wxyz, src="tip", dst="base"))


def test_read_log_rejects_bad_lines(tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text(HEADER + "1,2,0,0,0,1,0,0\n")
    with pytest.raises(InputError, match="line 3: expected 9 fields, got 8"):
        read_log(path)
    path.write_text("t_host_s,bird,x,y,z,qw,qx,qy,qz\n")
    with pytest.raises(InputError, match="not an arreg tracker log"):
        read_log(path)
    path.write_text(HEADER + "1,2,0,0,0,1,0,0,0\n2,2,0,0,0,1,0,0,0\n1.5,2,0,0,0,1,0,0,0\n")
    with pytest.raises(InputError, match="line 5: time goes backwards"):
        read_log(path)


def test_read_log_normalises_written_digits_and_rejects_a_corrupt_quaternion(tmp_path):
    path = tmp_path / "log.csv"
    path.write_text(HEADER + "1,2,0,0,0,0.7071068,0,0.7071068,0\n2,2,0,0,0,1.0004,0,0,0\n")
    assert_allclose(np.linalg.norm(read_log(path).readings.quat_wxyz, axis=1), 1.0, atol=1e-12)
    path.write_text(HEADER + "1,2,0,0,0,1,0,0,0\n2,2,0,0,0,1.01,0,0,0\n")
    with pytest.raises(InputError, match="line 4: quaternion is not unit length"):
        read_log(path)


def test_record_log_writes_exactly_count_readings_of_every_bird(tmp_path):
    fob = FobDriver("sim://ideal?birds=2&ert=1&seed=3", FobConfig(birds=2, ert=True))
    fob.initialize()
    seen = []
    summary = record_log(fob, tmp_path / "log.csv", 7, "sim://ideal", on_readings=seen.append)
    fob.close()
    log = read_log(tmp_path / "log.csv")
    assert summary.rows == len(log) == sum(len(b) for b in seen) == 7 and summary.error is None
    assert log.meta["port"] == "sim://ideal" and log.meta["birds"] == "2,3" and log.meta["quaternion"] == "conjugate"
    assert log.readings.bird.tolist() == [2, 3, 2, 3, 2, 3, 2]
    assert summary.to_json()["rows"] == 7 and summary.to_json()["events"] == []
