"""registration_frames.csv: the pipeline's writer and the report's reader share one schema."""
import numpy as np
import pytest

from arreg.app.pipeline.frames_csv import COLUMNS, NUMERIC, OPTIONAL, REQUIRED, read_frames, write_frames
from arreg.calib.errors import InputError


def _row(frame: int, variant: str, status: str = "ok", flags: str = "", px: float = 1.25) -> dict:
    numbers = {c: float(frame) + 0.5 for c in NUMERIC}
    return {**numbers, "frame": frame, "t_s": frame / 30, "variant": variant, "status": status,
            "n_landmarks_used": 8, "n_features_measured": 40, "px_median": px, "flags": flags}


def test_what_is_written_is_read_back(tmp_path):
    rows = [_row(0, "raw"), _row(0, "lut+vision", flags="no_landmarks"),
            _row(1, "raw", status="dropout", flags="dropout;frame_gap", px=np.nan), _row(1, "lut+vision", px=0.123456)]
    write_frames(tmp_path / "f.csv", rows)
    tables = read_frames(tmp_path / "f.csv")
    assert list(tables) == ["raw", "lut+vision"]  # display order kept
    raw, hybrid = tables["raw"], tables["lut+vision"]
    assert list(raw.status) == ["ok", "dropout"] and list(raw.flags) == ["", "dropout;frame_gap"]
    assert list(hybrid.flags) == ["no_landmarks", ""]
    assert np.isnan(raw["px_median"][1]) and hybrid["px_median"][1] == 0.1235  # 4 decimals
    np.testing.assert_array_equal(raw["frame"], [0, 1])
    for c in NUMERIC:
        assert c in raw.columns
    assert (tmp_path / "f.csv").read_text().splitlines()[0] == ",".join(COLUMNS)


def test_flags_are_optional_other_columns_are_not(tmp_path):
    path = tmp_path / "f.csv"
    path.write_text(",".join(REQUIRED) + "\n" + ",".join(["0", "0.0", "raw", "ok"] + ["1"] * (len(REQUIRED) - 4)) + "\n")
    assert read_frames(path)["raw"].flags is None and OPTIONAL == ("flags",)
    path.write_text(",".join(REQUIRED[:-1]) + "\n")
    with pytest.raises(InputError, match="line 1: missing column"):
        read_frames(path)


def test_distortion_columns_are_written_when_given_nan_when_not_and_optional_when_read(tmp_path):
    from arreg.app.pipeline.frames_csv import OPTIONAL_NUMERIC

    rows = [{**_row(0, "lut"), "distortion_disagreement_mm": 7.25, "distortion_threshold_mm": 6.0,
             "distortion_true_error_mm": 8.5}, _row(1, "lut")]
    write_frames(tmp_path / "f.csv", rows)
    lut = read_frames(tmp_path / "f.csv")["lut"]
    assert lut["distortion_disagreement_mm"][0] == 7.25 and lut["distortion_true_error_mm"][0] == 8.5
    assert all(np.isnan(lut[c][1]) for c in OPTIONAL_NUMERIC)
    path = tmp_path / "old.csv"  # a file from before the columns: read, without them
    path.write_text(",".join(REQUIRED) + "\n" + ",".join(["0", "0.0", "raw", "ok"] + ["1"] * (len(REQUIRED) - 4)) + "\n")
    assert not set(OPTIONAL_NUMERIC) & set(read_frames(path)["raw"].columns)
