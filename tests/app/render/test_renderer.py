import cv2
import numpy as np
import pytest

from arreg.app.render import context as context_module
from arreg.app.render.context import RenderUnavailable, create_context
from arreg.app.render.renderer import Renderer, composite
from arreg.app.render.scene import Lines, Scene, TexturedQuad, grid_segments
from arreg.app.render.lab_scene import look_at
from arreg.calib.transforms import transform_from
from arreg.tracking.camera.model import CameraModel

pytestmark = pytest.mark.gl

WHITE = np.full((4, 4, 3), 255, np.uint8)


def facing_quad(center_z, size, texture=WHITE, name="q", offset=(0.0, 0.0)):
    """A quad at depth z facing the camera (its z toward the camera, its y up = image up)."""
    r = np.diag([1.0, -1.0, -1.0])
    return TexturedQuad(name, transform_from(r, [offset[0], offset[1], center_z]), size, texture)


def checkerboard(n=8, cell=64):
    board = (np.indices((n, n)).sum(axis=0) % 2).astype(np.uint8) * 255
    return np.repeat(np.kron(board, np.ones((cell, cell), np.uint8))[..., None], 3, axis=2)


def test_missing_egl_is_a_clear_error(monkeypatch):
    def fail(**kwargs):
        raise Exception("libEGL.so: cannot open shared object file")
    monkeypatch.setattr(context_module.moderngl, "create_standalone_context", fail)
    with pytest.raises(RenderUnavailable, match="apt-get install -y libegl1"):
        create_context()


def test_quad_on_pixel_edges_fills_exact_pixels(ctx):
    # f = 100 px, principal point (49.5, 39.5): a 0.4 m quad at 1 m spans u in [29.5, 69.5],
    # i.e. exactly pixel columns 30..69. Without the +0.5 px GL shift the edge pixels would be half-covered.
    cam = CameraModel(np.array([[100, 0, 49.5], [0, 100, 39.5], [0, 0, 1]]), np.zeros(5), 100, 80)
    r = Renderer(ctx, cam)
    img = r.render(Scene([facing_quad(1.0, (0.4, 0.2))]), np.eye(4))
    expected = np.zeros((80, 100), np.uint8)
    expected[30:50, 30:70] = 255
    np.testing.assert_array_equal(img[..., 0], expected)
    r.release()


def test_texture_top_row_is_up_in_the_image(ctx):
    cam = CameraModel(np.array([[100, 0, 49.5], [0, 100, 39.5], [0, 0, 1]]), np.zeros(5), 100, 80)
    tex = np.zeros((2, 2, 3), np.uint8)
    tex[0, 0] = 255  # top-left texel
    r = Renderer(ctx, cam)
    img = r.render(Scene([facing_quad(1.0, (0.4, 0.4), tex)]), np.eye(4))
    assert img[25, 35, 0] == 255 and img[55, 35, 0] == 0 and img[25, 65, 0] == 0
    r.release()


def chessboard_error(ctx, cam, world2cam, truth_cam=None):
    n, side = 8, 0.24
    quad = TexturedQuad("cb", np.eye(4), (side, side), checkerboard(n), anisotropy=16.0)
    r = Renderer(ctx, cam)
    img = cv2.cvtColor(r.render(Scene([quad]), world2cam), cv2.COLOR_RGB2GRAY)
    r.release()
    g = (np.arange(1, n) / n - 0.5) * side
    gx, gy = np.meshgrid(g, g)
    inner = np.column_stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)])
    truth = (truth_cam or cam).project_from(world2cam, inner)
    # Start 0.6 px away so the detector must find the corners, not echo the truth.
    start = (truth + 0.6).astype(np.float32).reshape(-1, 1, 2)
    crit = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 100, 1e-4)
    found = cv2.cornerSubPix(img, start, (5, 5), (-1, -1), crit).reshape(-1, 2)
    return np.linalg.norm(found - truth, axis=1)


@pytest.mark.parametrize("dist", [(0, 0, 0, 0, 0), (-0.25, 0.08, 0.002, -0.001, 0.0)], ids=["pinhole", "distorted"])
def test_rendered_features_match_project_points(ctx, dist):
    cam = CameraModel.from_fov(640, 480, 62, dist=dist)
    world2cam = look_at([0.08, -0.22, 0.42], [0.0, 0.0, 0.0], up=(0, 1, 0))
    err = chessboard_error(ctx, cam, world2cam)
    print(f"rendered vs cv2.projectPoints ({'distorted' if any(dist) else 'pinhole'}): "
          f"mean {err.mean():.3f} px, max {err.max():.3f} px over {err.size} corners")
    assert err.mean() <= 0.1
    assert err.max() < 0.3


def test_distortion_is_not_ignored(ctx):
    # Rendering a distorted camera as if it were a pinhole would put corners pixels away.
    cam = CameraModel.from_fov(640, 480, 62, dist=(-0.25, 0.08, 0, 0, 0))
    world2cam = look_at([0.08, -0.22, 0.42], [0.0, 0.0, 0.0], up=(0, 1, 0))
    pinhole = CameraModel(cam.K, np.zeros(5), 640, 480)
    err = chessboard_error(ctx, cam, world2cam, truth_cam=pinhole)
    assert err.mean() > 0.5 and err.max() > 2.0


