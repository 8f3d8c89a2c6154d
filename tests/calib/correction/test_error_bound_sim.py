"""The error bound's figures on the simulated UNC lab, pinned: a model built from one ``sim collect``
session, judged on an independent session (another seed). ``benchmarks/RESULTS.md`` ("Error
bound") has the full-size figures; these sizes keep the test under a minute."""
import numpy as np
import pytest
from scipy.stats import spearmanr

from arreg.calib.correction import build_model
from arreg.calib.metrics import orientation_error_deg, position_error_m
from arreg.calib.samples import summarize_samples
from arreg.tracking.resources import lab_path
from arreg.tracking.sim.lab import Lab
from arreg.tracking.sim.operator import collect_readings

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def sessions():
    lab = Lab.from_toml(lab_path("unc-lab"))
    train = summarize_samples(collect_readings(lab, 2000, seed=31))
    test = summarize_samples(collect_readings(lab, 1200, seed=32))
    return train, test.subset(test.quiet_mask())


def _figures(model, test):
    p, q, b_pos, b_ori = model.correct_with_bound(test.tracker_position_m, test.tracker_quat_wxyz)
    r_pos = position_error_m(p, test.truth_position_m)
    r_ori = np.radians(orientation_error_deg(q, test.truth_quat_wxyz))
    inside = model.inside(test.tracker_position_m)
    return {"pos_coverage": np.mean(r_pos <= b_pos), "ori_coverage": np.mean(r_ori <= b_ori),
            "pos_sharpness": np.median(b_pos) / np.median(r_pos), "ori_sharpness": np.median(b_ori) / np.median(r_ori),
            "pos_spearman": spearmanr(b_pos, r_pos)[0], "outside": int((~inside).sum()),
            "outside_wider": np.median(b_pos[~inside]) / np.median(b_pos[inside])}


# method -> the largest sharpness (median bound / median residual) pinned, position and orientation:
# measured here 2.25 / 1.70 (lut) and 2.40 / 2.00 (orientation-poly), RESULTS.md has more; the target of 2
# is below what a norm bound reaches for this lab's mostly tangential (2-D) residual (chi2: 2.08).
PINNED_SHARPNESS = {"lut": (2.5, 2.0), "orientation-poly": (2.7, 2.3)}


@pytest.mark.parametrize("method", sorted(PINNED_SHARPNESS))
def test_bound_is_calibrated_on_an_independent_session(sessions, method):
    train, test = sessions
    f = _figures(build_model(method, train), test)
    assert 0.93 <= f["pos_coverage"] <= 0.97, f
    assert 0.93 <= f["ori_coverage"] <= 0.97, f
    assert f["pos_spearman"] >= 0.5, f
    assert f["pos_sharpness"] <= PINNED_SHARPNESS[method][0], f
    assert f["ori_sharpness"] <= PINNED_SHARPNESS[method][1], f
    # the independent session has samples outside the table: their bounds are wider
    assert f["outside"] >= 20 and f["outside_wider"] > 1.3, f
