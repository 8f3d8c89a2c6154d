"""IgtlServer on loopback: pyigtl and IgtlTracker clients, mid-stream joins, connect/disconnect
cycles, a client that never reads, garbage from a client, the port in use; transform_message
against pyigtl's packing."""
import socket
import struct
import threading
import time

import numpy as np
import pyigtl
import pytest

from arreg.calib import rotations as rot
from arreg.calib.errors import InputError
from arreg.tracking.igtl import server as server_module
from arreg.tracking.igtl.client import IgtlTracker
from arreg.tracking.igtl.server import IgtlServer, transform_message
from arreg.tracking.igtl.wire import HEADER, HEADER_SIZE, MessageReader, pack_message, sender_stamp
from arreg.tracking.readings import TrackerReadings

pytestmark = pytest.mark.timeout(30)

Q_WXYZ = rot.normalize(np.array([0.8, -0.2, 0.3, 0.4]))


def _matrix_mm(i: float, q_wxyz=Q_WXYZ) -> np.ndarray:
    m = np.eye(4)
    m[:3, :3], m[:3, 3] = rot.matrix_from_quat(q_wxyz), [i, -250.5, 400.25]
    return m


def _connect(port: int, rcvbuf: int | None = None) -> socket.socket:
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    if rcvbuf is not None:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf)  # before connect: sets the window
    sock.settimeout(5.0)
    sock.connect(("127.0.0.1", port))
    return sock


def _receive(sock: socket.socket, n: int, reader: MessageReader | None = None, timeout_s: float = 5.0) -> list:
    """The next ``n`` messages framed from ``sock`` (fails after ``timeout_s``)."""
    reader = reader or MessageReader()
    out, deadline = [], time.monotonic() + timeout_s
    while len(out) < n:
        sock.settimeout(max(deadline - time.monotonic(), 0.001))
        data = sock.recv(1 << 16)
        assert data, f"the server closed the connection after {len(out)} of {n} messages"
        out += reader.feed(data)
    assert len(out) == n, f"{len(out) - n} messages more than expected"
    return out


def _index(message) -> int:
    """The index a test wrote into the TX of its TRANSFORM."""
    return int(round(struct.unpack(">12f", message.content)[9]))