def test_overlay_lines_from_any_pose_land_on_their_projection(ctx):
    cam = CameraModel.from_fov(320, 240, 60)
    plane2world = np.eye(4)
    segs = grid_segments([-0.05, 0.05], [-0.05, 0.05], plane2world)
    scene = Scene([], [Lines("grid", segs, np.array([0, 0, 1.0]), 0.002, (0, 1, 0, 1))], (0, 0, 0, 0))
    world2cam = look_at([0.02, -0.05, 0.3], [0, 0, 0], up=(0, 1, 0))
    r = Renderer(ctx, cam)
    rgba = r.render_rgba(scene, world2cam)
    r.release()
    assert rgba[0, 0, 3] == 0  # transparent where nothing is drawn
    # the vertical line x = -0.05: along a row through its middle, green is centred on the projection
    mid = cam.project_from(world2cam, [[-0.05, 0.0, 0.0]])[0]
    row = int(round(mid[1]))
    a = rgba[row, :, 3].astype(float)
    cols = np.arange(a.size)
    window = np.abs(cols - mid[0]) < 6
    centroid = np.sum(cols[window] * a[window]) / np.sum(a[window])
    expected = cam.project_from(world2cam, [[-0.05, 0.0, 0.0]])
    # the row is an integer, so move along the projected line to that row before comparing
    top = cam.project_from(world2cam, [[-0.05, 0.05, 0.0]])[0]
    slope = (top[0] - mid[0]) / (top[1] - mid[1])
    assert abs(centroid - (mid[0] + slope * (row - mid[1]))) < 0.1, (centroid, expected)
    frame = np.full((240, 320, 3), 100, np.uint8)
    out = composite(frame, rgba)
    assert out[0, 0].tolist() == [100, 100, 100]
    assert out[row, int(round(centroid)), 1] > 200


def test_texture_is_cached_and_replaced(ctx):
    cam = CameraModel(np.array([[100, 0, 49.5], [0, 100, 39.5], [0, 0, 1]]), np.zeros(5), 100, 80)
    r = Renderer(ctx, cam)
    a = r.render(Scene([facing_quad(1.0, (0.4, 0.4), np.full((2, 2, 3), 200, np.uint8))]), np.eye(4))
    b = r.render(Scene([facing_quad(1.0, (0.4, 0.4), np.full((2, 2, 3), 50, np.uint8))]), np.eye(4))
    assert a[40, 50, 0] == 200 and b[40, 50, 0] == 50
    r.release()


def test_grid_overlay_from_a_wrong_pose_composites_over_the_frame(ctx):
    from arreg.app.render.overlay import grid_feature_points, grid_overlay
    from arreg.app.render.sim_camera import SimulatedCamera
    from arreg.tracking.landmarks.layout import load_fixture

    fixture = load_fixture()
    sim = SimulatedCamera(CameraModel.from_fov(640, 480, 60), fixture, ctx=ctx)
    true_pose = look_at([0.05, -0.3, 1.3], [0, 0, 0.75])
    wrong = true_pose.copy()
    wrong[0, 3] += 0.004  # 4 mm of tracker error along camera x
    frame = sim.render_ideal(true_pose)
    overlay = Renderer(ctx, sim.camera).render_rgba(grid_overlay(fixture, sim.board2world, width_m=0.002), wrong)
    out = composite(frame, overlay)
    pts = grid_feature_points(fixture, sim.board2world)
    drawn = sim.camera.project_from(wrong, pts)
    real = sim.camera.project_from(true_pose, pts)
    assert np.median(np.linalg.norm(drawn - real, axis=1)) > 2  # the misregistration is visible
    u, v = np.round(drawn[len(drawn) // 2]).astype(int)
    assert overlay[v, u, 3] > 128 and out[v, u, 1] > out[v, u, 0] + 60  # green drawn at its projection


def test_draw_then_read_is_render_rgba_and_read_fills_a_given_buffer(ctx):
    cam = CameraModel.from_fov(160, 120, 60)
    segs = grid_segments([-0.05, 0.0, 0.05], [-0.05, 0.05], np.eye(4))
    scene = Scene([], [Lines("grid", segs, np.array([0, 0, 1.0]), 0.003, (0, 1, 0, 1))], (0, 0, 0, 0))
    poses = [look_at([dx, -0.05, 0.3], [0, 0, 0], up=(0, 1, 0)) for dx in (0.0, 0.03)]
    r = Renderer(ctx, cam, samples=0)
    try:
        expected = [r.render_rgba(scene, p) for p in poses]
        assert not np.array_equal(expected[0], expected[1])  # the two poses draw different images
        buf = np.zeros((120, 160, 4), np.uint8)
        for p, want in zip(poses, expected):
            r.draw(scene, p)  # the cached ribbons are drawn from the new pose
            got = r.read(into=buf)
            assert got is buf
            np.testing.assert_array_equal(buf, want)
        np.testing.assert_array_equal(r.read(), expected[1])  # read again: the last draw
        with pytest.raises(ValueError, match="shape \\(120, 160, 4\\)"):
            r.read(into=np.zeros((120, 160, 3), np.uint8))
    finally:
        r.release()


def test_read_into_applies_the_lens_warp(ctx):
    cam = CameraModel(np.array([[150.0, 0, 80], [0, 150, 60], [0, 0, 1]]), np.array([-0.2, 0.05, 0, 0, 0]), 160, 120)
    scene = Scene([facing_quad(1.0, (0.4, 0.3), checkerboard(4, 8))])
    r = Renderer(ctx, cam)
    try:
        want = r.render_rgba(scene, np.eye(4))
        assert r.render_size != cam.size and want.shape == (120, 160, 4)
        buf = np.empty_like(want)
        assert r.read(into=buf) is buf
        np.testing.assert_array_equal(buf, want)
    finally:
        r.release()
