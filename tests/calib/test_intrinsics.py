import numpy as np
import pytest
from numpy.testing import assert_allclose

from arreg.calib.intrinsics import calibrate_intrinsics
from arreg.tracking.camera.model import CameraModel


def synthetic_views(rng, cam, n_views=12, noise_px=0.0):
    g = np.linspace(-0.15, 0.15, 7)
    gx, gy = np.meshgrid(g, g)
    board = np.column_stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)])
    obj, img = [], []
    for _ in range(n_views):
        rvec = rng.normal(scale=0.35, size=3)
        import cv2
        r = cv2.Rodrigues(rvec)[0]
        t = np.array([*rng.uniform(-0.05, 0.05, 2), rng.uniform(0.5, 0.8)])
        m = np.eye(4)
        m[:3, :3], m[:3, 3] = r, t
        uv = cam.project_from(m, board) + rng.normal(scale=noise_px, size=(len(board), 2))
        obj.append(board), img.append(uv)
    return obj, img


def test_exact_on_noise_free_points(rng):
    cam = CameraModel(np.array([[610, 0, 322], [0, 605, 236], [0, 0, 1]]), np.array([-0.2, 0.05, 1e-3, -5e-4, 0.0]))
    res = calibrate_intrinsics(*synthetic_views(rng, cam), cam.size)
    assert_allclose(res.K, cam.K, atol=1e-3)
    assert_allclose(res.dist, cam.dist, atol=1e-4)
    assert res.rms_px < 1e-3


def test_uncertainty_reflects_noise():
    rng = np.random.default_rng(2)
    cam = CameraModel(np.array([[600, 0, 320], [0, 600, 240], [0, 0, 1]]), np.zeros(5))
    res = calibrate_intrinsics(*synthetic_views(rng, cam, 15, 0.3), cam.size, dist_model="k1k2")
    assert set(res.std) == {"fx", "fy", "cx", "cy", "k1", "k2"}
    assert 0 < res.std["fx"] < 5
    # truth within 4 sigma of the estimate
    assert abs(res.K[0, 0] - 600) < 4 * res.std["fx"] + 1e-9
    assert_allclose(res.rms_px, 0.3 * np.sqrt(2), rtol=0.1)  # OpenCV RMS is of the 2D error length
    assert res.per_view_rms_px.shape == (15,) and res.board2cam.shape == (15, 4, 4)


def test_refuses_too_few_views(rng):
    cam = CameraModel.from_fov(640, 480, 60)
    obj, img = synthetic_views(rng, cam, 3)
    img[1] = img[1][:5]
    obj[1] = obj[1][:5]
    with pytest.raises(ValueError, match="at least 3 views"):
        calibrate_intrinsics(obj, img, cam.size)
    with pytest.raises(ValueError, match="unknown distortion model"):
        calibrate_intrinsics(obj, img, cam.size, dist_model="fisheye")
    with pytest.raises(ValueError, match="49 object points but 5"):
        calibrate_intrinsics([obj[0]], [img[1]], cam.size, min_views=1)


@pytest.mark.gl
def test_recovers_simulator_intrinsics_from_rendered_frames():
    from arreg.app.render.sensor import SensorModel
    from arreg.app.render.sim_camera import SimulatedCamera
    from arreg.tracking.landmarks.apriltags import TagDetector
    from arreg.tracking.landmarks.board_pose import correspondences
    from arreg.tracking.landmarks.layout import load_fixture

    truth = CameraModel(np.array([[560.0, 0, 318.0], [0, 562.0, 243.0], [0, 0, 1]]),
                        np.array([-0.12, 0.03, 0.0, 0.0, 0.0]), 640, 480)
    sim = SimulatedCamera(truth, load_fixture(), SensorModel(blur_sigma_px=0.5, read_noise=1.5))
    rng = np.random.default_rng(7)
    det = TagDetector()
    obj, img = [], []
    for world2cam in sim.board_views(14, rng, distance_m=(0.4, 0.7), max_tilt_deg=45):
        # a real camera's distortion is unknown before calibration: detect without it
        _, o, i = correspondences(det.detect(sim.capture(world2cam, rng)), sim.fixture)
        obj.append(o), img.append(i)
    res = calibrate_intrinsics(obj, img, truth.size)
    err = np.abs(res.K[[0, 1], [0, 1]] / truth.K[[0, 1], [0, 1]] - 1)
    print(f"intrinsics from {len(obj)} rendered frames: fx {res.K[0, 0]:.2f} (truth 560), fy {res.K[1, 1]:.2f} "
          f"(562), focal error {100 * err.max():.3f} %, k1 {res.dist[0]:.4f} (-0.12), RMS {res.rms_px:.3f} px, "
          f"std fx {res.std['fx']:.2f} px")
    assert err.max() < 0.005
    assert abs(res.K[0, 2] - 318) < 2 and abs(res.K[1, 2] - 243) < 2


def test_a_view_with_mis_detected_corners_is_dropped(rng):
    cam = CameraModel(np.array([[600, 0, 320], [0, 600, 240], [0, 0, 1]]), np.array([-0.1, 0.02, 0, 0, 0.0]))
    obj, img = synthetic_views(rng, cam, 15, 0.05)
    img[4] = img[4].copy()
    img[4][:6] += 3.0  # six corners of one view 3 px off, as a mis-detected tag gives
    kept = calibrate_intrinsics(obj, img, cam.size)
    assert kept.views_rejected == (4,) and 4 not in kept.views_used
    assert abs(kept.K[0, 2] - 320) < 0.3 and kept.rms_px < 0.1
    everything = calibrate_intrinsics(obj, img, cam.size, outlier_ratio=None)
    assert everything.views_rejected == () and everything.rms_px > 3 * kept.rms_px
