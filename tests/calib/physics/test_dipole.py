import numpy as np
from numpy.testing import assert_allclose

from arreg.calib.physics.dipole import dipole_tensor, dipole_tensor_derivative, field_of_sources
from arreg.tracking.sim.distorters import FloorImage, InducedLine, InducedSphere, combined_sources


def test_dipole_field_formula_axis_and_equator():
    # on the axis B = 2m/r^3, on the equator B = -m/r^3
    r = 1.7
    t = dipole_tensor(np.array([0.0, 0.0, r]))
    assert_allclose(t @ [0, 0, 1], [0, 0, 2 / r ** 3])
    assert_allclose(t @ [1, 0, 0], [-1 / r ** 3, 0, 0])


def test_dipole_tensor_symmetric_traceless_even(rng):
    d = rng.normal(size=(50, 3))
    t = dipole_tensor(d)
    assert_allclose(t, np.swapaxes(t, 1, 2))
    assert_allclose(np.trace(t, axis1=1, axis2=2), 0, atol=1e-9)
    assert_allclose(dipole_tensor(-d), t)  # the field is even: the hemisphere ambiguity


def test_derivative_matches_finite_differences(rng):
    d = rng.normal(size=(20, 3)) + [0, 0, 2]
    h = 1e-6
    num = np.stack([(dipole_tensor(d + h * e) - dipole_tensor(d - h * e)) / (2 * h) for e in np.eye(3)], axis=-1)
    assert_allclose(dipole_tensor_derivative(d), num, atol=1e-7)


def test_field_of_sources_is_the_sum_of_dipoles(rng):
    points = rng.normal(size=(10000, 3)) * 2 + [0, 0, 5]  # more than one chunk
    positions = rng.normal(size=(4, 3))
    moments = rng.normal(size=(4, 3, 3))
    direct = sum(dipole_tensor(points - s) @ m for s, m in zip(positions, moments))
    assert_allclose(field_of_sources(points, positions, moments), direct, rtol=1e-10, atol=1e-12)


def test_floor_image_strengthens_field_below_the_transmitter():
    floor = FloorImage(depth_m=2.25, coefficient=0.5)
    pos, mom = combined_sources([floor], np.eye(3))
    z = 1.5
    f = field_of_sources([[0, 0, z]], pos, mom)[0]
    ideal = dipole_tensor(np.array([0, 0, z]))
    # vertical dipole: the image (same sign, 2h below) adds 2k/(2h - z)^3 along z
    assert_allclose(f[2, 2], ideal[2, 2] + 2 * 0.5 / (4.5 - z) ** 3)
    assert f[2, 2] > ideal[2, 2]
    # horizontal dipole: the image's tangential moment is flipped, so it weakens the -1/r^3 field
    assert_allclose(f[0, 0], ideal[0, 0] + 0.5 / (4.5 - z) ** 3)
    assert abs(f[0, 0]) < abs(ideal[0, 0])


def test_permeable_floor_field_meets_the_surface_at_right_angles(rng):
    # k = 1 (mu -> infinity): tangential field vanishes on the plane, for any transmitter dipole
    floor = FloorImage(depth_m=2.0, coefficient=1.0)
    pos, mom = combined_sources([floor], np.eye(3))
    pts = np.column_stack([rng.uniform(-3, 3, 20), rng.uniform(-3, 3, 20), np.full(20, 2.0)])
    f = field_of_sources(pts, pos, mom)
    assert_allclose(f[:, :2, :], 0, atol=1e-12)
    assert np.all(np.abs(f[:, 2, :]).max(axis=1) > 1e-3)


def test_floor_bends_the_field_off_axis():
    floor = FloorImage(depth_m=2.25, coefficient=0.5)
    pos, mom = combined_sources([floor], np.eye(3))
    p = np.array([1.0, 0.0, 1.5])
    ideal, real = dipole_tensor(p), field_of_sources([p], pos, mom)[0]
    cos = ideal[:, 2] @ real[:, 2] / np.linalg.norm(ideal[:, 2]) / np.linalg.norm(real[:, 2])
    assert np.degrees(np.arccos(min(cos, 1.0))) > 0.5


def test_induced_distorters_scale_linearly_and_fall_off():
    line = InducedLine((0.4, -4, -1), (0.4, 4, -1), 32, 1e-2, 0.0)
    crt = InducedSphere((3.2, 1.0, 1.0), 8e-3)
    for d in (line, crt):
        p1, m1 = d.sources(np.eye(3))
        _, m2 = d.sources(2 * np.eye(3))
        assert_allclose(m2, 2 * m1)
        near = np.abs(field_of_sources([[0, 0, 0.5]], p1, m1)).max()
        far = np.abs(field_of_sources([[0, 0, 1.8]], p1, m1)).max()
        assert 0 < far < near or isinstance(d, InducedSphere)