def _until(predicate, timeout_s: float = 5.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not predicate():
        assert time.monotonic() < deadline, "timed out waiting"
        time.sleep(0.002)


@pytest.fixture
def server():
    with IgtlServer("127.0.0.1", 0) as s:
        yield s


# --- transform_message ------------------------------------------------------------------

@pytest.mark.parametrize("t_sender_s", [None, 1_766_000_000.0])
def test_transform_message_is_pyigtls_bytes(t_sender_s):
    m = _matrix_mm(123.456)
    ours = transform_message("ReceiverToTrackerRaw", m, t_sender_s)
    theirs = pyigtl.TransformMessage(m, device_name="ReceiverToTrackerRaw",
                                     timestamp=0.0 if t_sender_s is None else t_sender_s).pack()
    assert ours == theirs and len(ours) == HEADER_SIZE + 48


def test_transform_message_with_a_fractional_stamp_decodes_as_pyigtls():
    m, t = _matrix_mm(-7.25), 1_766_123_456.123456
    ours = transform_message("Probe", m, t)
    theirs = pyigtl.TransformMessage(m, device_name="Probe", timestamp=t).pack()
    # pyigtl truncates the stamp to nanoseconds before its fraction: the stamps differ by < 2 ns
    assert ours[:36] == theirs[:36] and ours[44:] == theirs[44:]
    ours_fields = pyigtl.MessageBase.parse_header(ours[:HEADER_SIZE])
    assert ours_fields["device_name"] == "Probe" and ours_fields["message_type"] == "TRANSFORM"
    assert ours_fields["timestamp"] == pytest.approx(t, abs=2e-9)
    message = pyigtl.TransformMessage()
    message.unpack(ours_fields, ours[HEADER_SIZE:])
    np.testing.assert_allclose(message.matrix, m, rtol=1e-7, atol=1e-5)  # float32 on the wire
    assert HEADER.unpack_from(ours)[3] == sender_stamp(t)


def test_transform_message_refuses_long_or_non_ascii_names_and_bad_shapes():
    # pyigtl would cut this name to "ReceiverToTransmitte" without a word (struct's "20s")
    with pytest.raises(InputError, match="21 bytes; OpenIGTLink's field holds 20") as long_name:
        transform_message("ReceiverToTransmitter", np.eye(4), None)
    assert str(long_name.value).startswith("ReceiverToTransmitter: ") and "\n" not in str(long_name.value)
    assert len(transform_message("R" * 20, np.eye(4), None)) == HEADER_SIZE + 48
    with pytest.raises(InputError, match="ASCII"):
        transform_message("Sondé", np.eye(4), None)
    with pytest.raises(ValueError, match="4x4"):
        transform_message("Probe", np.eye(3), None)


# --- clients as 3D Slicer and arreg connect ---------------------------------------------

def test_pyigtl_clients_and_igtl_tracker_receive_device_mm_matrix_and_stamp(server):
    slicers = [pyigtl.OpenIGTLinkClient("127.0.0.1", server.port) for _ in range(2)]
    tracker = IgtlTracker(f"igtl://127.0.0.1:{server.port}/ReceiverToTracker", timeout_s=5)
    try:
        assert server.wait_for_clients(3, timeout_s=5)
        for i in range(3):
            m, t = _matrix_mm(100.0 + i, rot.normalize(Q_WXYZ + [0.0, 0.1 * i, 0.0, 0.0])), 1_766_000_000.25 + i
            server.send(transform_message("ReceiverToTracker", m, t))
            for slicer in slicers:
                got = slicer.wait_for_message("ReceiverToTracker", timeout=5)
                assert got is not None and got.device_name == "ReceiverToTracker"
                np.testing.assert_allclose(got.matrix, m, rtol=1e-7, atol=1e-4)
                assert got.timestamp == pytest.approx(t, abs=1e-6)
            reading = TrackerReadings.concat(tracker.readings(1))
            np.testing.assert_allclose(reading.position_m, [m[:3, 3] / 1000.0], atol=1e-7)
            np.testing.assert_allclose(rot.canonical(reading.quat_wxyz),
                                       rot.canonical(rot.quat_from_matrix(m[:3, :3]))[None], atol=1e-6)
            np.testing.assert_allclose(reading.t_sender_s, [t], atol=1e-6)
        assert server.stats()["sent"] == 3 * 3 and server.stats()["dropped"] == 0
    finally:
        tracker.close()
        for slicer in slicers:
            slicer.stop()


def test_a_client_connecting_mid_stream_gets_the_following_messages(server):
    first = _connect(server.port)
    assert server.wait_for_clients(1, timeout_s=5)
    reader_first = MessageReader()
    for i in range(50):
        server.send(transform_message("Probe", _matrix_mm(i), None))
    late = _connect(server.port)
    assert server.wait_for_clients(2, timeout_s=5)
    for i in range(50, 120):
        server.send(transform_message("Probe", _matrix_mm(i), None))
    assert [_index(m) for m in _receive(first, 120, reader_first)] == list(range(120))
    assert [_index(m) for m in _receive(late, 70)] == list(range(50, 120))
    first.close()
    late.close()


# --- faults -----------------------------------------------------------------------------

def test_100_connect_disconnect_cycles_leak_nothing_and_the_steady_client_gets_every_message(server):
    steady = _connect(server.port)
    assert server.wait_for_clients(1, timeout_s=5)
    threads = threading.active_count()
    reader = MessageReader()
    t0 = time.monotonic()
    for i in range(100):
        visitor = _connect(server.port)
        assert server.wait_for_clients(2, timeout_s=5)
        server.send(transform_message("Probe", _matrix_mm(i), None))
        if i % 3 == 0:
            assert _index(_receive(visitor, 1)[0]) == i  # one reads
        elif i % 3 == 1:
            visitor.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))  # one resets
        else:
            visitor.sendall(pack_message("GET_STATUS", "", b""))  # one asks something
        visitor.close()
        _until(lambda: server.stats()["clients"] == 1)
    assert time.monotonic() - t0 < 10.0
    assert [_index(m) for m in _receive(steady, 100, reader)] == list(range(100))
    stats = server.stats()
    assert (stats["clients"], stats["connections"], stats["disconnections"]) == (1, 101, 100)
    assert stats["dropped"] == 0 and stats["ignored_bytes"] == 0
    assert threading.active_count() == threads  # one selector thread, whatever the clients
    steady.close()


