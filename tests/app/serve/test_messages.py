"""The served TRANSFORM bytes: the layout of the server's transform_message, in millimetres."""
import numpy as np
import pytest

from arreg.app.serve.messages import pose_message
from arreg.calib import rotations as rot
from arreg.calib.transforms import transform_from_pq
from arreg.tracking.igtl.server import transform_message
from arreg.tracking.igtl.wire import HEADER_SIZE, MessageReader


def test_pose_message_is_transform_message_of_the_pose_in_mm(rng):
    for _ in range(20):
        p = rng.uniform(-0.9, 0.9, 3)
        q = rot.normalize(rng.standard_normal(4))
        m = transform_from_pq(p, q)
        m[:3, 3] *= 1000.0
        ours, theirs = pose_message("ReceiverToTracker", p, q, 1.7e9), transform_message("ReceiverToTracker", m, 1.7e9)
        assert ours[:HEADER_SIZE - 8] == theirs[:HEADER_SIZE - 8]  # all but the CRC of the body
        a = np.frombuffer(ours[HEADER_SIZE:], ">f4").astype(float)
        b = np.frombuffer(theirs[HEADER_SIZE:], ">f4").astype(float)
        assert np.all(np.abs(a - b) <= 1e-6 * np.maximum(1, np.abs(b)))  # float32 rounding apart


def test_pose_message_reads_back_as_the_pose():
    q = rot.normalize(np.array([0.9, 0.1, -0.2, 0.3]))
    (message,) = MessageReader().feed(pose_message("ReceiverToTracker", np.array([0.4, 0.09, 0.47]), q, 1.75e9))
    assert message.type == "TRANSFORM" and message.device == "ReceiverToTracker"
    assert message.t_sender_s == pytest.approx(1.75e9, abs=1e-6)
    body = np.frombuffer(message.content, ">f4").astype(float)
    np.testing.assert_allclose(body[9:], [400.0, 90.0, 470.0], atol=1e-4)
    np.testing.assert_allclose(body[:9].reshape(3, 3).T, rot.matrix_from_quat(q), atol=1e-6)
