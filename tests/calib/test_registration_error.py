import numpy as np
import pytest
from numpy.testing import assert_allclose

from arreg.calib import rotations as rot
from arreg.calib.registration_error import (ErrorStats, holloway_decomposition, pixels_to_plane, plane_displacement_m,
                                      project)
from arreg.calib.transforms import invert_transform, transform_from

K = np.array([[600.0, 0, 319.5], [0, 600.0, 239.5], [0, 0, 1]])
DIST = np.array([0.05, -0.1, 0.001, -0.001, 0.0])


def looking_down(height=0.5):
    # camera 0.5 m above the board plane z = 0, optical axis (+z cam) pointing down (-z world)
    r = np.diag([1.0, -1.0, -1.0])
    return transform_from(r, [0.0, 0.0, height])


def test_project_centre_is_principal_point():
    px = project([[0, 0, 0]], looking_down(), K, np.zeros(5))
    assert_allclose(px, [[319.5, 239.5]], atol=1e-9)


def test_back_projection_inverts_projection(rng):
    cam2board = looking_down()
    pts = np.column_stack([rng.uniform(-0.1, 0.1, (20, 2)), np.zeros(20)])
    px = project(pts, cam2board, K, DIST)
    assert_allclose(pixels_to_plane(px, invert_transform(cam2board), K, DIST), pts, atol=1e-6)


def test_plane_displacement_scale():
    # 6 px at f = 600 and 0.5 m is 5 mm on the plane (near the image centre)
    board2cam = invert_transform(looking_down())
    d = plane_displacement_m([[319.5, 239.5]], [[325.5, 239.5]], board2cam, K, np.zeros(5))
    assert d[0] == pytest.approx(0.005, rel=1e-3)


def test_holloway_parts_isolate_position_and_orientation(rng):
    pts = np.column_stack([rng.uniform(-0.1, 0.1, (30, 2)), np.zeros(30)])
    true = looking_down()
    moved = true.copy()
    moved[:3, 3] += [0.005, 0, 0]
    parts = holloway_decomposition(pts, true, moved, K, np.zeros(5))
    assert_allclose(parts["orientation"], 0, atol=1e-9)
    assert_allclose(parts["total"], parts["position"])
    assert np.median(parts["position"]) == pytest.approx(6.0, rel=0.02)
    turned = true.copy()
    turned[:3, :3] = true[:3, :3] @ rot.matrix_from_quat(rot.quat_from_rotvec([0, np.radians(1.0), 0]))
    parts = holloway_decomposition(pts, true, turned, K, np.zeros(5))
    assert_allclose(parts["position"], 0, atol=1e-9)
    # Holloway's rule of thumb: 1 degree ~ 10.5 px at f = 600
    assert np.median(parts["orientation"]) == pytest.approx(10.5, rel=0.05)


def test_error_stats_ignores_nan():
    s = ErrorStats.of([1.0, np.nan, 3.0])
    assert (s.count, s.mean, s.median, s.max) == (2, 2.0, 2.0, 3.0)
    assert ErrorStats.of([]).count == 0
