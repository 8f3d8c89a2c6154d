"""``arreg collect`` (in process, and through a real pty to ``arreg emulate fob``), ``collect export|plan``."""
import signal
import subprocess
import sys
import time
from collections import namedtuple
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from arreg.app.cli import main
from arreg.app.collection.journal import Journal
from arreg.calib import rotations as rot
from arreg.calib.readings_csv import comment_fields, read_readings
from arreg.calib.samples import summarize_samples
from .parse_errors import parse_error

REPO = Path(__file__).resolve().parents[3]
SAMPLES, SEED = 20, 3  # the pty session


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


def test_orientation_region_keeps_only_the_grid_s_orientations_inside_it_and_resumes(tmp_path, capsys):
    from arreg.tracking.sim.orientation_region import OrientationRegion

    grid = ["--orientations", "--az-step", "45", "--el-step", "30", "--orientation-region", "level:50"]
    assert main(["collect", "--lab", "unc-lab", "--journal", str(tmp_path / "r.sqlite"), "--no-progress", *grid]) == 0
    s = summarize_samples(read_readings(_export_path(tmp_path / "r.sqlite", tmp_path / "r.csv")))
    # 8 azimuths x 5 elevations, roll 0: within 50 deg of level only azimuth 0 and +-45 at elevation 0,
    # elevation +-30 at azimuth 0 (azimuth 45 at elevation 30 is 53 deg away)
    assert len(s) == 5 and OrientationRegion.parse("level:50.1").contains(s.truth_quat_wxyz).all()
    with Journal.open(tmp_path / "r.sqlite", writable=False) as j:
        assert j.meta()["orientations"]["region"] == "level:50"
    capsys.readouterr()
    part = tmp_path / "p.sqlite"  # resumed, the journal's region still applies
    assert main(["collect", "--lab", "unc-lab", "--journal", str(part), "--no-progress", "--samples", "2", *grid]) == 0
    assert main(["collect", "--journal", str(part), "--no-progress", "--resume", "--samples", "5"]) == 0
    assert _export_path(part, tmp_path / "p.csv").read_bytes() == (tmp_path / "r.csv").read_bytes()
    assert main(["collect", "--journal", str(tmp_path / "x.sqlite"), "--orientation-region", "level:50"]) == 2
    assert "--orientation-region: filters the --orientations grid" in capsys.readouterr().err
    assert main(["collect", "--lab", "unc-lab", "--journal", str(tmp_path / "y.sqlite"), "--orientations",
                 "--orientation-region", "0,90,0:1", "--no-progress"]) == 2
    assert "no orientation of the grid lies in 0,90,0:1" in capsys.readouterr().err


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


# --- through a real pseudo-terminal: the emulator replays a plan, the host reads it on schedule ---

@pytest.fixture
def emulator(tmp_path):
    """A planned session and ``arreg emulate fob`` replaying it on a pty link; yields (link, plan.json)."""
    assert main(["collect", "plan", "--lab", "unc-lab", "--samples", str(SAMPLES), "--seed", str(SEED),
                 "-o", str(tmp_path / "plan")]) == 0
    link = tmp_path / "fob"
    proc = subprocess.Popen([sys.executable, "-m", "arreg.app.cli", "emulate", "fob", "--link", str(link), "--lab", "unc-lab",
                             "--trajectory", str(tmp_path / "plan" / "trajectory.csv"), "--seed", "1"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=REPO, text=True)
    try:
        assert "->" in proc.stdout.readline(), proc.stderr.read()  # the link is up
        yield link, tmp_path / "plan" / "plan.json"
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=10)
    assert not link.exists()


def _samples(csv):
    s = summarize_samples(read_readings(csv))
    return s, np.linalg.norm(s.tracker_position_m - s.truth_position_m, axis=1), \
        rot.angle_between_deg(s.tracker_quat_wxyz, s.truth_quat_wxyz)


