"""IgtlTracker against a loopback sender: units, frames, filtering, drops, stamps, reconnection, timeouts."""
import math
import socket
import time

import numpy as np
import pytest

from arreg.calib import rotations as rot
from arreg.calib.errors import InputError
from arreg.tracking.igtl.client import IgtlTracker
from arreg.tracking.readings import TrackerReadings
from arreg.tracking.tracker_port import TrackerError, open_tracker
from tests.igtl_servers import LoopbackSender, transform_bytes
from tests.tracking.igtl.test_wire import _with_header

pytestmark = pytest.mark.timeout(30)

Q_WXYZ = rot.normalize(np.array([0.9, 0.1, -0.3, 0.2]))


def _matrix(t_mm, q_wxyz=Q_WXYZ):
    m = np.eye(4)
    m[:3, :3], m[:3, 3] = rot.matrix_from_quat(q_wxyz), t_mm
    return m


@pytest.fixture
def sender():
    with LoopbackSender() as s:
        yield s


def _read(tracker, n) -> TrackerReadings:
    return TrackerReadings.concat(tracker.readings(n))


def test_transform_millimetres_become_metres_with_the_sender_stamp(sender):
    with open_tracker(f"{sender.url_base}/ProbeToTracker", timeout_s=5) as tracker:
        sender.wait_for_client()
        for i in range(4):
            sender.send_transform("ProbeToTracker", _matrix([100.0 + i, -20.0, 350.0]), 1.7e9 + 0.25 * i)
        got = _read(tracker, 4)
        assert isinstance(tracker, IgtlTracker) and (got.src, got.dst) == ("receiver", "transmitter")
    np.testing.assert_allclose(got.position_m, [[0.1 + 0.001 * i, -0.02, 0.35] for i in range(4)], atol=1e-7)
    np.testing.assert_allclose(got.quat_wxyz, np.tile(Q_WXYZ, (4, 1)), atol=1e-6)
    np.testing.assert_allclose(got.t_sender_s, 1.7e9 + 0.25 * np.arange(4), atol=1e-6)
    assert np.all(np.diff(got.t_host_s) >= 0) and np.all(got.bird == 0)


def test_units_m_reads_metres_and_frames_are_the_callers(sender):
    with open_tracker(f"{sender.url_base}/MarkerToTracker?units=m", src="marker", dst="tracker") as tracker:
        sender.wait_for_client()
        sender.send_transform("MarkerToTracker", _matrix([0.1, 0.2, 0.3]))
        got = _read(tracker, 1)
    np.testing.assert_allclose(got.position_m, [[0.1, 0.2, 0.3]], rtol=1e-6)
    assert (got.src, got.dst) == ("marker", "tracker") and math.isnan(got.t_sender_s[0])  # stamp 0: not set


def test_position_scalar_last_becomes_w_first(sender):
    with open_tracker(f"{sender.url_base}/Probe") as tracker:
        sender.wait_for_client()
        w, x, y, z = Q_WXYZ
        sender.send_position("Probe", (10.0, 20.0, 30.0), (x, y, z, w), 42.0)
        got = _read(tracker, 1)
    np.testing.assert_allclose(got.quat_wxyz[0], Q_WXYZ, atol=1e-6)
    np.testing.assert_allclose(got.position_m[0], [0.01, 0.02, 0.03], atol=1e-7)
    assert got.t_sender_s[0] == pytest.approx(42.0)


def test_other_devices_and_broken_poses_are_dropped_and_counted(sender):
    with open_tracker(f"{sender.url_base}/Probe") as tracker:
        sender.wait_for_client()
        bad = [np.diag([2.0, 1, 1, 1]), np.diag([-1.0, 1, 1, 1]), _matrix([np.nan, 0, 0]), _matrix([np.inf, 0, 0])]
        for m in bad:
            sender.send_transform("Probe", m)
            sender.send_transform("Reference", _matrix([0, 0, 0]))
        sender.send_position("Probe", (0, 0, 0), (0, 0, 0, 2.0))  # not a unit quaternion
        sender.send_transform("Probe", _matrix([1.0, 2.0, 3.0]))
        got = _read(tracker, 1)
        health = tracker.health()
    np.testing.assert_allclose(got.position_m, [[0.001, 0.002, 0.003]], atol=1e-7)
    assert health["dropped"]["not_rigid"] == 5 and health["dropped"]["other_device"] == 4
    assert health["devices"] == {"Probe": 6, "Reference": 4} and health["readings"] == 1


