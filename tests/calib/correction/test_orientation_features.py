"""The orientation features span exactly the errors a coil imperfection produces."""
import numpy as np
from numpy.testing import assert_allclose

from arreg.calib import rotations as rot
from arreg.calib.orientation_features import (DESIGN_FROM_MONOMIALS, N_FEATURES, orientation_design,
                                        quadratic_monomials_one)


def _random_quats(n, seed):
    q = np.random.default_rng(seed).normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def test_35_independent_zero_mean_features():
    x = orientation_design(_random_quats(20000, 0))
    assert x.shape == (20000, N_FEATURES)
    assert np.linalg.matrix_rank(x) == N_FEATURES
    assert_allclose(x[:, 0], 1.0)
    assert np.abs(x[:, 1:].mean(axis=0)).max() < 0.02  # uniform rotations: every non-constant mean is 0


def test_spans_every_entry_of_R_E_Rt():
    """Any entry of R·E·Rᵀ, for any E, is a linear combination of the features (exactly)."""
    q = _random_quats(500, 1)
    r = rot.matrix_from_quat(q)
    e = np.random.default_rng(2).normal(size=(3, 3))
    target = (r @ e @ np.swapaxes(r, 1, 2)).reshape(-1, 9)
    x = orientation_design(q)
    coef, *_ = np.linalg.lstsq(x, target, rcond=None)
    assert_allclose(x @ coef, target, atol=1e-10)


def test_does_not_span_higher_degrees():
    """A degree-3 function (R_00³) is not representable: the space is exactly degrees 0-2."""
    q = _random_quats(2000, 3)
    x = orientation_design(q)
    y = rot.matrix_from_quat(q)[:, 0, 0] ** 3
    coef, *_ = np.linalg.lstsq(x, y, rcond=None)
    assert np.abs(x @ coef - y).max() > 0.05


def test_sign_of_the_quaternion_does_not_matter():
    q = _random_quats(50, 4)
    assert_allclose(orientation_design(q), orientation_design(-q), atol=1e-14)


def test_single_reading_monomials_map_to_the_design():
    for q in _random_quats(20, 5) * 1.3:  # unnormalised input is normalised
        assert_allclose(DESIGN_FROM_MONOMIALS @ quadratic_monomials_one(q), orientation_design(q), atol=1e-14)