@pytest.mark.slow
def test_collect_over_a_pty_matches_the_in_process_path(emulator, tmp_path, capsys):
    link, plan = emulator
    host = ["collect", "--port", str(link), "--journal", str(tmp_path / "pty.sqlite"), "--autoconfig-wait", "0.7",
            "--no-progress", "--json"]
    t0 = time.monotonic()
    assert main(host + ["--plan", str(plan), "--samples", "8"]) == 0
    assert '"committed": 8' in capsys.readouterr().out
    assert main(host + ["--resume", "--samples", str(SAMPLES)]) == 0  # the journal remembers the plan
    pty_s = time.monotonic() - t0
    out = capsys.readouterr().out
    assert f'"committed": {SAMPLES}' in out and f'"taken_this_run": {SAMPLES - 8}' in out
    assert main(["collect", "--lab", "unc-lab", "--samples", str(SAMPLES), "--seed", str(SEED), "--journal",
                 str(tmp_path / "sim.sqlite"), "--no-progress"]) == 0
    for name in ("pty", "sim"):
        assert main(["collect", "export", str(tmp_path / f"{name}.sqlite"), "-o", str(tmp_path / f"{name}.csv")]) == 0
    pty, pty_pos, pty_ori = _samples(tmp_path / "pty.csv")
    sim, sim_pos, sim_ori = _samples(tmp_path / "sim.csv")
    assert_allclose(pty.sample_id, sim.sample_id)
    # the truth is the same arm reading of the same pose; the FOB differs by its noise only
    assert_allclose(pty.truth_position_m, sim.truth_position_m, atol=1e-9)
    assert np.median(np.abs(pty_pos - sim_pos)) < 1e-3 and np.median(sim_pos) > 5e-3  # errors of several mm
    assert np.median(np.abs(pty_ori - sim_ori)) < 0.2 and np.median(sim_ori) > 0.5
    assert abs(pty_pos.mean() / sim_pos.mean() - 1) < 0.1
    # fresh measurements, not one repeated: the noise metric is of the same size as in process
    ratio = np.median(pty.tracker_noise_pos_m) / np.median(sim.tracker_noise_pos_m)
    assert 0.5 < ratio < 2.0, ratio
    with Journal.open(tmp_path / "pty.sqlite", writable=False) as j:
        meta, records = j.meta(), j.samples()
    rate = meta["fob"]["info"]["units"][1]["measurement_rate_hz"]
    steps = np.concatenate([np.diff(r.tracker[:, 0]) for r in records])
    assert steps.min() > 0.9 / rate  # each reading its own receive time, a measurement period apart
    assert meta["plan"]["samples"] == SAMPLES and meta["port"] == str(link)
    # without a plan: the FOB as it is, the truth replayed from the log, sample k from the log's rows of k
    assert main(["collect", "--port", str(link), "--truth-replay", str(plan.parent / "truth.csv"), "--samples", "4",
                 "--journal", str(tmp_path / "replay.sqlite"), "--autoconfig-wait", "0.7", "--no-progress"]) == 0
    log = read_readings(plan.parent / "truth.csv")
    with Journal.open(tmp_path / "replay.sqlite", writable=False) as j:
        replayed = j.readings().of_source("truth")
    assert_allclose(replayed.position_m, log.position_m[np.isin(log.sample, range(4))])
    print(f"pty collection: {SAMPLES} samples in {pty_s:.1f} s (two runs); noise ratio {ratio:.2f}; "
          f"median |position error difference| {1e3 * np.median(np.abs(pty_pos - sim_pos)):.2f} mm, "
          f"orientation {np.median(np.abs(pty_ori - sim_ori)):.3f} deg; mean position error "
          f"{1e3 * pty_pos.mean():.2f} vs {1e3 * sim_pos.mean():.2f} mm")


def test_plan_files_and_bad_plans(tmp_path, capsys):
    from arreg.app.collection.replay_plan import load_plan

    assert main(["collect", "plan", "--samples", "30", "--seed", "2", "--dwell", "0.3", "-o", str(tmp_path / "p"),
                 "--json"]) == 0
    assert '"cycle_s": 9.0' in capsys.readouterr().out
    plan, folder = load_plan(tmp_path / "p" / "plan.json")
    from arreg.tracking.fob.trajectory import read_trajectory
    traj = read_trajectory(folder / plan.trajectory)
    assert traj.t_s[0] == 0.0 and traj.t_s[-1] == pytest.approx(9.0)  # repeats every samples x dwell
    truth = read_readings(folder / plan.truth)
    ids, counts = np.unique(truth.sample, return_counts=True)
    assert set(ids) <= set(range(30)) and len(ids) >= 28 and (counts == 3).all()
    # sample k's held pose (the trajectory at k*dwell + settle) is where its arm readings put the
    # receiver, to the arm's noise (a moving sample — here about one in five — moves on meanwhile)
    held, _ = traj.at(ids * 0.3 + plan.settle_s)
    arm = np.array([truth.position_m[truth.sample == k].mean(axis=0) for k in ids])
    gap = np.linalg.norm(arm - held, axis=1)
    assert np.median(gap) < 1e-3 and (gap < 2e-3).mean() > 0.6
    assert main(["collect", "plan", "--samples", "5", "--dwell", "0.2", "-o", str(tmp_path / "q")]) == 2
    assert "--dwell/--settle: a sample needs" in capsys.readouterr().err
    (tmp_path / "bad.json").write_text('{"lab": "unc-lab"}')
    assert main(["collect", "--port", "/dev/null", "--plan", str(tmp_path / "bad.json"), "--journal",
                 str(tmp_path / "j.sqlite")]) == 2
    assert "bad.json: not a collection plan" in capsys.readouterr().err


@pytest.mark.parametrize("argv, message", [
    (["collect", "--journal", "j.sqlite", "--samples", "0"], "argument --samples: must be >= 1, got 0"),
    (["collect", "--journal", "j.sqlite", "--samples", "99999999999999999999"], "argument --samples: must be <= 1000000"),
    (["collect", "--journal", "j.sqlite", "--tracker-readings", "0"], "argument --tracker-readings: must be >= 1"),
    (["collect", "--journal", "j.sqlite", "--orientations", "--az-step", "0"], "argument --az-step: must be > 0"),
    (["collect", "--journal", "j.sqlite", "--autoconfig-wait", "inf"], "argument --autoconfig-wait: must be a finite"),
    (["collect", "plan", "--samples", "-3", "-o", "p"], "argument --samples: must be >= 1, got -3"),
    (["collect", "plan", "--samples", "3", "--dwell", "nan", "-o", "p"], "argument --dwell: must be a finite number"),
])
def test_numeric_options_are_bounded_at_parse_time(argv, message, capsys):
    """Issue 16 part 2: a count or number out of range is refused by argparse, naming the option,
    before any input is read (the inputs named here do not exist)."""
    assert message in parse_error(argv, capsys)
