import cv2
import numpy as np
import pytest

from arreg.app.pipeline.measure import FeatureFinder, cross_points, drawn_pixels, measure
from arreg.app.pipeline.overlay import Overlay, composite_sparse
from arreg.app.pipeline.rig import Rig
from arreg.app.pipeline.sources.simulated import DEFAULT_SENSOR
from arreg.app.render.renderer import composite
from arreg.app.render.sim_camera import SimulatedCamera
from arreg.calib import rotations as rot
from arreg.calib.transforms import invert_transform, transform_from
from arreg.tracking.camera.model import CameraModel
from arreg.tracking.landmarks.apriltags import TagDetector
from arreg.tracking.landmarks.layout import load_fixture

FIXTURE = load_fixture()
RIG = Rig.default()


def _pose(k=5):
    _, cam2world = RIG.camera_trajectory(2.0, rate_hz=10)
    return cam2world[k]


def _refine(gray, seeds, window):
    crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 30, 0.001)
    return cv2.cornerSubPix(gray, seeds.astype(np.float32).reshape(-1, 1, 2), window, (-1, -1), crit).reshape(-1, 2)


@pytest.mark.parametrize("size, samples, bound_px", [((640, 480), 4, 0.15), ((1280, 720), 4, 0.15),
                                                     ((640, 480), 0, 0.4)])
def test_overlay_draws_its_features_where_the_projection_says(ctx, rng, size, samples, bound_px):
    # The measurement uses the exact projection of the virtual grid as "where it is drawn";
    # find the drawn crossings in the rendered overlay itself and compare. Without MSAA the
    # drawing snaps to whole pixels (the fast mode trades that for 3-4x cheaper rendering).
    camera = CameraModel.from_fov(*size, 60)
    overlay = Overlay(ctx, camera, FIXTURE, RIG.board2world, samples=samples)
    try:
        cam2world = _pose()
        rgba = overlay.render(cam2world)
    finally:
        overlay.release()
    gray = np.ascontiguousarray(rgba[..., 3])  # coverage: exactly what was drawn, full contrast
    exact = drawn_pixels(camera, cam2world, RIG.board2world, cross_points(FIXTURE))
    inside = np.all((exact > 10) & (exact < np.array(size) - 10), axis=1)
    found = _refine(gray, exact[inside] + rng.uniform(-0.8, 0.8, (inside.sum(), 2)), (5, 5))
    err = np.linalg.norm(found - exact[inside], axis=1)
    assert inside.sum() >= 25
    assert np.median(err) <= bound_px and np.percentile(err, 90) <= 2 * bound_px


@pytest.fixture(scope="module")
def frame(ctx):
    camera = CameraModel.from_fov(640, 480, 60)
    sim = SimulatedCamera(camera, FIXTURE, DEFAULT_SENSOR, RIG.room2world, RIG.board2room, ctx=ctx)
    cam2world = _pose()
    try:
        image = sim.capture(invert_transform(cam2world), np.random.default_rng(1))
    finally:
        sim.renderer.release()
    gray = cv2.cvtColor(image, cv2.COLOR_RGB2GRAY)
    finder = FeatureFinder(FIXTURE, camera, holdout_tags=(1, 4))
    return camera, cam2world, finder.observe(gray, TagDetector().detect(gray))


def test_features_found_in_the_frame_match_the_truth(frame):
    camera, cam2world, observed = frame
    true_px = drawn_pixels(camera, cam2world, RIG.board2world, observed.board_points)
    err = np.linalg.norm(observed.pixels - true_px, axis=1)
    grid = observed.kind == "grid"
    assert grid.sum() >= 30 and (~grid).sum() == 8  # two held-out tags, four corners each
    assert np.median(err[grid]) < 0.25 and np.percentile(err[grid], 95) < 0.6
    assert np.median(err[~grid]) < 0.1


def test_measure_splits_pose_errors_like_holloway(frame):
    camera, truth, observed = frame
    row, px, mm = measure(observed, truth, camera, RIG.board2world, truth)
    assert row["px_median"] < 0.3 and row["pos_err_mm"] == 0 and row["ori_err_deg"] < 1e-6
    turned = transform_from(rot.matrix_from_quat(rot.quat_from_rotvec([0, np.radians(1.0), 0])) @ truth[:3, :3],
                            truth[:3, 3])
    row, px, mm = measure(observed, turned, camera, RIG.board2world, truth)
    # Holloway's rule of thumb: 1 deg ~ 8.7 mm at 0.5 m ~ f * 0.0175 px
    assert 0.6 * camera.K[0, 0] * 0.0175 < row["px_median"] < 1.4 * camera.K[0, 0] * 0.0175
    assert row["holloway_pos_px"] < 1e-9 and row["holloway_ori_px"] > 5
    assert abs(row["ori_err_deg"] - 1.0) < 1e-9 and 4 < row["mm_mean"] < 20
    moved = truth.copy()
    moved[:3, 3] += [0.004, 0, 0]
    row, _, _ = measure(observed, moved, camera, RIG.board2world, truth)
    assert row["holloway_ori_px"] < 1e-9 and abs(row["pos_err_mm"] - 4.0) < 1e-9 and row["px_median"] > 2


def test_no_pose_or_no_features_is_nan_not_zero(frame):
    camera, truth, observed = frame
    row, px, _ = measure(observed, None, camera, RIG.board2world, truth)
    assert np.isnan(row["px_median"]) and row["n_features_measured"] == 0 and len(px) == 0


def test_sparse_composite_is_bit_identical(rng):
    frame_rgb = rng.integers(0, 256, (48, 64, 3), dtype=np.uint8)
    over = rng.integers(0, 256, (48, 64, 4), dtype=np.uint8)
    over[..., 3][rng.random((48, 64)) < 0.7] = 0
    np.testing.assert_array_equal(composite_sparse(frame_rgb, over), composite(frame_rgb, over))


def test_sparse_composite_is_bit_identical_for_every_overlay_and_alpha_byte():
    values = np.arange(256, dtype=np.uint8)
    over_v, alpha = (v.ravel() for v in np.meshgrid(values, values, indexing="ij"))
    over = np.stack([over_v, 255 - over_v, over_v // 2, alpha], axis=-1).reshape(256, 256, 4)
    for f in (0, 1, 127, 128, 254, 255):
        frame_rgb = np.stack([np.full(256 * 256, f), 255 - over_v, over_v], axis=-1).astype(np.uint8).reshape(256, 256, 3)
        np.testing.assert_array_equal(composite_sparse(frame_rgb, over), composite(frame_rgb, over))
