import numpy as np
from numpy.testing import assert_allclose

from arreg.app.correction.apply_file import correct_csv
from arreg.app.correction.build_file import build_model_file
from arreg.calib.correction.table_options import TableOptions
from arreg.calib.readings_csv import read_readings


def test_tracker_rows_corrected_truth_rows_kept_and_a_foreign_receiver_warned(csvs, tmp_path):
    build_model_file(csvs / "train.csv", tmp_path / "m.npz", table=TableOptions(resolution=0.1))
    same = correct_csv(tmp_path / "m.npz", csvs / "test.csv", tmp_path / "same.csv")
    assert (same.tracker_rows, same.truth_rows, same.warnings) == (200, 200, ())
    src, out = read_readings(csvs / "test.csv"), read_readings(tmp_path / "same.csv")
    truth = src.source == "truth"
    assert_allclose(out.position_m[truth], src.position_m[truth])
    assert np.linalg.norm(out.position_m[~truth] - src.position_m[~truth], axis=1).mean() > 0.005
    assert out.comments[-1] == f"corrected_by: lut ({tmp_path / 'm.npz'})"
    other = correct_csv(tmp_path / "m.npz", csvs / "other.csv", tmp_path / "other.csv")
    assert other.warnings == (f"{csvs / 'other.csv'}: receiver_serial RX-2 but the model was built for RX-1",)
    assert other.to_json()["warnings"] == list(other.warnings)
