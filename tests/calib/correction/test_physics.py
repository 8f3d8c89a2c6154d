"""Method ``physics`` on simulated labs, including labs its model does not share exactly.

Modest versions of the figures in benchmarks/RESULTS.md ("Physics"): small sample counts, so the
thresholds leave room.
"""
import numpy as np
import pytest
from numpy.testing import assert_allclose

from arreg.app.studies.orientation_dependence import collected_samples
from arreg.calib.correction import build_model, load_model, save_model
from arreg.calib.correction.synthetic import make_samples
from arreg.calib.metrics import orientation_error_deg, position_error_m
from arreg.calib.physics.measurement_model import PARAM_NAMES
from arreg.tracking.resources import lab_path
from arreg.tracking.sim.lab import Lab

from physics_labs import PERTURBATIONS, orientation_split, perturbed_lab

TRAIN_N = 3000


def _quiet(samples):
    return samples.subset(samples.quiet_mask())


def mean_errors(model, samples):
    """Mean position (mm) and orientation (deg) error after ``model`` over ``samples``."""
    p, q = model.correct(samples.tracker_position_m, samples.tracker_quat_wxyz)
    return 1e3 * position_error_m(p, samples.truth_position_m).mean(), orientation_error_deg(q, samples.truth_quat_wxyz).mean()


def compare(train, test, methods=("lut", "physics")):
    """Each method's mean errors on the test samples inside the 3D table built from ``train``."""
    models = {m: build_model(m, train, bound=False) for m in methods}
    test = test.subset(models["lut"].inside(test.tracker_position_m))
    return models, {m: mean_errors(model, test) for m, model in models.items()}


@pytest.fixture(scope="module")
def unc_lab():
    return Lab.from_toml(lab_path("unc-lab"))


@pytest.fixture(scope="module")
def unc(unc_lab):
    return compare(collected_samples(unc_lab, TRAIN_N, seed=1), _quiet(collected_samples(unc_lab, 1500, seed=2)))


def test_random_split_far_below_the_3d_table(unc):
    models, err = unc
    assert models["physics"].metadata["physics"]["accepted"]
    assert err["physics"][0] <= 0.3 * err["lut"][0]
    assert err["physics"][1] <= 0.1 * err["lut"][1]


def test_orientations_never_seen_in_training(unc_lab):
    """Trained within 50° of one orientation, tested ≥ 90° from it (the issue's targets: ≤ 0.5×
    and ≤ 0.3× the 3D table's)."""
    train, test = orientation_split(_quiet(collected_samples(unc_lab, 10000, seed=1)), 50.0)
    _, err = compare(train, test)
    assert err["physics"][0] <= 0.5 * err["lut"][0]
    assert err["physics"][1] <= 0.3 * err["lut"][1]


@pytest.mark.parametrize("kind", PERTURBATIONS)
def test_helps_on_labs_the_model_does_not_share(kind):
    """Another receiver, an extra metal object, another floor, all three: fitted on that lab's
    own samples, the model never sees the simulator's parameters."""
    lab = perturbed_lab(kind)
    pool = _quiet(collected_samples(lab, 12000, seed=1))
    models, err = compare(pool.subset(np.arange(len(pool)) < TRAIN_N), pool.subset(np.arange(len(pool)) >= 6000))
    assert models["physics"].metadata["physics"]["accepted"]
    assert err["physics"][0] <= 0.7 * err["lut"][0] and err["physics"][1] <= 0.5 * err["lut"][1]
    train, test = orientation_split(pool, 50.0)
    _, err = compare(train, test)
    assert err["physics"][0] <= 0.5 * err["lut"][0] and err["physics"][1] <= 0.35 * err["lut"][1]


def test_few_samples_beat_the_paper_sized_3d_table(unc_lab):
    """≤ 1000 samples against the table from the paper's 12801."""
    test = _quiet(collected_samples(unc_lab, 1500, seed=2))
    lut = build_model("lut", collected_samples(unc_lab, 12801, seed=1), bound=False)
    physics = build_model("physics", collected_samples(unc_lab, 1000, seed=3), bound=False)
    test = test.subset(lut.inside(test.tracker_position_m) & physics.inside(test.tracker_position_m))
    (lp, lo), (pp, po) = mean_errors(lut, test), mean_errors(physics, test)
    assert pp < lp and po < lo


def test_reports_parameters_uncertainty_and_explained_shares(unc):
    meta = unc[0]["physics"].metadata["physics"]
    assert list(meta["fit"]["params"]) == list(PARAM_NAMES)
    assert meta["fit"]["params"]["receiver_C00"]["std"] < 1e-3
    shares = meta["validation"]["explained"]
    for kind in ("position_mm", "orientation_deg"):
        assert shares[kind]["share_physics"] > 0.8 and shares[kind]["after_residual"] < shares[kind]["after_physics"]
    assert "explained_training" in meta


