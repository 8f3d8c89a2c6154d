"""The safe working volume (``arreg.app.correction.volume_file``) and its slice PNG."""
import numpy as np
import pytest

from arreg.app.correction.volume_file import (OUTSIDE_MM, THRESHOLDS_M, check_region, orientation_set,
                                              safe_volume, write_volume_file)
from arreg.app.correction.volume_slice import render_slice, slice_figure
from arreg.calib.correction import build_model, save_model
from arreg.calib.correction.synthetic import make_samples
from arreg.calib.errors import InputError
from tests.calib.test_nrrd import parse_nrrd, vectors


@pytest.fixture(scope="module")
def model():
    return build_model("lut", make_samples(1500, seed=1, radius_m=0.5))


@pytest.fixture(scope="module")
def volume(model):
    return safe_volume(model, 0.04)


def _centres(v):
    return np.stack(np.meshgrid(*v.axes_m(), indexing="ij"), axis=-1).reshape(-1, 3)


def test_grid_is_centred_in_the_bounds_box(model, volume):
    b = model.bound
    lo, hi = b.origin_m, b.origin_m + b.resolution_m * (np.array(b.shape) - 1)
    first, last = volume.origin_m, volume.origin_m + volume.spacing_m * (np.array(volume.shape) - 1)
    np.testing.assert_allclose(first - lo, hi - last, atol=1e-12)
    assert np.all(first >= lo - 1e-12) and np.all(hi - last < volume.spacing_m)


def test_p95_is_the_95th_percentile_over_calibration_orientations(model, volume):
    """Checked voxel by voxel against the bound itself, at every orientation the summary uses."""
    quats = orientation_set(model.bound, "p95")
    assert 10 <= len(quats) <= 64
    centres = _centres(volume)
    pick = np.flatnonzero(volume.inside.ravel())[::997]
    per = np.stack([model.bound.predict(centres[pick], np.broadcast_to(q, (len(pick), 4)))[0] for q in quats])
    np.testing.assert_allclose(volume.bound_m.ravel()[pick], np.quantile(per, 0.95, axis=0), rtol=1e-9)


def test_outside_the_calibrated_data_is_nan(model, volume):
    inside = model.inside(_centres(volume)).reshape(volume.shape)
    np.testing.assert_array_equal(volume.inside, inside)
    assert 0 < inside.sum() < inside.size
    assert np.all(np.isnan(volume.bound_m[~inside])) and np.all(np.isfinite(volume.bound_m[inside]))


def test_one_orientation_is_the_bound_there(model):
    q = np.array([0.5, 0.5, -0.5, 0.5])
    for name, quat in (("identity", [1.0, 0, 0, 0]), ("0.5,0.5,-0.5,0.5", q), ("1,1,-1,1", q)):
        v = safe_volume(model, 0.05, name)
        c = _centres(v)[v.inside.ravel()]
        want = model.bound.predict(c, np.broadcast_to(quat, (len(c), 4)))[0]
        np.testing.assert_allclose(v.bound_m[v.inside], want, rtol=1e-12)


class _Entangled:
    """A bound whose orientation factor depends on position: the summary cannot be one factor."""

    def __init__(self, bound):
        self._b = bound
        self.origin_m, self.resolution_m, self.shape = bound.origin_m, bound.resolution_m, bound.shape
        self.calibration = bound.calibration

    def predict(self, p, q):
        pos, ori = self._b.predict(p, q)
        return pos * (1.0 + np.abs(np.asarray(q)[:, 1]) * (1.0 + np.asarray(p)[:, 0] ** 2)), ori


def test_a_bound_not_separable_is_summarised_voxel_by_voxel(model):
    class Wrapped:
        method, bound, inside = model.method, _Entangled(model.bound), model.inside
        NO_BOUND = model.NO_BOUND

    for summary, quantile in (("p95", 0.95), ("median", 0.5)):
        v = safe_volume(Wrapped(), 0.08, summary)
        c = _centres(v)
        pick = np.flatnonzero(v.inside.ravel())[::37]
        per = np.stack([Wrapped.bound.predict(c[pick], np.broadcast_to(q, (len(pick), 4)))[0]
                        for q in orientation_set(model.bound, summary)])
        np.testing.assert_allclose(v.bound_m.ravel()[pick], np.quantile(per, quantile, axis=0), rtol=1e-12)


def test_regions_count_litres_fraction_and_box(volume):
    regions = volume.regions()
    assert [r.threshold_m for r in regions] == list(THRESHOLDS_M)
    calibrated = int(volume.inside.sum())
    sizes = []
    for r in regions:
        mask = volume.inside & (volume.bound_m < r.threshold_m)
        assert r.voxels == int(mask.sum())
        assert r.litres == pytest.approx(r.voxels * 0.04 ** 3 * 1000)
        assert r.fraction == pytest.approx(r.voxels / calibrated)
        sizes.append(r.voxels)
        if r.voxels:
            ijk = np.argwhere(mask)
            np.testing.assert_allclose(r.bbox_min_m, volume.origin_m + 0.04 * ijk.min(axis=0))
            np.testing.assert_allclose(r.bbox_max_m, volume.origin_m + 0.04 * ijk.max(axis=0))
        else:
            assert r.bbox_min_m is None and "box" not in r.line()
    assert sizes == sorted(sizes) and sizes[-1] > 0  # nested regions; the synthetic table has a 5 mm one


