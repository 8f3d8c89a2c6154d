"""Driver and a third-party host against the emulator over a real pseudo-terminal (seconds)."""
import os
import select
import termios
import time
import tty

import numpy as np
import pytest
from numpy.testing import assert_allclose

from arreg.tracking.fob.driver import FobDriver
from arreg.tracking.fob.faults import Faults
from arreg.tracking.fob.pty_link import PtyServer
from arreg.tracking.readings import TrackerReadings

from .conftest import fast_config, head_emulator


@pytest.fixture
def flock_link(tmp_path):
    emu = head_emulator(birds=2, ert=True, baud=115200, faults=Faults(seed=2))
    path = tmp_path / "fob"
    with PtyServer(emu, path) as link:
        yield emu, path, link
    assert not path.exists()  # the symlink is cleaned up


def test_driver_start_up_point_stream_group_mode_ert_and_reopen(flock_link):
    emu, path, link = flock_link
    assert path.is_symlink() and os.readlink(path).startswith("/dev/pts/")
    for _ in range(2):  # close and reopen the port: the emulator keeps serving
        with FobDriver(str(path), fast_config(birds=2, ert=True)) as fob:
            fob.initialize()
            assert fob.point().bird.tolist() == [2, 3]
            readings = TrackerReadings.concat(fob.readings(100))
        t = readings.t_host_s[::2]
        assert set(readings.birds()) == {2, 3}
        assert_allclose(49 / (t[-1] - t[0]), emu.measurement_rate_hz, rtol=0.1)
        assert np.max(np.diff(t)) < 0.05  # no gaps
        assert fob.parser.resyncs == 0
    deadline = time.monotonic() + 1.0
    while not emu.asleep and time.monotonic() < deadline:  # the server thread handles the bytes
        time.sleep(0.01)
    assert emu.asleep  # SLEEP on close


@pytest.mark.slow
def test_injected_faults_are_recovered_over_the_pty(flock_link, caplog):
    emu, path, link = flock_link
    with FobDriver(str(path), fast_config(birds=2, ert=True, stall_s=0.5)) as fob:
        fob.initialize()
        emu.faults.corrupt_prob = 0.01
        emu.faults.stall(link.now() + 0.2, 0.8)
        readings = TrackerReadings.concat(fob.readings(150))
        emu.faults.corrupt_prob = 0.0
    assert len(readings) == 150
    assert fob.parser.resyncs > 0 and fob.reinitialisations >= 1
    assert "re-initialising" in caplog.text


def _read(fd, n, timeout):
    out = bytearray()
    deadline = time.monotonic() + timeout
    while len(out) < n and time.monotonic() < deadline:
        r, _, _ = select.select([fd], [], [], max(0.0, deadline - time.monotonic()))
        if r:
            out += os.read(fd, n - len(out))
    return bytes(out)


def test_a_vrpn_style_host_drives_it_unmodified(flock_link):
    """VRPN's start-up, byte for byte, with raw termios and no arreg code on the host side."""
    emu, path, link = flock_link
    fd = os.open(path, os.O_RDWR | os.O_NOCTTY)
    try:
        tty.setraw(fd)
        n_sensors = 2
        os.write(fd, b"B")
        time.sleep(0.1)
        os.write(fd, bytes([0x50, 0x32, n_sensors + 1]))  # AUTO-CONFIG, the ERC counts
        time.sleep(0.3)  # VRPN waits ~10 s on hardware
        setup = bytes([0x50, 0x23, 0x01])
        for addr in range(2, 2 + n_sensors):
            setup += bytes([0xF0 + addr, 0x5D, 0xF0 + addr, 0x4C, 0x0C, 0x00])
        os.write(fd, setup)
        termios.tcflush(fd, termios.TCIFLUSH)
        os.write(fd, bytes([0x4F, 0x24]))
        status = _read(fd, 14, 0.5)
        assert len(status) == 14
        assert all(status[a - 1] & 0xC0 == 0xC0 for a in (1, 2, 3))
        os.write(fd, bytes([0x4F, 0x02, 0x4F, 0x06]))
        assert len(_read(fd, 4, 0.5)) == 4
        os.write(fd, b"@")
        data = _read(fd, 15 * 40, 2.0)
        records = []
        i = 0
        while i + 15 <= len(data):
            if not data[i] & 0x80:
                i += 1
                continue
            rec = data[i:i + 15]
            words = [((rec[k + 1] << 9) | (rec[k] << 2)) & 0xFFFF for k in range(0, 14, 2)]
            words = [w - 0x10000 if w & 0x8000 else w for w in words]
            records.append((rec[14], [w * 144.0 / 32768 * 0.0254 for w in words[:3]], [w / 32768 for w in words[3:]]))
            i += 15
        assert len(records) >= 38 and {r[0] for r in records} == {2, 3}
        for _, pos, quat in records:
            assert 0.3 < pos[0] < 0.6 and 0.35 < pos[2] < 0.65  # the head motion, lower hemisphere
            assert abs(np.linalg.norm(quat) - 1) < 1e-3
        os.write(fd, b"BG")
        deadline = time.monotonic() + 1.0
        while not emu.asleep and time.monotonic() < deadline:
            time.sleep(0.01)
        assert emu.asleep
    finally:
        os.close(fd)


def test_busy_port_is_an_input_error(flock_link):
    from arreg.calib.errors import InputError
    from arreg.tracking.fob.driver import open_port

    _, path, _ = flock_link
    first = open_port(str(path))
    try:
        with pytest.raises(InputError, match="port busy"):
            open_port(str(path))
    finally:
        first.close()
