"""Spatially blocked cross-validation folds.

Neighbouring samples of a tracker calibration share their distortion, so a random K-fold
split lets a table "predict" a test sample from its neighbours a few millimetres away and
reports an error far below what a reading in an unsampled place gets. Blocked folds cut the
volume into cubes of ``block_m`` and give each cube, with every sample in it, to one fold:
a test sample's nearest training neighbours are then at least a cube face away.
"""
from __future__ import annotations

import numpy as np


def spatial_folds(position_m: np.ndarray, folds: int = 5, block_m: float = 0.2, seed: int = 0) -> np.ndarray:
    """(N,) int fold index in ``0 .. folds-1`` for positions (N, 3) m.

    Cubes of side ``block_m`` (aligned to the data's lower corner) are shuffled with ``seed``
    and dealt to the folds in turn, so fold sizes differ by at most one cube's samples per
    fold when the cubes hold similar counts. Raises ValueError when there are fewer occupied
    cubes than folds (a fold would be empty) or the arguments are out of range.
    """
    p = np.asarray(position_m, float).reshape(-1, 3)
    if folds < 2:
        raise ValueError(f"folds must be >= 2 (got {folds})")
    if not block_m > 0:
        raise ValueError(f"block_m must be > 0 (got {block_m})")
    if not np.all(np.isfinite(p)):
        raise ValueError("positions must be finite")
    cell = np.floor((p - p.min(axis=0)) / block_m).astype(np.int64)
    _, cube = np.unique(cell, axis=0, return_inverse=True)
    cube = cube.reshape(-1)
    cubes = int(cube.max()) + 1 if len(cube) else 0
    if cubes < folds:
        raise ValueError(f"only {cubes} occupied {block_m} m cube(s) for {folds} folds: use smaller blocks or fewer folds")
    order = np.random.default_rng(seed).permutation(cubes)
    fold_of_cube = np.empty(cubes, dtype=np.int64)
    fold_of_cube[order] = np.arange(cubes) % folds
    return fold_of_cube[cube]
