"""IgtlTracker: messages that one recv completed each get their own receive time (issue 16 part 5)."""
import numpy as np
import pytest

from arreg.tracking.igtl.client import _sent_before_last
from arreg.tracking.readings import TrackerReadings
from arreg.tracking.tracker_port import open_tracker
from tests.igtl_servers import LoopbackSender, transform_bytes

pytestmark = pytest.mark.timeout(30)


def test_messages_of_one_recv_get_distinct_increasing_times_and_keep_the_recv_time():
    with LoopbackSender() as sender, open_tracker(f"{sender.url_base}/Probe", timeout_s=5) as tracker:
        sender.wait_for_client()
        # one write: the client's recv completes all of them at once
        sender.send(b"".join(transform_bytes("Probe", np.eye(4), 1.7e9 + 0.001 * i) for i in range(5)))
        got = TrackerReadings.concat(tracker.readings(5))
    assert np.all(np.diff(got.t_host_s) > 0)
    assert np.all(got.t_host_s <= got.t_read_s) and got.t_host_s[-1] == got.t_read_s[-1]
    spaced = np.diff(got.t_host_s)[got.t_read_s[1:] == got.t_read_s[:-1]]  # within one recv
    assert np.all(spaced <= 0.001 + 1e-9)  # the sender's spacing at most (less where the previous recv bounds it)


def test_sender_stamps_give_how_much_earlier_each_message_came():
    nan = float("nan")
    np.testing.assert_allclose(_sent_before_last([10.0, 10.25, 10.5]), [0.5, 0.25, 0.0])
    assert _sent_before_last([nan, nan]) == [0.0, 0.0]
    assert _sent_before_last([10.0, 11.0, nan]) == [1.0, 0.0, 0.0]
    assert _sent_before_last([12.0, 11.0]) == [0.0, 0.0]  # a sender clock going back: no back-dating