def test_a_client_that_never_reads_stalls_neither_send_nor_the_others():
    n, burst = 20000, 100
    with IgtlServer("127.0.0.1", 0, queue_messages=256) as server:
        stalled = _connect(server.port, rcvbuf=4096)  # never calls recv
        steady = _connect(server.port)
        assert server.wait_for_clients(2, timeout_s=5)
        received = bytearray()

        def read_all(expected: int) -> None:
            steady.settimeout(10.0)
            while len(received) < expected:
                data = steady.recv(1 << 16)
                if not data:
                    return
                received.extend(data)

        messages = [transform_message("Probe", _matrix_mm(i), None) for i in range(n)]
        reader = threading.Thread(target=read_all, args=(sum(map(len, messages)),), daemon=True)
        reader.start()
        in_send = 0.0
        for start in range(0, n, burst):  # 50,000 messages/s: 250 times the service's rate
            for data in messages[start:start + burst]:
                t = time.perf_counter()
                server.send(data)
                in_send += time.perf_counter() - t
            time.sleep(0.002)
        reader.join(timeout=10.0)
        assert in_send < 2.0, f"{n} sends took {in_send:.3f} s"  # the brief's 5000 in 0.5 s, per send
        got = MessageReader().feed(bytes(received))
        assert [_index(m) for m in got] == list(range(n))  # the reading client lost nothing
        stats = server.stats()
        assert stats["dropped"] > 0 and stats["clients"] == 2
        in_flight = 2 * n - stats["sent"] - stats["dropped"]  # the stalled client's queue and partial write
        assert 0 <= in_flight <= server.queue_messages + server_module.WRITE_BATCH
        stalled.close()
        steady.close()


def test_a_client_that_stalls_then_reads_gets_whole_messages_in_order_less_the_dropped():
    n = 4000
    with IgtlServer("127.0.0.1", 0, queue_messages=32) as server:
        slow = _connect(server.port, rcvbuf=4096)
        assert server.wait_for_clients(1, timeout_s=5)
        for i in range(n):
            server.send(transform_message("Probe", _matrix_mm(i), None))
            if i % 200 == 0:
                time.sleep(0.001)  # let the server thread take its turn with the backlog
        stats = server.stats()
        assert stats["dropped"] > 0 and stats["deferred"] > 0
        reader, got = MessageReader(), []
        deadline = time.monotonic() + 10.0
        while len(got) < n - server.stats()["dropped"] or server.stats()["sent"] + server.stats()["dropped"] < n:
            slow.settimeout(max(deadline - time.monotonic(), 0.001))
            got += reader.feed(slow.recv(1 << 16))
        indices = [_index(m) for m in got]
        assert reader.garbage_bytes == 0 and not any(reader.dropped.values())  # no message was cut
        assert indices == sorted(set(indices)) and indices[0] == 0 and indices[-1] == n - 1
        assert len(indices) == n - server.stats()["dropped"]  # every gap is a counted drop
        slow.close()


def test_send_all_writes_the_messages_in_order_counts_each_and_drops_them_one_by_one():
    """``send_all`` (the service's corrected + raw pair) is one write per client, counted per
    message; a lagging client's queue still holds and drops single messages."""
    with IgtlServer("127.0.0.1", 0, queue_messages=5) as server:
        fast = _connect(server.port)
        assert server.wait_for_clients(1, timeout_s=5)
        server.send_all([transform_message("Probe", _matrix_mm(i), None) for i in (0, 1)])
        assert [_index(m) for m in _receive(fast, 2)] == [0, 1]
        assert server.stats()["sent"] == 2
        slow = _connect(server.port, rcvbuf=4096)
        _until(lambda: server.stats()["clients"] == 2)
        n = 4000  # 420 kB: more than the slow client's socket buffers hold
        fast_got: list = []
        reader_thread = threading.Thread(target=lambda: fast_got.extend(_receive(fast, n, timeout_s=20)))
        reader_thread.start()
        for i in range(2, 2 + n, 2):
            server.send_all([transform_message("Probe", _matrix_mm(k), None) for k in (i, i + 1)])
            if i % 100 == 0:
                time.sleep(0.001)  # let the reader and the server thread take their turns
        reader_thread.join(timeout=25)
        assert [_index(m) for m in fast_got] == list(range(2, 2 + n))
        dropped = server.stats()["dropped"]
        assert dropped > 0  # the slow client lagged: its oldest were dropped
        reader, got = MessageReader(), []
        while len(got) < n - dropped:
            got += reader.feed(slow.recv(1 << 16))
        indices = [_index(m) for m in got]
        assert reader.garbage_bytes == 0 and not any(reader.dropped.values())  # whole messages only
        assert indices == sorted(set(indices)) and indices[-1] == 1 + n
        stats = server.stats()
        assert stats["dropped"] == dropped and len(indices) == n - dropped  # every gap a counted drop
        assert stats["sent"] == 2 + n + len(indices)
        fast.close(), slow.close()


