import numpy as np
import pytest
from numpy.testing import assert_allclose

from arreg.calib.correction import build_model
from arreg.calib.correction.evaluate import evaluate, reduction_percent
from arreg.calib.correction.polynomial import exponents


def test_polynomial_degree_chosen_by_held_out_error(train_world, test_world):
    model = build_model("polynomial", train_world, bound=False)
    scores = model.metadata["holdout_position_error_m_by_degree"]
    chosen = model.metadata["params"]["degree"]
    assert scores[str(chosen)] == min(scores.values())
    assert chosen >= 2  # the synthetic field is not linear
    assert reduction_percent(evaluate(model, test_world), "position_mm") > 80


def test_polynomial_fixed_degree_and_monomials(train_world):
    assert len(exponents(2)) == 10
    model = build_model("polynomial", train_world, degree=1, bound=False)
    assert model.metadata["params"]["degree"] == 1 and model.coef.shape == (4, 6)


@pytest.mark.parametrize("method", ["rbf-thin-plate", "rbf-multiquadric"])
def test_rbf_corrects_held_out_data(train_world, test_world, method):
    r = evaluate(build_model(method, train_world, bound=False), test_world)
    assert reduction_percent(r, "position_mm") > 80
    assert reduction_percent(r, "orientation_deg") > 70


@pytest.mark.parametrize("method", ["polynomial", "rbf-thin-plate"])
def test_global_fits_clamp_outside_and_report_support(train_world, method):
    model = build_model(method, train_world, bound=False)
    far = np.array([[3.0, 0.0, 0.0], [30.0, 0.0, 0.0]])
    d, _ = model.correction_at(far)
    assert_allclose(d[0], d[1])  # clamped to the data box: bounded, continuous
    assert not model.inside(far).any() and model.inside(np.zeros((1, 3))).all()
