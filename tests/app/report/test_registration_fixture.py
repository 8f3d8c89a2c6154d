"""The report's misregistration section names the board the run saw (when registration.json records it)."""
from arreg.app.report.registration_section import registration_section


def test_the_fixture_line(tmp_path):
    summary = {"variants": {"raw": {"pixels": {"mean": 1.0, "median": 1.0, "max": 2.0}, "mm": {}}},
               "fixture": {"file": "board-a4.toml", "path": "/x/board-a4.toml", "sha256": "ab" * 32},
               "config": {"holdout_tags": [12]}}
    html = registration_section(summary, None, [], tmp_path)
    assert "Fixture: board-a4.toml (sha256 abababababab" in html
    assert "held out of the correction and measured: 12." in html
    del summary["fixture"]
    assert "Fixture:" not in registration_section(summary, None, [], tmp_path)