def test_labels_follow_the_thresholds(volume):
    lab = volume.labels()
    assert lab.dtype == np.uint8
    assert np.all(lab[~volume.inside] == 0)
    b = volume.bound_m
    np.testing.assert_array_equal(lab[volume.inside],
                                  1 + np.searchsorted(np.array(THRESHOLDS_M), b[volume.inside], side="right"))


def test_bound_at_reads_the_voxel_holding_a_position(volume):
    i, j, k = np.argwhere(volume.inside)[len(np.argwhere(volume.inside)) // 2]
    centre = volume.origin_m + volume.spacing_m * np.array([i, j, k])
    off = centre + 0.49 * volume.spacing_m * np.array([1, -1, 1])
    got = volume.bound_at(np.array([centre, off, [50.0, 0, 0], [np.nan, 0, 0]]))
    assert got[0] == got[1] == volume.bound_m[i, j, k]
    assert np.isnan(got[2]) and np.isnan(got[3])


def test_region_check_counts_readings_and_their_errors(model, volume):
    held_out = make_samples(400, seed=7, radius_m=0.45)
    check = check_region(volume, model, held_out, 0.005)
    corrected, _ = model.correct(held_out.tracker_position_m, held_out.tracker_quat_wxyz)
    err = np.linalg.norm(corrected - held_out.truth_position_m, axis=1)
    inside = volume.bound_at(held_out.tracker_position_m) < 0.005
    assert check.readings == 400 and check.in_region == inside.sum() > 0
    assert check.under_threshold == int((err[inside] < 0.005).sum())
    assert check.fraction == pytest.approx(check.under_threshold / check.in_region)
    assert check.quiet_in_region <= check.in_region


def test_write_volume_file_nrrd_holds_the_bound_in_mm(model, tmp_path):
    save_model(model, tmp_path / "m.npz")
    written = write_volume_file(tmp_path / "m.npz", tmp_path / "v.nrrd", 40.0, labels_output=tmp_path / "l.nrrd")
    v = written.volume
    fields, keys, _, raw = parse_nrrd(tmp_path / "v.nrrd")
    assert fields["sizes"] == " ".join(map(str, v.shape)) and fields["type"] == "float"
    np.testing.assert_allclose(vectors(fields["space origin"])[0], 1000 * v.origin_m)
    np.testing.assert_allclose(vectors(fields["space directions"]), 40.0 * np.eye(3))
    data = np.frombuffer(raw, "<f4").reshape(v.shape, order="F")
    np.testing.assert_allclose(data[v.inside], 1000 * v.bound_m[v.inside], rtol=1e-6)
    assert np.all(data[~v.inside] == OUTSIDE_MM) and float(keys["arreg_outside_value"]) == OUTSIDE_MM
    _, _, _, raw_labels = parse_nrrd(tmp_path / "l.nrrd")
    np.testing.assert_array_equal(np.frombuffer(raw_labels, np.uint8).reshape(v.shape, order="F"), v.labels())


def test_model_without_bound_or_bad_options_write_nothing(model, tmp_path):
    model_nb = build_model("lut", make_samples(300, seed=3, radius_m=0.4), bound=False)
    save_model(model_nb, tmp_path / "nb.npz")
    with pytest.raises(InputError, match="no error bound; rebuild it with 'arreg lut build'"):
        write_volume_file(tmp_path / "nb.npz", tmp_path / "v.nrrd")
    save_model(model, tmp_path / "m.npz")
    for kwargs, match in (({"spacing_mm": 0.0}, "--spacing-mm"), ({"spacing_mm": 0.5}, "use a larger spacing"),
                          ({"orientation": "sideways"}, "--orientation"), ({"orientation": "1,0,0"}, "--orientation"),
                          ({"labels_output": tmp_path / "v.nrrd"}, "different files")):
        with pytest.raises(InputError, match=match):
            write_volume_file(tmp_path / "m.npz", tmp_path / "v.nrrd", **kwargs)
    (tmp_path / "dir.nrrd").mkdir()
    with pytest.raises(InputError, match="is a directory"):
        write_volume_file(tmp_path / "m.npz", tmp_path / "v.nrrd", 40.0, labels_output=tmp_path / "dir.nrrd")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dir.nrrd", "m.npz", "nb.npz"]


@pytest.mark.parametrize("plane", ["axial", "coronal", "sagittal"])
def test_slice_png_has_a_colorbar(volume, tmp_path, plane):
    fig = slice_figure(volume, plane)
    try:
        assert len(fig.axes) == 2  # the slice and its colorbar
        assert fig.axes[1].get_ylabel() == "95 % position bound (mm)"
    finally:
        import matplotlib.pyplot as plt
        plt.close(fig)
    index = render_slice(volume, tmp_path / f"{plane}.png", plane)
    assert 0 <= index < volume.shape[{"sagittal": 0, "coronal": 1, "axial": 2}[plane]]
    assert (tmp_path / f"{plane}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(ValueError, match="outside the volume"):
        render_slice(volume, tmp_path / "never.png", plane, index=10_000)
    assert not (tmp_path / "never.png").exists()
