"""Issue 4 §2: ``arreg collect`` through a real pseudo-terminal to ``arreg emulate fob``.

The emulator replays the simulated operator's session (``arreg collect plan``); the host
reads each sample on the plan's schedule with the replayed arm log as truth. The export must
match the in-process path with the same seed: the same true poses and arm readings, the
FOB's readings differing only by their own noise draws.
"""
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from arreg.app.cli import main
from arreg.app.collection.journal import Journal
from arreg.calib import rotations as rot
from arreg.calib.readings_csv import read_readings
from arreg.calib.samples import summarize_samples

REPO = Path(__file__).parents[3]
SAMPLES, SEED = 20, 3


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


class _FakeClock:
    def __init__(self, t_s: float):
        self.t_s = t_s

    def __call__(self) -> float:
        return self.t_s

    def sleep(self, seconds: float) -> None:
        assert seconds >= 0
        self.t_s += seconds


class _Truth:
    def __init__(self):
        self.rows = []

    def seek(self, index: int) -> None:
        self.rows.append(index)


def test_scheduled_operator_reads_each_sample_in_its_window_and_skips_unreachable_ones():
    from arreg.app.collection.replay_plan import LATE_S, ReplayPlan, ScheduledOperator

    plan = ReplayPlan("unc-lab", 0, samples=4, dwell_s=0.5, settle_s=0.1, tracker_readings=11, truth_readings=3)
    clock, truth = _FakeClock(100.0 + 1.25), _Truth()  # device time 1.25 s: sample 2 is being held
    op = ScheduledOperator(plan, truth, np.repeat([0, 1, 3], 3), clock_origin_s=100.0, clock=clock, sleep=clock.sleep)
    assert op.order([0, 1, 2, 3]) == [3, 0, 1, 2]  # sample 2's read window (1.1 s) has passed: 3 is next
    assert op.prepare(3) and clock.t_s - 100.0 == pytest.approx(1.6) and truth.rows == [6]
    assert op.prepare(0) and clock.t_s - 100.0 == pytest.approx(2.1)  # the next cycle's sample 0
    assert not op.prepare(2)  # no truth rows: nobody could reach it
    clock.t_s = 100.0 + 2.6 + LATE_S / 2  # slightly late for sample 1 (2.6 s): still read now
    assert op.prepare(1) and clock.t_s - 100.0 == pytest.approx(2.6 + LATE_S / 2) and truth.rows == [6, 0, 3]
    clock.t_s = 100.0 + 2.6 + 2 * LATE_S  # too late: wait a cycle
    assert op.prepare(1) and clock.t_s - 100.0 == pytest.approx(4.6)


def test_replay_operator_reads_each_samples_own_log_rows():
    from arreg.app.collection.replay_plan import ReplayOperator

    truth = _Truth()
    op = ReplayOperator(truth, np.array([0, 0, 0, 2, 2, 2, 3, 3, 3]))  # sample 1 unreachable: not in the log
    assert op.prepare(2) and op.prepare(0) and not op.prepare(1) and op.prepare(3) and not op.prepare(4)
    assert truth.rows == [3, 0, 6]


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