def test_garbage_and_requests_from_a_client_are_ignored_counted_and_it_keeps_its_stream(server):
    client = _connect(server.port)
    assert server.wait_for_clients(1, timeout_s=5)
    reader = MessageReader()
    server.send(transform_message("Probe", _matrix_mm(0), None))
    status = struct.pack(">Hq20s", 1, 0, b"") + b"OK\x00\x00\x00\x00\x00\x00"
    garbage = b"\xff" * 100 + b"not OpenIGTLink at all"
    client.sendall(pack_message("GET_STATUS", "", b"") + pack_message("STATUS", "Slicer", status)
                   + garbage + pack_message("STT_TDATA", "", b""))
    _until(lambda: server.stats()["ignored_messages"] == 3)
    assert server.stats()["ignored_bytes"] == len(garbage)
    for i in range(1, 10):
        server.send(transform_message("Probe", _matrix_mm(i), None))
    assert [_index(m) for m in _receive(client, 10, reader)] == list(range(10))
    assert server.stats()["clients"] == 1 and server.stats()["disconnections"] == 0
    client.close()
    _until(lambda: server.stats()["clients"] == 0)
    assert server.stats()["ignored_bytes"] == len(garbage)  # kept after the client left


def test_the_port_in_use_is_one_line_naming_host_and_port(server):
    with pytest.raises(InputError) as taken:
        IgtlServer("127.0.0.1", server.port)
    message = str(taken.value)
    assert message == f"127.0.0.1:{server.port}: address already in use (another server, e.g. PlusServer or Slicer?)"
    other = socket.socket()
    other.bind(("127.0.0.1", 0))
    other.listen(1)
    try:
        with pytest.raises(InputError, match="already in use"):
            IgtlServer("127.0.0.1", other.getsockname()[1])
    finally:
        other.close()
    with pytest.raises(InputError, match=r"^192\.0\.2\.1:0: cannot listen"):  # TEST-NET: not this machine's
        IgtlServer("192.0.2.1", 0)


def test_loopback_says_whether_the_bound_address_is_loopback_only(server):
    assert server.loopback and server.address == f"127.0.0.1:{server.port}"
    with IgtlServer("localhost", 0) as named:
        assert named.loopback and named.address == f"localhost:{named.port}"
    # not bound here (tests listen on loopback only): the predicate the attribute is computed with
    assert not any(server_module._is_loopback(a) for a in ("0.0.0.0", "::", "10.1.2.3", "192.168.0.7"))
    assert all(server_module._is_loopback(a) for a in ("127.0.0.1", "127.0.0.2", "::1"))


def test_close_is_idempotent_ends_the_clients_and_frees_the_port():
    threads = threading.active_count()
    server = IgtlServer("127.0.0.1", 0)
    client = _connect(server.port)
    assert server.wait_for_clients(1, timeout_s=5)
    server.close()
    server.close()
    assert client.recv(10) == b""  # the server hung up
    server.send(transform_message("Probe", np.eye(4), None))  # a no-op after close
    assert not server.wait_for_clients(1, timeout_s=0.1)
    with IgtlServer("127.0.0.1", server.port) as again:  # the port is free at once
        assert again.port == server.port
    _until(lambda: threading.active_count() == threads)
    client.close()
