import numpy as np
from numpy.testing import assert_allclose

from arreg.app.render.sensor import SensorModel, motion_blur


def test_read_noise_has_the_requested_sigma(rng):
    img = np.full((200, 200), 100, np.uint8)
    out = SensorModel(read_noise=3.0).apply(img, rng).astype(float)
    assert_allclose(out.std(), 3.0, rtol=0.05)
    assert_allclose(out.mean(), 100, atol=0.1)


def test_exposure_scales_and_clips(rng):
    img = np.array([[10, 100, 200]], np.uint8)
    np.testing.assert_array_equal(SensorModel(exposure=1.5).apply(img, rng), [[15, 150, 255]])


def test_blur_spreads_an_edge_symmetrically(rng):
    img = np.zeros((5, 40), np.uint8)
    img[:, 20:] = 200
    out = SensorModel(blur_sigma_px=2.0).apply(img, rng)[2].astype(float)
    assert 0 < out[18] < 100 < out[21] < 200
    assert_allclose(out[19] + out[20], 200, atol=1)  # the edge stays between columns 19 and 20


def test_motion_blur_averages_renders():
    frames = {0: np.zeros((2, 2, 3), np.uint8), 1: np.full((2, 2, 3), 100, np.uint8)}
    out = motion_blur(lambda pose: frames[int(pose[0, 0])], np.array([np.zeros((4, 4)), np.eye(4)]))
    np.testing.assert_array_equal(out, 50)
