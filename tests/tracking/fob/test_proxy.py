"""The FOB proxy on a real pseudo-terminal: arreg's own host and a raw host read published poses."""
import os
import signal
import subprocess
import sys
import termios
import threading
import time
import tty

import numpy as np
import pytest

from arreg.calib import rotations as rot
from arreg.calib.errors import InputError
from arreg.tracking.fob.driver import FobDriver, FobError
from arreg.tracking.fob.pose_sources import LatestPoseSource
from arreg.tracking.fob.proxy import FobProxy, ProxyEmulator, emulator_config
from arreg.tracking.fob.records import Format
from arreg.tracking.fob.scaling import INCH_M, POSITION_FULL_SCALE_IN, UNIT_FULL_SCALE, step
from arreg.tracking.readings import TrackerReadings

from .conftest import fast_config
from .test_pty import _read

pytestmark = pytest.mark.timeout(30)

RATE_HZ = 103.3
#: corrected receiver2transmitter poses (lower hemisphere, Z down), one per bird
POSES = {0: ([0.31, -0.12, 0.42], rot.quat_from_euler_zyx(0.3, -0.2, 0.1)),
         2: ([0.55, 0.21, 0.38], rot.quat_from_euler_zyx(-1.1, 0.4, 2.0)),
         3: ([-0.74, 0.05, 0.61], rot.quat_from_euler_zyx(2.5, -0.7, -0.3))}


def _publish(proxy, birds, poses=POSES):
    for b in birds:
        proxy.publish(b, *poses[b], time.monotonic())


def _assert_poses(readings, birds, full_scale_in, poses=POSES, mirrored=False):
    """Positions within half a 14-bit step of the published ones, quaternions within one step.

    ``birds``: the readings' birds in order (None: any of ``poses``)."""
    if birds is not None:
        assert readings.bird.tolist() == birds
    pos_tol = step(full_scale_in * INCH_M) / 2 + 1e-9
    for b, p, q in zip(readings.bird, readings.position_m, readings.quat_wxyz):
        want = -np.array(poses[b][0]) if mirrored else np.array(poses[b][0])
        assert np.abs(p - want).max() <= pos_tol
        q_want = rot.canonical(poses[b][1])
        assert np.abs(rot.canonical(q) - q_want).max() <= step(UNIT_FULL_SCALE)


def _stream(fob, count):
    return TrackerReadings.concat(fob.readings(count))


@pytest.mark.parametrize("birds, ert, fs", [([0], False, POSITION_FULL_SCALE_IN["standard"]),
                                            ([2, 3], True, POSITION_FULL_SCALE_IN["ert"])])
def test_arreg_host_reads_the_published_poses_point_and_stream(tmp_path, birds, ert, fs):
    link = tmp_path / "fob"
    with FobProxy(link, birds, ert, RATE_HZ) as proxy:
        assert os.readlink(link) == proxy.slave_name
        _publish(proxy, birds)
        with FobDriver(str(link), fast_config(birds=len(birds), ert=ert)) as fob:
            fob.initialize()
            assert proxy.stats()["host_connected"]
            _assert_poses(fob.point(), birds, fs)
            stop = threading.Event()
            pusher = threading.Thread(target=_keep_publishing, args=(proxy, birds, stop), daemon=True)
            pusher.start()
            try:
                streamed = _stream(fob, 20 * len(birds))
            finally:
                stop.set()
                pusher.join()
        assert len(streamed) == 20 * len(birds) and set(streamed.bird.tolist()) == set(birds)
        _assert_poses(streamed, None, fs)
        stats = proxy.stats()
    assert not stats["host_connected"]
    assert stats["commands"]["POINT"] >= 2 and stats["commands"]["STREAM"] >= 1
    assert stats["records_out"] >= len(streamed) + len(birds)
    assert stats["bytes_in"] > 0 and stats["bytes_out"] > 0 and not stats["replaced_stale"]
    assert not os.path.lexists(link)  # close() removed the link


def _keep_publishing(proxy, birds, stop, period_s=0.01):
    while not stop.is_set():
        _publish(proxy, birds)
        stop.wait(period_s)


