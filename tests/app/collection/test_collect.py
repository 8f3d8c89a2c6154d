from collections import namedtuple
from pathlib import Path

import numpy as np

from arreg.app.cli import main
from arreg.app.collection.journal import Journal
from arreg.calib.readings_csv import comment_fields, read_readings
from arreg.calib.samples import summarize_samples



def _collect(journal, *extra, samples=24, seed=11):
    return main(["collect", "--lab", "unc-lab", "--samples", str(samples), "--journal", str(journal), "--seed",
                 str(seed), "--no-progress", *extra])


def _export(journal, out):
    assert main(["collect", "export", str(journal), "-o", str(out)]) == 0
    return Path(out).read_text()


def test_collect_export_is_paired_and_close_to_truth(tmp_path, capsys):
    assert _collect(tmp_path / "a.sqlite", "--json") == 0
    assert '"committed": 24' in capsys.readouterr().out
    text = _export(tmp_path / "a.sqlite", tmp_path / "a.csv")
    readings = read_readings(tmp_path / "a.csv")
    s = summarize_samples(readings)
    assert len(s) >= 23  # a sample the simulated person cannot reach is skipped, never faked
    assert (s.n_tracker == 11).all() and (s.n_truth == 3).all()
    err = np.linalg.norm(s.tracker_position_m - s.truth_position_m, axis=1)
    assert 0.0005 < np.median(err) < 0.1  # distorted, but the loop is closed: same receiver, same frame
    with Journal.open(tmp_path / "a.sqlite", writable=False) as j:
        meta = j.meta()
    assert meta["lab"] == "unc-lab" and meta["seed"] == 11 and meta["fob"]["config"]["ert"] is True
    assert meta["calibrations"]["auxiliary_transforms"]["receiver2tip"]["position_m"]
    assert "exported from an arreg collection journal" in text
    # the correction tools read the receiver from here, to warn when a table meets another receiver
    assert comment_fields(readings.comments)["receiver_serial"] == "UNC-RX-0417" == meta["receiver_serial"]


def test_resume_equals_uninterrupted_run(tmp_path):
    assert _collect(tmp_path / "full.sqlite") == 0
    assert _collect(tmp_path / "part.sqlite", samples=10) == 0
    assert _collect(tmp_path / "part.sqlite", "--resume", samples=24) == 0
    assert _export(tmp_path / "full.sqlite", tmp_path / "f.csv") == _export(tmp_path / "part.sqlite", tmp_path / "p.csv")
    with Journal.open(tmp_path / "part.sqlite", writable=False) as j:
        assert j.meta()["resumed"] == 1


def test_resume_keeps_the_sessions_auxiliary_transforms(tmp_path, capsys):
    from arreg.calib.importers.auxiliary_json import save_auxiliary
    from arreg.calib.auxiliary import AuxiliaryTransforms
    from arreg.calib.transforms import Pose
    aux = AuxiliaryTransforms(Pose([0, 0, 0.3], [1, 0, 0, 0], "receiver", "tip"),
                              Pose([0.2, -0.1, 1.0], [0, 1, 0, 0], "base", "transmitter"))
    save_auxiliary(tmp_path / "aux.json", aux)
    assert _collect(tmp_path / "full.sqlite", "--aux", str(tmp_path / "aux.json"), samples=6) == 0
    assert _collect(tmp_path / "part.sqlite", "--aux", str(tmp_path / "aux.json"), samples=3) == 0
    assert _collect(tmp_path / "part.sqlite", "--resume", samples=6) == 0  # no --aux: the session's own
    assert _export(tmp_path / "full.sqlite", tmp_path / "f.csv") == _export(tmp_path / "part.sqlite", tmp_path / "p.csv")
    assert _collect(tmp_path / "other.sqlite", samples=3) == 0
    assert _collect(tmp_path / "other.sqlite", "--resume", "--aux", str(tmp_path / "aux.json"), samples=6) == 2
    assert "other auxiliary transforms" in capsys.readouterr().err


def test_resume_refuses_a_different_session(tmp_path, capsys):
    assert _collect(tmp_path / "a.sqlite", samples=3) == 0
    assert _collect(tmp_path / "a.sqlite", "--resume", seed=12) == 2
    assert "--resume with seed=12 but the session has 11" in capsys.readouterr().err
    assert _collect(tmp_path / "a.sqlite", samples=3) == 2
    assert "already exists: pass --resume" in capsys.readouterr().err


