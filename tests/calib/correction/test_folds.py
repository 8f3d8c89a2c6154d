import numpy as np
import pytest

from arreg.calib.correction.folds import spatial_folds


def test_every_cube_lies_in_one_fold_and_every_fold_is_used():
    p = np.random.default_rng(1).uniform(-1, 1, (2000, 3))
    f = spatial_folds(p, folds=5, block_m=0.25, seed=3)
    assert set(f) == set(range(5))
    cell = np.floor((p - p.min(axis=0)) / 0.25).astype(int)
    for c in np.unique(cell, axis=0)[:50]:
        assert len(set(f[np.all(cell == c, axis=1)])) == 1


def test_neighbours_across_folds_are_a_block_apart():
    # a test sample's nearest training sample lies in another cube: farther than random folds give
    from scipy.spatial import cKDTree
    p = np.random.default_rng(2).uniform(-1, 1, (3000, 3))
    blocked = spatial_folds(p, folds=5, block_m=0.4)
    rand = np.random.default_rng(0).integers(0, 5, len(p))
    def mean_gap(f):
        gaps = []
        for k in range(5):
            d, _ = cKDTree(p[f != k]).query(p[f == k])
            gaps.append(d.mean())
        return np.mean(gaps)
    assert mean_gap(blocked) > 1.5 * mean_gap(rand)


def test_same_seed_same_folds_and_bad_arguments():
    p = np.random.default_rng(0).uniform(0, 1, (300, 3))
    assert np.array_equal(spatial_folds(p, seed=4), spatial_folds(p, seed=4))
    with pytest.raises(ValueError, match="occupied"):
        spatial_folds(p, folds=5, block_m=10.0)
    with pytest.raises(ValueError, match="folds"):
        spatial_folds(p, folds=1)
    with pytest.raises(ValueError, match="finite"):
        spatial_folds(np.full((3, 3), np.nan))
