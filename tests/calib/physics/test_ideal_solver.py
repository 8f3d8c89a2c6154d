import numpy as np
import pytest
from numpy.testing import assert_allclose

from arreg.calib import rotations as rot
from arreg.calib.physics.dipole import dipole_tensor
from arreg.calib.physics.ideal_solver import HEMISPHERES, closed_form, refine, solve_pose


def _random_poses(rng, n, hemisphere="lower"):
    d = rng.normal(size=(n, 3))
    axis = np.asarray(HEMISPHERES[hemisphere])
    d = np.where((d @ axis)[:, None] < 0, d - 2 * (d @ axis)[:, None] * axis, d)
    d /= np.linalg.norm(d, axis=1)[:, None]
    d = d[(d @ axis) > 0.05]  # not on the hemisphere's equator, where it is ambiguous
    p = d * rng.uniform(0.2, 2.5, len(d))[:, None]
    return p, rot.normalize(rng.normal(size=(len(d), 4)))


def _ideal_measurement(p, q):
    return np.swapaxes(rot.matrix_from_quat(q), 1, 2) @ dipole_tensor(p)


@pytest.mark.parametrize("hemisphere", sorted(HEMISPHERES))
def test_ideal_field_is_inverted_exactly_over_the_hemisphere(rng, hemisphere):
    p, q = _random_poses(rng, 3000, hemisphere)
    pos, quat = solve_pose(_ideal_measurement(p, q), hemisphere)
    assert np.abs(pos - p).max() < 1e-6
    assert rot.angle_between_deg(quat, q).max() < 1e-4


def test_other_hemisphere_is_reported_mirrored(rng):
    # a dipole field is even: above the ERT the lower-hemisphere device reports -p, same rotation
    p, q = _random_poses(rng, 200, "upper")
    pos, quat = solve_pose(_ideal_measurement(p, q), "lower")
    assert_allclose(pos, -p, atol=1e-9)
    assert rot.angle_between_deg(quat, q).max() < 1e-6


def test_gauss_newton_converges_from_a_perturbed_start(rng):
    p, q = _random_poses(rng, 500)
    m = _ideal_measurement(p, q)
    r0 = rot.matrix_from_quat(q) @ rot.matrix_from_quat(rot.quat_from_rotvec(0.05 * rng.normal(size=(len(p), 3))))
    pos, rmat = refine(m, p + 0.03 * rng.normal(size=p.shape), r0, iterations=20)
    assert np.abs(pos - p).max() < 1e-9
    assert_allclose(rmat, rot.matrix_from_quat(q), atol=1e-9)


def test_closed_form_is_exact_and_refinement_fits_distorted_data_better(rng):
    p, q = _random_poses(rng, 300)
    m = _ideal_measurement(p, q)
    p0, _ = closed_form(m)
    assert np.abs(p0 - p).max() < 1e-9
    distorted = m + 0.02 * rng.normal(size=m.shape) * np.abs(m).max(axis=(1, 2))[:, None, None]
    pc, rc = closed_form(distorted)
    pr, rr = refine(distorted, pc, rc)

    def resid(pp, rm):
        return np.linalg.norm(distorted - np.swapaxes(rm, 1, 2) @ dipole_tensor(pp), axis=(1, 2))

    assert np.all(resid(pr, rr) <= resid(pc, rc) + 1e-12)