def test_full_disk_fails_before_any_sample(tmp_path, monkeypatch, capsys):
    import shutil
    usage = namedtuple("usage", "total used free")
    monkeypatch.setattr(shutil, "disk_usage", lambda p: usage(1 << 30, (1 << 30) - (3 << 20), 3 << 20))
    assert _collect(tmp_path / "a.sqlite", samples=5000) == 2
    assert "not enough free disk space" in capsys.readouterr().err
    assert not any(tmp_path.iterdir())


def test_orientations_hold_one_position_through_the_grid_and_resume(tmp_path, capsys):
    from arreg.calib import rotations as rot
    from arreg.tracking.resources import lab_path
    from arreg.tracking.sim.lab import Lab
    from arreg.tracking.sim.survey import orientation_sweep

    grid = ["--orientations", "--position", "0.2,-0.1,0.95", "--az-step", "90", "--el-step", "60", "--rolls=-30,30"]
    assert main(["collect", "--lab", "unc-lab", "--journal", str(tmp_path / "o.sqlite"), "--no-progress", "--json",
                 *grid]) == 0
    assert '"committed": 24' in capsys.readouterr().out  # 4 azimuths x 3 elevations x 2 rolls
    s = summarize_samples(read_readings(_export_path(tmp_path / "o.sqlite", tmp_path / "o.csv")))
    assert len(s) == 24
    np.testing.assert_allclose(s.truth_position_m, np.tile([0.2, -0.1, 0.95], (24, 1)), atol=1e-3)  # arm noise only
    az, el, roll = np.degrees(rot.euler_zyx_from_quat(s.truth_quat_wxyz)).T
    np.testing.assert_allclose(np.sort(np.unique(np.round(el))), [-60, 0, 60], atol=1)
    assert len(np.unique(np.round(az) % 360)) == 4 and len(np.unique(np.round(roll))) == 2
    # the tracker's orientation error follows the lab's (noise-free) error function at that position
    lab = Lab.from_toml(lab_path("unc-lab"))
    measured = rot.angle_between_deg(s.tracker_quat_wxyz, s.truth_quat_wxyz)
    expected = np.array([orientation_sweep(lab, [0.2, -0.1, 0.95], [a], [e], r)[0, 0]
                         for a, e, r in zip(np.round(az), np.round(el), np.round(roll))])
    assert np.median(np.abs(measured - expected)) < 0.1 and np.ptp(expected) > 1.0
    with Journal.open(tmp_path / "o.sqlite", writable=False) as j:
        assert j.meta()["orientations"]["position_m"] == [0.2, -0.1, 0.95]
    # a session of the grid's first 10, resumed to all of it, equals the uninterrupted one
    part = tmp_path / "p.sqlite"
    assert main(["collect", "--lab", "unc-lab", "--journal", str(part), "--no-progress", "--samples", "10", *grid]) == 0
    assert main(["collect", "--journal", str(part), "--no-progress", "--resume", "--samples", "24"]) == 0
    assert _export_path(part, tmp_path / "p.csv").read_bytes() == (tmp_path / "o.csv").read_bytes()
    assert main(["collect", "--lab", "unc-lab", "--journal", str(tmp_path / "x.sqlite"), "--samples", "25",
                 "--no-progress", *grid]) == 2
    assert "orientation grid has 24 samples" in capsys.readouterr().err


def _export_path(journal, out):
    assert main(["collect", "export", str(journal), "-o", str(out)]) == 0
    return Path(out)


def test_every_reading_has_its_own_receive_time_a_measurement_period_apart(tmp_path):
    assert _collect(tmp_path / "t.sqlite", samples=4) == 0
    with Journal.open(tmp_path / "t.sqlite", writable=False) as j:
        meta, records = j.meta(), j.samples()
    period = 1.0 / meta["fob"]["info"]["units"][1]["measurement_rate_hz"]  # the bird behind the ERC
    for r in records:
        np.testing.assert_allclose(np.diff(r.tracker[:, 0]), period, rtol=0.05)  # simulated clock: no jitter
        np.testing.assert_allclose(np.diff(r.truth[:, 0]), period, rtol=0.05)
        assert r.truth[0, 0] >= r.tracker[-1, 0]
    assert all(b.tracker[0, 0] > a.truth[-1, 0] - 1e-12 for a, b in zip(records, records[1:]))
