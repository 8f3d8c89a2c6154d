from arreg.app.simulated_lab.error_survey import survey_lab


def test_survey_json_and_tables():
    without = survey_lab("outdoors", poses=30, seed=2)
    assert "session" not in without.to_json()
    assert list(without.to_json()) == ["lab", "receiver_serial", "seed", "region", "ours", "paper", "by_distance",
                                       "orientation_sweep"]
    lines = without.lines()
    assert lines[0] == f"lab outdoors  receiver {without.receiver_serial}  region {without.region}  30 poses  seed 2"
    header = next(i for i, line in enumerate(lines) if line.split()[:2] == ["range", "m"])
    sweep = next(i for i, line in enumerate(lines) if line.startswith("\norientation error (deg)"))
    assert sweep - header - 1 == len(without.by_distance)
    with_session = survey_lab("unc-lab", poses=20, seed=2, session_samples=40)
    assert with_session.to_json()["session"]["ours"]["samples"] == 40
    assert any(line.startswith("\ncollection session: 40 samples") for line in with_session.lines())