def test_correct_one_matches_the_batch(unc, unc_lab):
    model = unc[0]["physics"]
    s = collected_samples(unc_lab, 40, seed=5)
    p, q = s.tracker_position_m.copy(), s.tracker_quat_wxyz
    p[0] = [2.5, -1.0, 2.0]  # far outside the table
    bp, bq = model.correct(p, q)
    for i in range(len(p)):
        op, oq = model.correct_one(p[i], q[i])
        assert_allclose(op, bp[i], atol=1e-6) and assert_allclose(oq, bq[i], atol=1e-6)
        assert model.inside_one(p[i]) == model.inside(p[i:i + 1])[0]


def test_save_load_round_trip(unc, unc_lab, tmp_path):
    model = unc[0]["physics"]
    save_model(model, tmp_path / "m.npz")
    back = load_model(tmp_path / "m.npz")
    assert back.method == "physics" and back.metadata == model.metadata and back.accepted
    s = collected_samples(unc_lab, 200, seed=6)
    for a, b in zip(model.correct(s.tracker_position_m, s.tracker_quat_wxyz),
                    back.correct(s.tracker_position_m, s.tracker_quat_wxyz)):
        assert_allclose(a, b, atol=0)


def test_falls_back_where_the_model_does_not_fit():
    """Synthetic errors that no coil or floor produces: the held-out check refuses the model, which
    becomes orientation-poly and says why."""
    train = make_samples(2000, seed=1, radius_m=0.6)
    train.tracker_position_m[:, 2] += 1.0  # below the transmitter, where the model could apply
    train.truth_position_m[:, 2] += 1.0
    model = build_model("physics", train, bound=False)
    meta = model.metadata["physics"]
    assert not model.accepted and not meta["accepted"] and meta["method"] == "orientation-poly"
    assert "not reduced" in meta["reason"] or "not identifiable" in meta["reason"]
    direct = build_model("orientation-poly", train, bound=False)
    p, q = train.tracker_position_m[:100], train.tracker_quat_wxyz[:100]
    assert_allclose(model.correct(p, q)[0], direct.correct(p, q)[0], atol=1e-12)


def test_residual_method_can_be_chosen(unc_lab):
    train = collected_samples(unc_lab, 1500, seed=1)
    model = build_model("physics", train, residual="orientation-poly", lut_resolution=0.1, bound=False)
    assert model.residual.method == "orientation-poly" and model.metadata["physics"]["accepted"]
    assert model.residual.base.metadata["params"]["resolution"] == 0.1


@pytest.mark.parametrize("bad, match", [({"resolutoin": 0.1}, "unknown parameter"),
                                        ({"residual": "physics"}, "data-driven"),
                                        ({"fallback": "nope"}, "unknown correction method")])
def test_bad_parameters_are_refused(bad, match):
    with pytest.raises(ValueError, match=match):
        build_model("physics", make_samples(200, seed=5), bound=False, **bad)


def test_bound_is_fitted(unc_lab):
    model = build_model("physics", collected_samples(unc_lab, 1200, seed=1))
    assert model.bound is not None and model.metadata["physics"]["accepted"]
    s = collected_samples(unc_lab, 50, seed=7)
    _, _, pos95, ori95 = model.correct_with_bound(s.tracker_position_m, s.tracker_quat_wxyz)
    assert np.all(np.isfinite(pos95)) and np.all(np.isfinite(ori95))


def test_local_error_frame_works_too(unc_lab):
    train = collected_samples(unc_lab, 1500, seed=1)
    model = build_model("physics", train, error_frame="local", bound=False)
    assert model.error_frame == model.residual.error_frame == "local" and model.accepted
    test = _quiet(collected_samples(unc_lab, 400, seed=2))
    test = test.subset(model.inside(test.tracker_position_m))
    lut = build_model("lut", train, error_frame="local", bound=False)
    assert mean_errors(model, test)[1] <= 0.2 * mean_errors(lut, test)[1]


def test_unidentifiable_parameters_fall_back(unc_lab):
    """Every sample at one position: the background field's gradient cannot be told apart, so a
    model forced to have one is refused (without it the 19 parameters are determined there)."""
    from arreg.app.studies.orientation_dependence import measure_samples
    from arreg.calib import rotations as rot

    rng = np.random.default_rng(0)
    q = rot.canonical(rot.normalize(rng.normal(size=(400, 4))))
    samples = measure_samples(unc_lab, np.tile([0.3, 0.2, 1.0], (400, 1)), q, seed=1)
    model = build_model("physics", samples, background=True, bound=False)
    assert not model.accepted and "not identifiable" in model.metadata["physics"]["reason"]
    assert build_model("physics", samples, background=False, bound=False).accepted