def test_formats_hemisphere_and_group_mode_from_the_corrected_pose(tmp_path):
    link = tmp_path / "fob"
    fs = POSITION_FULL_SCALE_IN["ert"]
    with FobProxy(link, [2, 3], True, RATE_HZ) as proxy:
        _publish(proxy, [2, 3])
        config = fast_config(birds=2, ert=True, format=Format.POSITION_ANGLES, hemisphere="upper")
        with FobDriver(str(link), config) as fob:  # group mode (the driver's flock start-up)
            fob.initialize()
            readings = fob.point()
        assert proxy.emulator.group
        assert [proxy.emulator.units[a].format for a in (2, 3)] == [Format.POSITION_ANGLES] * 2
        # the upper hemisphere sees the lower-hemisphere receivers mirrored through the transmitter
        assert readings.bird.tolist() == [2, 3]
        angle_tol = 2 * np.radians(step(180.0))
        for b, p, q in zip(readings.bird, readings.position_m, readings.quat_wxyz):
            assert np.abs(p + np.array(POSES[b][0])).max() <= step(fs * INCH_M) / 2 + 1e-9
            assert rot.angle_between_rad(q, POSES[b][1]) <= angle_tol
        with FobDriver(str(link), fast_config(birds=2, ert=True, hemisphere="lower")) as fob:
            fob.initialize()  # POSITION/QUATERNION again, back to the lower hemisphere
            _assert_poses(fob.point(), [2, 3], fs)


def test_a_raw_host_without_group_mode_addresses_each_bird(tmp_path):
    """RS232 TO FBB per bird, POSITION/QUATERNION for one, POSITION/ANGLES for the other."""
    link = tmp_path / "fob"
    with FobProxy(link, [2, 3], True, RATE_HZ) as proxy:
        _publish(proxy, [2, 3])
        fd = os.open(link, os.O_RDWR | os.O_NOCTTY)
        try:
            os.write(fd, bytes([0x50, 0x32, 3]))  # AUTO-CONFIG: the ERC and two birds
            time.sleep(0.1)
            os.write(fd, bytes([0xF2, 0x5D, 0xF3, 0x59, 0xF2, 0x42]))  # formats, POINT bird 2
            rec2 = _read(fd, 14, 1.0)
            os.write(fd, bytes([0xF3, 0x42]))  # power-up hemisphere forward: bird 3 (x < 0) mirrored
            rec3_forward = _read(fd, 12, 1.0)
            os.write(fd, bytes([0xF3, 0x4C, 0x0C, 0x00, 0xF3, 0x42]))  # HEMISPHERE lower, POINT
            rec3 = _read(fd, 12, 1.0)
            os.write(fd, bytes([0x01, 0x02, 0x4F, 0x23]))  # garbage, then EXAMINE group mode: off
            group = _read(fd, 1, 1.0)
            proxy.publish(3, [np.nan, 0.0, 0.0], rot.IDENTITY_WXYZ, time.monotonic())  # not sent
            os.write(fd, bytes([0xF3, 0x42]))
            rec3_again = _read(fd, 12, 1.0)
        finally:
            os.close(fd)
        stats = proxy.stats()
    assert stats["invalid_bytes"] == 2 and stats["rejected"] == 1 and rec3_again == rec3
    from arreg.tracking.fob.records import decode_pose, decode_words

    assert group == b"\x00" and rec2[0] & 0x80 and rec3[0] & 0x80
    p2, q2 = decode_pose(decode_words(list(rec2))[None], Format.POSITION_QUATERNION, 144.0)
    p3, q3 = decode_pose(decode_words(list(rec3))[None], Format.POSITION_ANGLES, 144.0)
    p3_forward, _ = decode_pose(decode_words(list(rec3_forward))[None], Format.POSITION_ANGLES, 144.0)
    tol = step(144.0 * INCH_M) / 2 + 1e-9
    assert np.abs(p3_forward[0] + POSES[3][0]).max() <= tol
    assert np.abs(p2[0] - POSES[2][0]).max() <= tol and np.abs(p3[0] - POSES[3][0]).max() <= tol
    assert rot.angle_between_rad(q2[0], POSES[2][1]) < 1e-3
    assert rot.angle_between_rad(q3[0], POSES[3][1]) < 1e-3


def test_before_the_first_reading_point_is_silent_and_start_up_succeeds(tmp_path):
    link = tmp_path / "fob"
    with FobProxy(link, [0], False, RATE_HZ) as proxy:
        with FobDriver(str(link), fast_config()) as fob:
            fob.initialize()  # its start-up POINT gets nothing, and no error code
            with pytest.raises(FobError, match="POINT"):
                fob.point()
            assert fob.error_code() == 0
            _publish(proxy, [0])
            _assert_poses(fob.point(), [0], POSITION_FULL_SCALE_IN["standard"])


