"""The service end to end on loopback: what 3D Slicer (pyigtl clients) and a FOB host (arreg's own
driver on the proxy pty) receive, against ``arreg lut apply`` of the same readings; clients that
come mid-stream; an OpenIGTLink source lost for 2 s and back."""
import math
import threading
import time

import numpy as np
import pytest

from arreg.app.cli import main
from arreg.app.serve.service import ServeOptions, Service
from arreg.calib import rotations as rot
from arreg.calib.readings_csv import Readings, read_readings, write_readings
from tests.app.serve.clients import RecordingClient, matrices, stamps
from tests.igtl_servers import LoopbackSender

NAME, RAW = "ReceiverToTracker", "ReceiverToTrackerRaw"


def _service(model, **options) -> Service:
    return Service(ServeOptions(port=options.pop("port", "sim://unc-lab"), model=str(model), igtl_port=0, **options))


def _lut_apply(model, raw_m44, tmp_path) -> Readings:
    """``arreg lut apply`` of the raw poses a client received (float32 mm matrices)."""
    position_m = raw_m44[:, :3, 3] / 1000.0
    quat = rot.quat_from_matrix(raw_m44[:, :3, :3])
    n = len(raw_m44)
    write_readings(tmp_path / "raw.csv", Readings(np.arange(n), np.full(n, "tracker"), position_m, quat),
                   ["receiver_serial: UNC-RX-0417"])
    assert main(["lut", "apply", str(model), str(tmp_path / "raw.csv"), "-o", str(tmp_path / "applied.csv")]) == 0
    return read_readings(tmp_path / "applied.csv")


@pytest.mark.timeout(60)
@pytest.mark.parametrize("method", ["lut", "orientation-poly"])
def test_served_poses_are_lut_apply_of_the_raw_readings(models, method, tmp_path):
    service = _service(models[method], duration_s=1.5)
    with service:
        client = RecordingClient(service.server.port)
        try:
            assert service.server.wait_for_clients(1, timeout_s=5)
            summary = service.run()
            time.sleep(0.2)  # the last messages on their way
        finally:
            client.close()
    corrected, raw = client.messages(NAME), client.messages(RAW)
    assert summary.readings > 100 and summary.outside == 0
    assert len(corrected) == len(raw) == summary.readings  # every reading, both transforms
    np.testing.assert_array_equal(stamps(corrected), stamps(raw))

    applied = _lut_apply(models[method], matrices(raw), tmp_path)
    served = matrices(corrected)
    # position: the served float32 millimetres against lut apply's, rounded to float32 the same way
    expected_mm = (applied.position_m * 1000.0).astype(np.float32).astype(float)
    assert np.abs(served[:, :3, 3] - expected_mm).max() <= 1e-3  # 1 um
    # orientation: within 1e-6 rad beyond what float32 rounding of the matrix costs
    expected_r = rot.matrix_from_quat(applied.quat_wxyz)
    rounding = rot.angle_between_rad(rot.quat_from_matrix(expected_r.astype(np.float32).astype(float)),
                                     applied.quat_wxyz)
    angle = rot.angle_between_rad(rot.quat_from_matrix(served[:, :3, :3]), applied.quat_wxyz)
    assert np.all(angle <= rounding + 1e-6)
    # the correction did something: served differs from raw by more than float32 rounding
    assert np.linalg.norm(served[:, :3, 3] - matrices(raw)[:, :3, 3], axis=1).mean() > 0.1  # mm


@pytest.mark.timeout(60)
def test_two_clients_get_every_reading_and_a_late_one_the_next(models):
    service = _service(models["lut"], duration_s=2.0)
    late: dict = {}

    def connect_late():
        time.sleep(1.0)
        late["client"] = RecordingClient(service.server.port)
        late["client"].wait_connected()
        late["connected_s"] = time.monotonic()

    with service:
        first = RecordingClient(service.server.port)
        try:
            assert service.server.wait_for_clients(1, timeout_s=5)
            helper = threading.Thread(target=connect_late)
            helper.start()
            summary = service.run()
            helper.join(5)
            time.sleep(0.2)
        finally:
            first.close()
            if "client" in late:
                late["client"].close()
    second = late["client"]
    a, b = stamps(first.messages(NAME)), stamps(second.messages(NAME))
    assert len(a) == summary.readings and summary.igtl["dropped"] == 0
    assert 50 < len(b) < len(a)
    k = int(np.flatnonzero(a == b[0])[0])
    np.testing.assert_array_equal(a[k:], b)  # from its first reading on, every one, in order
    t_first = second.log[0][0]
    assert t_first - late["connected_s"] < 0.1  # the next reading, not a backlog or a wait
    period = np.median(np.diff(a))
    assert period == pytest.approx(1 / 103.3, rel=0.02)  # acquisition stamps at the device's rate
    assert abs(a[-1] - time.time()) < 2.0  # seconds since 1970


