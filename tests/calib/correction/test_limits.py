"""The README's limits: what every correction method does at its limits (each defined in its docstring).

* outside the calibrated region: the query is clamped to the table's / data's box, so the
  correction continues C0 outward, and ``inside`` is False;
* NaN coordinates: NaN out (batch and single reading), ``inside`` False — never a number;
* a quaternion that is not exactly unit (within the readers' 1e-3): the corrected rotation is
  the same rotation, the norm stays within that tolerance;
* q and -q: the same corrected rotation.
"""
from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from arreg.calib import rotations as rot
from arreg.calib.correction import build_model
from arreg.calib.readings_csv import QUAT_NORM_TOLERANCE

# The box-clamping test covers the position-indexed methods; the orientation-dependent ones
# (a 3D table plus an orientation residual) are in every other limit test.
BOX_METHODS = ["lut", "polynomial", "rbf-thin-plate", "rbf-multiquadric"]
METHODS = BOX_METHODS + ["orientation-lut", "orientation-poly"]


@pytest.fixture(scope="module")
def models(train_world):
    return {m: build_model(m, train_world, **({"resolution": 0.1} if m == "lut" else {}), bound=False) for m in METHODS}


def _box(model) -> tuple[np.ndarray, np.ndarray]:
    """The box queries are clamped to."""
    if model.method == "lut":
        g = model.grid
        return g.origin_m, g.origin_m + g.resolution_m * (np.array(g.shape) - 1)
    return model.support.lo, model.support.hi


def _random_quats(rng, n):
    return rot.normalize(rng.normal(size=(n, 4)))


@pytest.mark.parametrize("method", BOX_METHODS)
def test_outside_is_clamped_c0_and_flagged(method, models):
    model = models[method]
    rng = np.random.default_rng(11)
    lo, hi = _box(model)
    span = hi - lo
    # beyond the box by up to a span, on random sides
    p = lo + span * rng.uniform(-1.0, 2.0, (200, 3))
    p = p[np.any((p < lo) | (p > hi), axis=1)]
    clamped = np.clip(p, lo, hi)
    d_out, q_out = model.correction_at(p)
    d_in, q_in = model.correction_at(clamped)
    assert_allclose(d_out, d_in, atol=1e-12)
    assert_allclose(rot.angle_between_deg(q_out, q_in), 0.0, atol=1e-6)
    assert not model.inside(p).any()
    # C0 at the faces: just outside and just inside give the same correction
    face = lo + span * rng.uniform(0.1, 0.9, (50, 3))
    face[:, 0] = hi[0]
    eps = np.array([1e-9, 0.0, 0.0])
    assert_allclose(model.correction_at(face + eps)[0], model.correction_at(face - eps)[0], atol=1e-6)


@pytest.mark.parametrize("method", METHODS)
def test_nan_in_gives_nan_out_and_not_inside(method, models):
    model = models[method]
    rng = np.random.default_rng(12)
    p = rng.uniform(-0.3, 0.3, (6, 3))
    p[[1, 4], [0, 2]] = np.nan
    q = _random_quats(rng, 6)
    cp, cq = model.correct(p, q)
    bad = np.isnan(p).any(axis=1)
    assert np.isnan(cp[bad]).all() and np.isnan(cq[bad]).all()
    assert np.isfinite(cp[~bad]).all() and np.isfinite(cq[~bad]).all()
    assert not model.inside(p)[bad].any()
    one_p, one_q = model.correct_one(p[1], q[1])
    assert np.isnan(one_p).all() and np.isnan(one_q).all()


def _scaled(rng, n):
    """Norms off by up to the readers' tolerance."""
    return 1.0 + rng.uniform(-1, 1, (n, 1)) * QUAT_NORM_TOLERANCE


def _sign_flipped(rng, n):
    """q or -q at random: the same rotations."""
    return np.where(rng.random((n, 1)) < 0.5, -1.0, 1.0)


@pytest.mark.parametrize("change", [_scaled, _sign_flipped], ids=["non-unit", "sign-flipped"])
@pytest.mark.parametrize("method", METHODS)
def test_same_rotation_in_gives_the_same_correction(method, change, models):
    model = models[method]
    rng = np.random.default_rng(14)
    p = rng.uniform(-0.4, 0.4, (200, 3))
    q = _random_quats(rng, 200)
    factor = change(rng, 200)
    cp, cq = model.correct(p, q)
    fp, fq = model.correct(p, q * factor)
    assert_allclose(fp, cp, atol=1e-12)
    assert_allclose(rot.angle_between_deg(fq, cq), 0.0, atol=1e-5)
    assert np.all(np.abs(np.linalg.norm(fq, axis=1) - 1.0) <= QUAT_NORM_TOLERANCE * (1 + 1e-9))
    for i in range(3):
        _, one = model.correct_one(p[i], q[i] * factor[i])
        assert rot.angle_between_deg(one, cq[i]) < 1e-5
        assert abs(np.linalg.norm(one) - 1.0) <= QUAT_NORM_TOLERANCE * (1 + 1e-9)


def test_lut_table_sign_flips_do_not_change_the_correction(models):
    """The table's stored error quaternions may come in either sign (a file written by another tool)."""
    from arreg.calib.correction.lut import LutModel

    model = models["lut"]
    rng = np.random.default_rng(15)
    flip = np.where(rng.random(model.error_quat_wxyz.shape[:3] + (1,)) < 0.5, -1.0, 1.0)
    flipped = LutModel(model.metadata, model.delta_m, model.error_quat_wxyz * flip, model.valid, model.count,
                       model.weight)
    p = rng.uniform(-0.4, 0.4, (300, 3))
    q = _random_quats(rng, 300)
    _, a = model.correct(p, q)
    _, b = flipped.correct(p, q)
    assert_allclose(rot.angle_between_deg(a, b), 0.0, atol=1e-6)


@pytest.mark.parametrize("method", METHODS)
def test_one_reading_is_inside_exactly_where_the_batch_is(method, models):
    model = models[method]
    rng = np.random.default_rng(15)
    lo, hi = (model.grid.origin_m, model.grid.origin_m + model.grid.resolution_m * (np.array(model.grid.shape) - 1)) \
        if method == "lut" else (np.full(3, -0.7), np.full(3, 0.7))
    p = rng.uniform(lo - 0.2, hi + 0.2, (400, 3))
    p[:8] = np.where(rng.random((8, 3)) < 0.5, lo, hi)  # on the box's faces and corners
    p[8, 1] = np.nan
    batch = model.inside(p)
    assert batch.any() and not batch.all()
    assert [model.inside_one(x) for x in p] == batch.tolist()