def _stream_while_publishing(link, n, publish_one):
    """A FOB host streams ``n`` records from a one-bird proxy while a thread calls
    ``publish_one(proxy, k)`` for k = 0..n-1 at 100 Hz; the readings and the proxy's stats."""
    with FobProxy(link, [0], False, RATE_HZ) as proxy:
        proxy.publish(0, [0.1, 0.0, 0.3], rot.IDENTITY_WXYZ, time.monotonic())
        with FobDriver(str(link), fast_config()) as fob:
            fob.initialize()

            def publisher():
                deadline = time.monotonic() + 5.0
                while not proxy.stats()["streaming"] and time.monotonic() < deadline:
                    time.sleep(0.005)  # readings() flushes the port before it sends STREAM
                t0 = time.monotonic()
                for k in range(n):
                    time.sleep(max(0.0, t0 + k / 100.0 - time.monotonic()))
                    publish_one(proxy, k)

            pusher = threading.Thread(target=publisher, daemon=True)
            pusher.start()
            readings = _stream(fob, n)
            pusher.join()
        return readings, proxy.stats()


def test_stream_follows_publications_one_record_each_with_small_delay(tmp_path):
    """Publish at 100 Hz: every reading goes out once, in order; measure publish -> record."""
    n = 300
    published_at = {}

    def publish(proxy, k):
        published_at[k] = time.monotonic()  # x encodes k, 1 mm apart (step 0.11 mm)
        proxy.publish(0, [0.1 + 0.001 * k, 0.0, 0.3], rot.IDENTITY_WXYZ, published_at[k])

    readings, stats = _stream_while_publishing(tmp_path / "fob", n, publish)
    k = np.round((readings.position_m[:, 0] - 0.1) / 0.001).astype(int)
    assert k.tolist() == list(range(n))  # none repeated, none skipped
    host_ms = 1e3 * (readings.t_host_s - np.array([published_at[i] for i in k]))
    write_ms = stats["latency_ms"]
    print(f"\npublish -> record written: p50 {write_ms['p50']:.3f} ms, p99 {write_ms['p99']:.3f} ms; "
          f"publish -> host read: p50 {np.percentile(host_ms, 50):.3f} ms, p99 {np.percentile(host_ms, 99):.3f} ms")
    assert write_ms["n"] >= n
    assert write_ms["p50"] < 2.0 and np.percentile(host_ms, 50) < 3.0  # the grid would give ~5 ms


def test_the_latency_runs_from_the_time_the_caller_names(tmp_path):
    """``arreg serve`` passes the reading's read time: stats() then report read -> record written."""
    before_s = 0.040  # the reading was read 40 ms before it was published

    def publish(proxy, k):
        t_read = time.monotonic() - before_s
        proxy.publish(0, [0.1 + 0.001 * k, 0.0, 0.3], rot.IDENTITY_WXYZ, t_read, latency_from_s=t_read)

    _, stats = _stream_while_publishing(tmp_path / "fob", 20, publish)
    latency = stats["latency_ms"]
    assert latency["n"] >= 20
    assert 1e3 * before_s <= latency["p50"] < 1e3 * before_s + 2.0


def test_a_live_link_is_refused_and_close_removes_the_link(tmp_path):
    link = tmp_path / "fob"
    proxy = FobProxy(link, [1], False, RATE_HZ).start()
    slave = proxy.slave_name
    with pytest.raises(InputError, match="live pseudo-terminal") as err:
        FobProxy(link, [1], False, RATE_HZ)
    assert "\n" not in str(err.value) and os.readlink(link) == slave  # the first keeps its link
    proxy.close()
    proxy.close()  # idempotent
    assert not os.path.lexists(link) and not os.path.exists(slave)


@pytest.mark.parametrize("make", ["file", "dir", "other link"])
def test_a_link_path_that_is_not_a_stale_pty_link_is_refused_in_one_line(tmp_path, make):
    link = tmp_path / "fob"
    if make == "file":
        link.write_text("keep me")
    elif make == "dir":
        link.mkdir()
    else:
        link.symlink_to("/dev/null")
    with pytest.raises(InputError) as err:
        FobProxy(link, [0], False, RATE_HZ)
    message = str(err.value)
    assert "\n" not in message and str(link) in message
    assert os.path.lexists(link) and (make != "file" or link.read_text() == "keep me")