def _send_until(sender: LoopbackSender, stop: threading.Event, pause: threading.Event) -> None:
    matrix = np.eye(4)
    matrix[:3, 3] = [400.0, 90.0, 470.0]  # mm, inside the models
    while not stop.is_set():
        if not pause.is_set():
            sender.send_transform("ProbeToTracker", matrix, t_sender_s=time.time())
        time.sleep(0.01)


@pytest.mark.timeout(60)
def test_an_igtl_source_lost_for_2_s_and_back_keeps_the_clients(models):
    statuses = []
    with LoopbackSender() as sender:
        stop, pause = threading.Event(), threading.Event()
        feeder = threading.Thread(target=_send_until, args=(sender, stop, pause), daemon=True)
        feeder.start()
        service = _service(models["lut"], port=f"{sender.url_base}/ProbeToTracker", duration_s=6.0,
                           status_period_s=0.25)
        with service:
            client = RecordingClient(service.server.port)
            assert service.server.wait_for_clients(1, timeout_s=5)

            def outage():
                time.sleep(1.5)
                pause.set()
                sender.stop()
                time.sleep(2.0)
                sender.start()
                pause.clear()

            helper = threading.Thread(target=outage)
            helper.start()
            try:
                summary = service.run(on_status=statuses.append)
            finally:
                helper.join(5)
                stop.set()
                client.close()
    states = [s.source["state"] for s in statuses]
    assert "lost" in states and states[-1] == "ok"
    assert states.index("lost") < len(states) - 1 - states[::-1].index("ok")
    last = summary.source["last_event"]
    assert summary.source["events"] == 1 and last["kind"] == "server-lost" and last["gap_s"] >= 1.9
    # the OpenIGTLink client kept its one connection and got readings again after the outage
    assert summary.igtl["connections"] == 1 and summary.igtl["disconnections"] == 0
    t = stamps(client.messages(NAME))
    gaps = np.diff(t)
    assert gaps.max() >= 1.9
    after = t[int(np.argmax(gaps)) + 1:]
    assert len(after) > 50  # ~2 s of readings at 100 Hz after the source came back
    assert any("receiver serial is unknown" in n for n in summary.notes)


@pytest.mark.timeout(60)
def test_a_fob_host_on_the_proxy_pty_reads_the_corrected_poses(models, tmp_path):
    from arreg.tracking.tracker_port import open_tracker

    link = tmp_path / "fob"
    service = _service(models["lut"], fob_link=str(link))
    stop = threading.Event()
    result = []
    with service:
        client = RecordingClient(service.server.port)
        assert service.server.wait_for_clients(1, timeout_s=5)
        runner = threading.Thread(target=lambda: result.append(service.run(stop=stop)))
        runner.start()
        try:
            with open_tracker(str(link)) as host:
                host_readings = [b for b in host.readings(100)]
                connected = service.proxy.stats()["host_connected"]
        finally:
            stop.set()
            runner.join(10)
            client.close()
    assert not link.exists()  # the pty link is removed when the service stops
    assert connected and result[0].proxy["published"] == result[0].readings
    fob = np.concatenate([b.position_m for b in host_readings]) * 1000.0  # mm
    corrected = matrices(client.messages(NAME))[:, :3, 3]
    raw = matrices(client.messages(RAW))[:, :3, 3]

    def nearest(points, among):
        return np.linalg.norm(points[:, None] - among[None], axis=2).min(axis=1)

    # each pose the FOB host read is one the service corrected (to the record's 14-bit words:
    # steps of 36 in / 2^13 = 0.11 mm, so within half a step on each axis), not the raw one
    # (the lab's error is millimetres here)
    assert nearest(fob, corrected).max() < 0.1
    assert np.median(nearest(fob, raw)) > 10 * np.median(nearest(fob, corrected))
    q_fob = np.concatenate([b.quat_wxyz for b in host_readings])
    q_served = rot.quat_from_matrix(matrices(client.messages(NAME))[:, :3, :3])
    closest = np.linalg.norm(fob[:, None] - corrected[None], axis=2).argmin(axis=1)
    assert np.median(rot.angle_between_rad(q_fob, q_served[closest])) < math.radians(0.05)