def test_garbage_on_the_socket_is_dropped_and_later_messages_arrive(sender):
    good = _matrix([5.0, 5.0, 5.0])
    with open_tracker(f"{sender.url_base}/Probe") as tracker:
        sender.wait_for_client()
        sender.send_transform("Probe", good, 1.0)
        sender.send(b"\x00\x01GARBAGE-not-a-header" + bytes(80))  # a wrong header
        sender.send_transform("Probe", good, 2.0)
        sender.send(_with_header(transform_bytes("Probe", good), body_size=1 << 30))  # a body size that lies
        sender.send_transform("Probe", good, 3.0)
        sender.send(_with_header(transform_bytes("Probe", good), crc=1))  # a CRC mismatch
        sender.send_transform("Probe", good, 4.0)
        got = _read(tracker, 4)
        dropped = tracker.health()["dropped"]
    np.testing.assert_allclose(got.t_sender_s, [1, 2, 3, 4])
    assert (dropped["bad_header"], dropped["bad_size"], dropped["bad_crc"]) == (1, 1, 1)


@pytest.mark.timeout(30)
def test_a_server_that_goes_away_and_comes_back_is_an_event_and_readings_resume(sender):
    with open_tracker(f"{sender.url_base}/Probe") as tracker:
        sender.wait_for_client()
        sender.send_transform("Probe", _matrix([1.0, 0, 0]), 1.0)
        first = _read(tracker, 1)
        sender.stop()  # listener and connection gone: reconnects are refused meanwhile
        time.sleep(0.4)
        sender.start()
        sender.wait_for_client()
        sender.send_transform("Probe", _matrix([2.0, 0, 0]), 2.0)
        after = _read(tracker, 1)
        health = tracker.health()
    (event,) = health["events"]
    assert event["kind"] == "server-lost" and "reconnected" in event["detail"] and event["attempts"] >= 1
    assert event["last_record_t_s"] == first.t_host_s[0] and event["first_record_t_s"] == after.t_host_s[0]
    assert event["gap_s"] > 0.3 and health["reconnections"] == 1 and after.t_sender_s[0] == 2.0


def test_a_server_that_never_comes_back_ends_in_one_line(sender):
    tracker = IgtlTracker(f"{sender.url_base}/Probe", recover_timeout_s=0.3)
    try:
        sender.wait_for_client()
        sender.stop()
        with pytest.raises(TrackerError, match="went away .* not back within 0.3 s") as err:
            _read(tracker, 1)
        assert "\n" not in str(err.value)
    finally:
        tracker.close()


def test_a_device_that_never_arrives_names_those_that_did(sender):
    with open_tracker(f"{sender.url_base}/Stylus", timeout_s=0.5) as tracker:
        sender.wait_for_client()
        sender.send_transform("ProbeToTracker", _matrix([0, 0, 0]))
        sender.send_transform("ReferenceToTracker", _matrix([0, 0, 0]))
        t0 = time.monotonic()
        with pytest.raises(InputError) as err:  # a wrong device name is bad input, not a device failure
            _read(tracker, 1)
    text = str(err.value)
    assert 0.3 < time.monotonic() - t0 < 2.0 and "\n" not in text
    assert "'Stylus' within 0.5 s" in text and "'ProbeToTracker' (1), 'ReferenceToTracker' (1)" in text


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_nobody_listening_is_one_line_after_the_connect_timeout():
    port = _free_port()
    t0 = time.monotonic()
    with pytest.raises(InputError) as err:  # a wrong address is bad input
        open_tracker(f"igtl://127.0.0.1:{port}/Probe", timeout_s=0.4)
    assert 0.2 < time.monotonic() - t0 < 2.0
    assert str(err.value) == (f"igtl://127.0.0.1:{port}/Probe: cannot connect to 127.0.0.1:{port} within 0.4 s "
                              "(connection refused: nobody listening)")


def test_readings_are_batches_of_what_arrived_and_the_rest_stays_queued(sender):
    with open_tracker(f"{sender.url_base}/Probe") as tracker:
        sender.wait_for_client()
        for i in range(6):
            sender.send_transform("Probe", _matrix([i, 0, 0]), float(i + 1))
        time.sleep(0.2)
        assert len(_read(tracker, 4)) == 4
        rest = next(tracker.readings())
    np.testing.assert_allclose(rest.t_sender_s, [5, 6])  # nothing lost between calls


def test_close_stops_the_receiver_thread(sender):
    tracker = open_tracker(f"{sender.url_base}/Probe")
    tracker.close()
    assert not tracker._thread.is_alive() and list(tracker.readings()) == []


def test_fob_options_on_an_igtl_port_are_an_input_error():
    with pytest.raises(InputError, match="are for a Flock of Birds"):
        open_tracker("igtl://127.0.0.1:1/Probe", birds=2)