def test_a_stale_link_of_a_killed_process_is_replaced(tmp_path):
    link = tmp_path / "fob"
    code = ("import sys, time; from arreg.tracking.fob.proxy import FobProxy; "
            "p = FobProxy(sys.argv[1], [0], False, 103.3).start(); print(p.slave_name, flush=True); time.sleep(60)")
    child = subprocess.Popen([sys.executable, "-c", code, str(link)], stdout=subprocess.PIPE, text=True)
    try:
        old = child.stdout.readline().strip()
        assert os.readlink(link) == old
    finally:
        child.send_signal(signal.SIGKILL)
        child.wait(timeout=10)
        child.stdout.close()
    assert os.path.islink(link) and not os.path.exists(old)  # left behind, its pty gone
    with pytest.raises(InputError, match="stale"):
        FobProxy(link, [0], False, RATE_HZ, replace_stale=False)
    with FobProxy(link, [0], False, RATE_HZ) as proxy:
        assert proxy.stats()["replaced_stale"] and os.readlink(link) == proxy.slave_name
        _publish(proxy, [0])
        with FobDriver(str(link), fast_config()) as fob:
            fob.initialize()
            _assert_poses(fob.point(), [0], POSITION_FULL_SCALE_IN["standard"])


def test_birds_that_are_not_a_flock_are_refused():
    for birds, ert in (([0], True), ([1, 3], False), ([1, 2], True), ([], False)):
        with pytest.raises(InputError, match="birds"):
            FobProxy("/nonexistent/fob", birds, ert, RATE_HZ)


def test_latest_pose_source_reports_the_last_publication_copied():
    source = LatestPoseSource(RATE_HZ)
    assert not source.has([2])
    assert np.allclose(source.poses_at(0.0, [2])[0][0], LatestPoseSource.DEFAULT[0])
    buffer = np.array([0.1, 0.2, 0.3])
    source.publish(2, buffer, [2.0, 0, 0, 0], 5.0)
    buffer[:] = 9.0  # the caller reuses its buffer
    (p, q), = source.poses_at(123.0, [2])
    assert source.has([2]) and p.tolist() == [0.1, 0.2, 0.3] and q.tolist() == [1.0, 0, 0, 0]
    assert source.latest(2)[2] == 5.0


def _stream_emulator(birds, ert, setup=b""):
    """A proxy emulator (no pty) streaming in group mode, on a device clock the test drives."""
    config = emulator_config(birds, ert)
    source = LatestPoseSource(RATE_HZ)
    emu = ProxyEmulator(source, config)
    if not config.is_standalone:
        emu.receive(bytes([0x50, 0x32, len(birds) + int(ert)]) + bytes([0x50, 0x23, 0x01]), 0.0)
    for b in birds:
        source.publish(b, *POSES[b], 0.0)
    emu.receive(setup + b"@", 0.0)
    return emu, source


def _push(emu, source, bird, t_s, position_m=None):
    source.publish(bird, POSES[bird][0] if position_m is None else position_m, POSES[bird][1], t_s)
    emu.published.append((bird, *source.latest(bird)[:2], t_s))


def test_a_group_streams_when_every_bird_has_a_reading_or_one_period_after_a_silent_one():
    emu, source = _stream_emulator([2, 3], True)
    n_bytes = 2 * 13  # POSITION/ANGLES: 6 words and the address byte per bird
    _push(emu, source, 2, 0.1)
    assert emu.output_until(0.1) == b""  # waits for bird 3
    _push(emu, source, 3, 0.1)
    out = emu.output_until(0.1)
    assert len(out) == n_bytes and out[12] == 2 and out[-1] == 3  # 13 bytes per bird
    _push(emu, source, 2, 0.2)  # bird 3's reading lost on the real link
    assert emu.output_until(0.2) == b""
    assert emu.next_output_time() == pytest.approx(0.2 + 1 / RATE_HZ)
    assert len(emu.output_until(0.2 + 1 / RATE_HZ)) == n_bytes  # sent with bird 3's latest pose
    emu.receive(b"?", 0.3)  # STREAM STOP: readings no longer go out
    _push(emu, source, 2, 0.3)
    _push(emu, source, 3, 0.3)
    assert emu.output_until(0.4) == b"" and emu.next_output_time() is None


