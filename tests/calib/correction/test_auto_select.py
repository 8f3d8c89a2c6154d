"""``--method auto``'s choice: the one-standard-error rule, blocked folds, and an RBF where it is far better."""
from dataclasses import asdict

import numpy as np
import pytest

from arreg.calib.correction import auto_select as au
from arreg.calib.correction import build_model
from arreg.calib.correction.folds import spatial_folds
from arreg.calib.correction.registry import METHODS
from arreg.calib.correction.synthetic import bump_distortion_m, make_samples
from arreg.calib.correction.table_options import TableOptions
from arreg.calib.noise_cutoffs import NoiseCutoffs

TABLE, CUTOFFS = asdict(TableOptions()), asdict(NoiseCutoffs())


def bumps(n, seed, radius_m=0.8):
    return make_samples(n, seed=seed, radius_m=radius_m, noise_pos_m=0.0002, noise_deg=0.01,
                        position_distortion=bump_distortion_m)


def scored(name, score, se, error=None):
    return au.Scored(au.Candidate(name), score=score, score_se=se, error=error)


def test_candidates_start_with_the_callers_table_and_cover_every_method():
    table = {**TABLE, "resolution": 0.1}
    grid = au.candidates(table)
    assert grid[0] == au.Candidate("lut", table)
    assert {c.method for c in grid} == set(METHODS)
    assert len(grid) == len({c.name for c in grid})
    # the caller's table equal to a variant is not listed twice
    same = au.candidates({**TABLE, "resolution": 0.1, "sigma": 0.1, "cutoff": 0.3})
    assert sum(c.method == "lut" for c in same) == 3


def test_one_standard_error_rule():
    chosen, why = au.choose([scored("lut", 3.0, 0.2), scored("rbf", 2.9, 0.15)])
    assert chosen.method == "lut" and "within its standard error" in why
    chosen, why = au.choose([scored("lut", 3.0, 0.2), scored("rbf", 2.8, 0.15), scored("poly", 2.9, 0.01)])
    assert chosen.method == "rbf" and "more than its standard error" in why
    assert au.choose([scored("lut", 2.0, 0.2), scored("rbf", 2.5, 0.1)])[0].method == "lut"


def test_failed_default_and_all_failed():
    chosen, why = au.choose([scored("lut", np.nan, np.nan, "fold 1: boom"), scored("rbf", 2.0, 0.1)])
    assert chosen.method == "rbf" and "default failed" in why
    with pytest.raises(ValueError, match="every candidate failed: lut: nope"):
        au.choose([scored("lut", np.nan, np.nan, "nope")])


def test_every_sample_is_held_out_once_by_whole_cubes(monkeypatch):
    samples = make_samples(300, seed=3, radius_m=0.6)
    seen = []
    real = au.fit_fold

    def spy(candidate, train, error_frame, cutoffs):
        seen.append(set(train.sample_id.tolist()))
        return real(candidate, train, error_frame, cutoffs)

    monkeypatch.setattr(au, "fit_fold", spy)
    sel = au.select_method(samples, TABLE, error_frame="world", cutoffs=CUTOFFS, grid=[au.Candidate("lut", TABLE)])
    fold = spatial_folds(samples.tracker_position_m, au.FOLDS, au.BLOCK_M, au.SEED)
    assert len(seen) == au.FOLDS and len(sel.scored[0].fold_scores) == au.FOLDS
    for f, train in enumerate(seen):
        assert train == set(samples.sample_id[fold != f].tolist())


def test_a_candidate_failing_in_a_fold_is_reported_not_chosen():
    samples = make_samples(300, seed=3, radius_m=0.6)
    grid = [au.Candidate("lut", TABLE), au.Candidate("lut", {**TABLE, "sigma": -1.0})]
    sel = au.select_method(samples, TABLE, error_frame="world", cutoffs=CUTOFFS, grid=grid)
    assert sel.chosen == grid[0]
    bad = sel.to_json()["candidates"][1]
    assert bad["error"].startswith("fold 1:") and "positive" in bad["error"] and bad["score"] is None


def test_too_few_samples_is_a_clear_error():
    with pytest.raises(ValueError, match="at least 10 quiet samples"):
        au.select_method(make_samples(8, seed=3), TABLE, error_frame="world", cutoffs=CUTOFFS)


@pytest.mark.slow
def test_picks_an_rbf_where_it_is_far_better_and_it_holds_on_a_test_set():
    """Sparse samples of a field of bumps: the table removes ~75 % of the error, the RBF ~96 %
    (benchmarks/RESULTS.md, "Choosing a method")."""
    train, test = bumps(400, 1), bumps(1000, 2, 0.75)
    sel = au.select_method(train, TABLE, error_frame="world", cutoffs=CUTOFFS)
    assert sel.chosen.method.startswith("rbf-"), sel.reason
    by_name = {s.candidate.name: s for s in sel.scored}
    assert by_name[sel.chosen.name].score < 0.5 * sel.scored[0].score
    chosen = build_model(sel.chosen.method, train, **sel.chosen.params)
    default = build_model("lut", train, **TABLE)
    pos_chosen, _ = au.sample_scores(chosen, test)
    pos_default, _ = au.sample_scores(default, test)
    before = 1000 * np.linalg.norm(test.tracker_position_m - test.truth_position_m, axis=1).mean()
    assert pos_chosen.mean() < 0.1 * before and pos_default.mean() > 0.15 * before
    assert pos_chosen.mean() < 0.3 * pos_default.mean()
    json = sel.to_json()
    assert json["chosen"] == sel.chosen.name and len(json["candidates"]) == len(sel.scored)
