import pytest

from arreg.app.simulated_lab.session_csv import collect_session_csv
from arreg.calib.readings_csv import comment_fields, read_readings


def test_session_file_says_where_it_came_from(tmp_path):
    session = collect_session_csv(tmp_path / "s.csv", 12, seed=4, first_sample=10, orientations="hmd")
    readings = read_readings(tmp_path / "s.csv")
    fields = comment_fields(readings.comments)
    assert fields["lab"] == session.lab == "unc-lab" and fields["seed"] == "4"
    assert fields["samples"] == "10..21" and fields["orientations"] == "hmd"
    assert fields["receiver_serial"] == session.receiver_serial
    assert session.rows == len(readings) == 12 * 14 and set(readings.sample.tolist()) == set(range(10, 22))
    assert session.rejected_samples == 12 - session.quiet_samples
    assert session.to_json()["rejected_samples"] == session.rejected_samples


def test_an_unknown_profile_is_refused():
    with pytest.raises(ValueError, match="unknown orientation profile 'seated'"):
        collect_session_csv("never.csv", 1, orientations="seated")