def test_report_rate_keeps_every_nth_reading():
    emu, source = _stream_emulator([0], False, setup=b"R")  # REPORT RATE 2
    sent = []
    for k in range(10):
        _push(emu, source, 0, 0.01 * (k + 1))
        sent.append(len(emu.output_until(0.01 * (k + 1))))
    assert sent == [0, 12] * 5


def test_a_vrpn_style_host_reads_corrected_poses(tmp_path):
    """VRPN's start-up byte for byte, raw termios, while the service publishes at ~100 Hz."""
    link = tmp_path / "fob"
    with FobProxy(link, [2, 3], True, RATE_HZ) as proxy:
        stop = threading.Event()
        pusher = threading.Thread(target=_keep_publishing, args=(proxy, [2, 3], stop), daemon=True)
        pusher.start()
        fd = os.open(link, os.O_RDWR | os.O_NOCTTY)
        try:
            tty.setraw(fd)
            os.write(fd, b"B")
            time.sleep(0.05)
            os.write(fd, bytes([0x50, 0x32, 3]))
            time.sleep(0.2)
            setup = bytes([0x50, 0x23, 0x01])
            for addr in (2, 3):
                setup += bytes([0xF0 + addr, 0x5D, 0xF0 + addr, 0x4C, 0x0C, 0x00])
            os.write(fd, setup)
            termios.tcflush(fd, termios.TCIFLUSH)
            os.write(fd, bytes([0x4F, 0x24]))
            status = _read(fd, 14, 0.5)
            assert len(status) == 14 and all(status[a - 1] & 0xC0 == 0xC0 for a in (1, 2, 3))
            os.write(fd, bytes([0x4F, 0x02, 0x4F, 0x06]))
            assert len(_read(fd, 4, 0.5)) == 4
            os.write(fd, b"@")
            data = _read(fd, 15 * 40, 2.0)
            os.write(fd, b"BG")
        finally:
            os.close(fd)
            stop.set()
            pusher.join()
    from arreg.tracking.fob.records import decode_pose, decode_words

    start = next(i for i, b in enumerate(data) if b & 0x80)
    records = [data[i:i + 15] for i in range(start, len(data) - 14, 15)]
    assert len(records) >= 38 and all(r[0] & 0x80 for r in records)
    assert {r[14] for r in records} == {2, 3}
    for r in records:  # VRPN reads the quaternion as is: the conjugate of receiver2transmitter
        p, q = decode_pose(decode_words(list(r[:14]))[None], Format.POSITION_QUATERNION, 144.0, "as-is")
        assert np.abs(p[0] - POSES[r[14]][0]).max() <= step(144.0 * INCH_M) / 2 + 1e-9
        assert rot.angle_between_rad(rot.quat_conjugate(q[0]), POSES[r[14]][1]) < 1e-3


def test_readings_drained_late_each_go_out_with_their_own_pose():
    """A serving thread woken late (GIL, load) still sends every reading, none repeated."""
    from arreg.tracking.fob.parser import StreamParser
    from arreg.tracking.fob.records import Layout, decode_pose

    emu, source = _stream_emulator([2, 3], True, setup=bytes([0xF2, 0x5D, 0xF3, 0x5D]))
    xs = [0.30, 0.31, 0.32]
    for x in xs:  # three readings of each bird before the serving thread runs
        _push(emu, source, 2, 0.1, [x, 0.0, 0.4])
        _push(emu, source, 3, 0.1, [x, 0.1, 0.4])
    _push(emu, source, 2, 0.1, [0.33, 0.0, 0.4])  # then bird 2 alone twice: its pending one goes first
    _push(emu, source, 2, 0.1, [0.34, 0.0, 0.4])
    parser = StreamParser(Layout(Format.POSITION_QUATERNION, group=True))
    batch = parser.feed(emu.output_until(0.1))
    p, _ = decode_pose(batch.words, Format.POSITION_QUATERNION, 144.0)
    got = list(zip(batch.address.tolist(), np.round(p[:, 0], 3).tolist()))
    assert got == [(2, 0.30), (3, 0.30), (2, 0.31), (3, 0.31), (2, 0.32), (3, 0.32), (2, 0.33), (3, 0.32)]
