"""The PlusServer stand-in: both devices over loopback OpenIGTLink, every client gets every message,
rates with jitter, the offset clock, marker2tracker through the fixed transforms, a freehand path."""
import threading
import time

import numpy as np
import pytest

from arreg.calib.transforms import invert_transform, transform_from_pq
from arreg.tracking.readings import TrackerReadings
from arreg.tracking.sim.freehand import FreehandPath
from arreg.tracking.igtl.client import IgtlTracker
from arreg.tracking.sim.plus_server import EM_DEVICE, OPTICAL_DEVICE, LabStreams, PlusStandIn, StandInConfig


def test_freehand_path_holds_at_stations_and_moves_between(unc_lab):
    path = FreehandPath.generate(unc_lab, seed=1, stations=20, dwell_s=0.6, move_s=(0.4, 0.9))
    windows = path.station_windows()
    p, q = path.pose_at(np.linspace(windows[3, 0], windows[3, 1], 50))
    assert np.ptp(p, axis=0).max() < 0.001  # tremor only
    np.testing.assert_allclose(p.mean(axis=0), path.position_m[3], atol=2e-4)
    lo, hi = np.array(unc_lab.config["volume"]["min_m"]), np.array(unc_lab.config["volume"]["max_m"])
    assert ((path.position_m >= lo) & (path.position_m <= hi)).all()
    mid, _ = path.pose_at([(windows[3, 1] + windows[4, 0]) / 2])
    np.testing.assert_allclose(mid[0], (path.position_m[3] + path.position_m[4]) / 2, atol=2e-4)  # min-jerk midpoint


def test_streams_are_the_lab_readings_and_marker_through_the_fixed_transforms(ideal_lab):
    config = StandInConfig(seed=2, optical_sigma_m=0.0, optical_sigma_rad=0.0)
    streams = LabStreams(ideal_lab, config, stations=20)
    events = streams.chunk(3.0)
    t = np.array([e[0] for e in events])
    assert (np.diff(t) >= 0).all()
    for device, rate in ((EM_DEVICE, 80.0), (OPTICAL_DEVICE, 60.0)):
        td = t[[e[1] == device for e in events]]
        steps = np.diff(td) * rate
        assert 0.8 <= steps.min() and steps.max() <= 1.2 and abs(steps.mean() - 1) < 0.05  # jittered periods
    opt = [e for e in events if e[1] == OPTICAL_DEVICE]
    p, q = streams.path.pose_at([e[0] for e in opt])
    want = invert_transform(config.tracker2transmitter.as_matrix()) @ transform_from_pq(p, q) \
        @ config.marker2receiver.as_matrix()
    np.testing.assert_allclose(np.array([e[2] for e in opt]), want, atol=1e-12)
    em = [e for e in events if e[1] == EM_DEVICE]
    p, _ = streams.path.pose_at([e[0] for e in em])
    err = np.linalg.norm(np.array([e[2][:3, 3] for e in em]) - p, axis=1)
    assert np.median(err) < 0.002  # the undistorted lab: noise only


@pytest.mark.timeout(30)
def test_two_clients_get_every_message_in_mm_with_the_offset_clock(ideal_lab):
    config = StandInConfig(seed=3, offset_s=0.030, em_rate_hz=100.0, optical_rate_hz=40.0)
    with PlusStandIn(ideal_lab, config, port=0) as server:
        streams = [IgtlTracker(server.url(EM_DEVICE)),
                   IgtlTracker(server.url(OPTICAL_DEVICE), src="marker", dst="tracker")]
        got = {}

        def read(name, s):
            got[name] = TrackerReadings.concat(list(s.readings()))

        threads = [threading.Thread(target=read, args=(n, s)) for n, s in zip("eo", streams)]
        for th in threads:
            th.start()
        time.sleep(2.0)
        for s in streams:
            s.close()
        for th in threads:
            th.join(5)
        summary = server.stop()
    e, o = got["e"], got["o"]
    assert summary.messages[EM_DEVICE] - len(e) <= 5 and len(e) > 150  # all that were sent while connected
    assert summary.messages[OPTICAL_DEVICE] - len(o) <= 5 and len(o) > 60
    # header stamps: the measurement instants; the optical clock 30 ms late against arrival
    lag_e = np.median(e.t_host_s - e.t_sender_s)
    lag_o = np.median(o.t_host_s - o.t_sender_s)
    assert abs((lag_e - lag_o) - 0.030) < 0.008
    assert 0.3 < np.median(np.linalg.norm(e.position_m, axis=1)) < 2.0  # metres after the mm on the wire
    assert np.allclose(np.linalg.norm(o.quat_wxyz, axis=1), 1.0)
