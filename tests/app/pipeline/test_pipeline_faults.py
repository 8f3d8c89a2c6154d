"""Pipeline faults, made from a short simulated run and replayed through
``arreg run --video --tracker-log --calib`` (and the simulated source through ``arreg run --config``).

Each campaign round cuts frames from the video (with their frame_times rows), blanks frames
(no landmarks), cuts a tracker gap, moves the receiver off the table for a few frames,
duplicates tracker records and may cut the end of the video or of frame_times; the run must
flag exactly the injected faults per frame, count them in registration.json, exclude frames
without a pose from the statistics, and never crash.
"""
import csv
import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from arreg.app.cli import main
from arreg.app.pipeline.config import PipelineConfig
from arreg.app.pipeline.export import write_tracker_log
from arreg.app.pipeline.recording import VideoWriter
from arreg.app.pipeline.rig import Rig
from arreg.app.pipeline.run import run_pipeline
from arreg.calib import rotations as rot
from arreg.calib.correction import load_model
from arreg.tracking.fob.log import read_log

N = 30
VARIANTS = ["raw", "lut", "lut+vision"]
OFF_TABLE_M = np.array([2.0, 0.0, 0.0])
LOG_KEYS = ("format", "frame", "units", "clock")  # the log writer puts these itself


def _rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _read_video(path) -> list[np.ndarray]:
    cap, out = cv2.VideoCapture(str(path)), []
    while True:
        ok, bgr = cap.read()
        if not ok:
            return out
        out.append(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB))


def _write_video(path, frames, fps):
    w = VideoWriter(path, frames[0].shape[1::-1], fps, "ffv1")
    for f in frames:
        w.write(f)
    w.close()


@pytest.fixture(scope="module")
def base(sim_run, tmp_path_factory, ctx):
    """A clean 30-frame recording (no faults) and what the base run saw."""
    out = tmp_path_factory.mktemp("faults_base")
    model = str(sim_run[1] / "source" / "calib" / "lut.npz")
    config = PipelineConfig.simulated("unc-lab", models={"lut": model}, n_frames=N, variants=["raw"],
                                      record=False, save_source=True)
    result = run_pipeline(config, out, show_progress=False, ctx=ctx)
    src = out / "source"
    log = read_log(src / "tracker_log.csv")
    times = np.loadtxt(src / "frame_times.csv", delimiter=",", skiprows=1)[:, 1]
    assert all(r["flags"] == "" for r in _rows(out / "registration_frames.csv"))  # the oracle's premise
    assert np.max(np.diff(log.readings.t_host_s)) < 0.012  # ~100 Hz records: the windows below bracket whole frames
    return {"src": src, "frames": _read_video(src / "video.mkv"), "times": times, "log": log, "result": result,
            "fps": result["config"]["fps"]}


def _inject(base, rng, out: Path) -> dict:
    """A faulty copy of the base recording in ``out`` and the faults it holds (by original frame index)."""
    times, log = base["times"], base["log"]
    # tracker windows on disjoint frame runs: a gap needs >= 3 frames (> 0.1 s), off-table 1-3 frames
    a = int(rng.integers(2, 10))
    gap = list(range(a, a + int(rng.integers(3, 5))))
    c = int(rng.integers(gap[-1] + 3, 20))
    off = list(range(c, c + int(rng.integers(1, 4))))
    dropped = sorted(set(rng.choice(np.arange(1, N - 1), size=int(rng.integers(1, 4)), replace=False).tolist()))
    blank = set(rng.choice(np.arange(0, N), size=int(rng.integers(1, 3)), replace=False).tolist())
    t, p, q = log.readings.t_host_s.copy(), log.readings.position_m.copy(), log.readings.quat_wxyz.copy()
    in_off = (t >= times[off[0]] - 0.02) & (t <= times[off[-1]] + 0.02)
    p[in_off] += OFF_TABLE_M
    keep = ~((t >= times[gap[0]] - 0.02) & (t <= times[gap[-1]] + 0.02))
    t, p, q = t[keep], p[keep], q[keep]
    dup = np.sort(rng.choice(len(t), size=int(rng.integers(1, 6)), replace=False))
    order = np.sort(np.concatenate([np.arange(len(t)), dup]))
    meta = {k: v for k, v in log.meta.items() if k not in LOG_KEYS}
    write_tracker_log(out / "tracker_log.csv", t[order], p[order], q[order], meta)
    kept = [i for i in range(N) if i not in dropped]
    mode = ["none", "video_short", "times_short"][int(rng.integers(0, 3))]
    cut = int(rng.integers(1, 4)) if mode != "none" else 0
    video_idx = kept[:-cut] if mode == "video_short" else kept
    timed_idx = kept[:-cut] if mode == "times_short" else kept
    gray = np.full_like(base["frames"][0], 128)
    _write_video(out / "video.mkv", [gray if i in blank else base["frames"][i] for i in video_idx], base["fps"])
    with open(out / "frame_times.csv", "w") as f:
        f.write("frame,t_host_s\n" + "".join(f"{k},{float(times[i])!r}\n" for k, i in enumerate(timed_idx)))
    processed = [i for i in video_idx if i in timed_idx]
    return {"gap": set(gap), "off": set(off), "dropped": dropped, "blank": blank, "duplicates": len(dup),
            "processed": processed, "mode": mode, "cut": cut, "video_frames": len(video_idx),
            "timestamps": len(timed_idx)}


def _expected(f: dict) -> dict[int, tuple[list[str], dict[str, str]]]:
    """Per processed frame (original index): flags and each variant's status."""
    out, prev = {}, None
    for i in f["processed"]:
        flags = []
        if prev is not None and i > prev + 1:
            flags.append("frame_gap")
        if i in f["gap"]:
            flags.append("dropout")
        if i in f["off"]:
            flags.append("outside_table")
        if i in f["blank"]:
            flags.append("no_landmarks")
        base = "dropout" if i in f["gap"] else "outside_table" if i in f["off"] else "ok"
        status = {"raw": "dropout" if i in f["gap"] else "ok", "lut": base,
                  "lut+vision": "no_landmarks" if base == "ok" and i in f["blank"] else base}
        out[i], prev = (flags, status), i
    return out


def _run(src: Path, calib: Path, out: Path, capsys) -> tuple[int, dict, str]:
    code = main(["run", "--video", str(src / "video.mkv"), "--tracker-log", str(src / "tracker_log.csv"),
                 "--calib", str(calib), "--variants", ",".join(VARIANTS), "--no-record", "--quiet", "--json",
                 "--out", str(out)])
    captured = capsys.readouterr()
    return code, (json.loads(captured.out) if code == 0 else {}), captured.err


def _check_round(f: dict, result: dict, rows: list[dict]) -> dict:
    """Asserts the run marked exactly the injected faults; returns the per-kind frame counts."""
    expected = _expected(f)
    by_frame: dict[int, dict[str, dict]] = {}
    for r in rows:
        by_frame.setdefault(int(r["frame"]), {})[r["variant"]] = r
    assert len(by_frame) == len(f["processed"])
    for k, i in enumerate(f["processed"]):  # the replay numbers the frames of the cut video 0, 1, ...
        flags, status = expected[i]
        for name, r in by_frame[k].items():
            assert r["flags"] == ";".join(flags), (i, name, r["flags"], f)
            assert r["status"] == status[name], (i, name, r["status"], f)
            if r["status"] != "ok" or r["n_features_measured"] == "0":
                assert r["px_median"] == "nan"  # nothing measured, nothing reported
    faults = result["faults"]
    counts = {kind: sum(kind in fl for fl, _ in expected.values())
              for kind in ("frame_gap", "dropout", "outside_table", "no_landmarks")}
    assert faults["frames_in"] == len(f["processed"])
    assert {k: faults["frames_flagged"][k] for k in counts} == counts and faults["frames_flagged"]["no_tracker_data"] == 0
    assert faults["frames_clean"] == sum(not fl for fl, _ in expected.values())
    assert faults["frames_dropped"] == sum(1 for i in f["dropped"] if i < max(f["processed"]))
    assert faults["tracker"]["duplicate_timestamps"] == f["duplicates"] and faults["tracker"]["gaps"] == 1
    v = faults["video"]
    assert (v["frames"], v["timestamps"], v["complete"]) == (f["video_frames"], f["timestamps"], True)
    assert v["frames_without_time"] == max(0, f["video_frames"] - f["timestamps"])
    assert v["times_without_frame"] == max(0, f["timestamps"] - f["video_frames"])
    for name in VARIANTS:  # statistics only from frames with a pose and features
        mine = [by_frame[k][name] for k in by_frame]
        measured = [r for r in mine if r["status"] == "ok" and int(r["n_features_measured"]) > 0]
        vr = result["variants"][name]
        assert vr["frames_measured"] == len(measured)
        assert vr["pixels"]["count"] == sum(int(r["n_features_measured"]) for r in measured)
        assert sum(vr["frames"].values()) == len(mine)
    return counts


@pytest.mark.reliability
def test_faulty_recordings_are_marked_frame_by_frame(base, campaign, tmp_path, capsys):
    rounds = campaign.size(test=2, full=40)
    rng = np.random.default_rng(8)
    totals = {"frames_in": 0, "frame_gap": 0, "dropout": 0, "outside_table": 0, "no_landmarks": 0,
              "frames_without_time": 0, "times_without_frame": 0, "duplicate_records": 0}
    crashes = []
    for k in range(rounds):
        src = tmp_path / f"r{k}"
        src.mkdir()
        f = _inject(base, rng, src)
        code, result, err = _run(src, base["src"] / "calib", tmp_path / f"out{k}", capsys)
        if code != 0:
            crashes.append(err.strip())
            continue
        counts = _check_round(f, result, _rows(tmp_path / f"out{k}" / "registration_frames.csv"))
        totals["frames_in"] += result["faults"]["frames_in"]
        for kind, n in counts.items():
            totals[kind] += n
        totals["frames_without_time"] += result["faults"]["video"]["frames_without_time"]
        totals["times_without_frame"] += result["faults"]["video"]["times_without_frame"]
        totals["duplicate_records"] += result["faults"]["tracker"]["duplicate_timestamps"]
    campaign.record("pipeline_faults_recording", rounds=rounds, crashes=len(crashes), **totals)
    assert not crashes
    assert min(totals[k] for k in ("frame_gap", "dropout", "outside_table", "no_landmarks")) > 0


def _log_lines(path: Path) -> list[str]:
    return path.read_text().splitlines()


@pytest.mark.parametrize("fault, where", [("tracker_backwards", "tracker_log.csv"),
                                          ("frame_time_backwards", "frame_times.csv"),
                                          ("frame_time_repeated", "frame_times.csv")])
def test_out_of_order_times_are_rejected_naming_file_and_line(base, tmp_path, capsys, fault, where):
    src = tmp_path / "src"
    src.mkdir()
    for name in ("video.mkv", "tracker_log.csv", "frame_times.csv"):
        (src / name).write_bytes((base["src"] / name).read_bytes())
    path = src / where
    lines = _log_lines(path)
    first = next(k for k, line in enumerate(lines) if line[:1].isdigit() and not line.startswith("frame"))
    k = first + 5
    if fault == "frame_time_repeated":
        lines[k + 1] = f"{k + 1 - first},{lines[k].split(',')[1]}"
    else:
        lines[k], lines[k + 1] = lines[k + 1], lines[k]
        if where == "frame_times.csv":  # keep the frame numbers in order, swap only the times
            a, b = lines[k].split(","), lines[k + 1].split(",")
            lines[k], lines[k + 1] = f"{b[0]},{a[1]}", f"{a[0]},{b[1]}"
    path.write_text("\n".join(lines) + "\n")
    code, _, err = _run(src, base["src"] / "calib", tmp_path / "out", capsys)
    assert code == 2 and err.count("\n") == 1 and err.startswith("arreg: error:")
    assert where in err and f"line {k + 2}" in err, err  # the second row of the swapped pair, 1-based
    assert not (tmp_path / "out" / "registration.json").exists()


def _sim_trajectory(path: Path, t0: float, leave_s: float):
    """The rig's head pose, then moving 0.6 m sideways and turning 75 deg away from leave_s on."""
    traj = Rig.default().receiver_trajectory(1.0, rate_hz=10)
    p0, q0 = traj.position_m[0], traj.quat_wxyz[0]
    t = t0 - 1.0 + np.arange(0.0, 4.0, 0.01)
    s = np.clip((t - t0 - leave_s) / 0.15, 0, 1)
    pos = p0 + np.outer(s, [0.6, 0.0, 0.0])
    q = rot.canonical(rot.quat_multiply(rot.quat_from_rotvec(np.outer(np.radians(75) * s, [0, 0, 1])),
                                        np.tile(q0, (len(t), 1))))
    with open(path, "w") as f:
        f.write("t,x,y,z,qw,qx,qy,qz\n")
        f.writelines(f"{a},{b[0]},{b[1]},{b[2]},{c[0]},{c[1]},{c[2]},{c[3]}\n" for a, b, c in zip(t, pos, q))


@pytest.mark.reliability
def test_simulated_source_faults_are_marked(base, sim_run, campaign, tmp_path, capsys, ctx):
    from arreg.app.pipeline.sources.simulated import SimSource

    model_path = str(sim_run[1] / "source" / "calib" / "lut.npz")
    n, drop, dropout, leave_s = 21, [2, 3], (0.15, 0.15), 0.45
    probe = SimSource(PipelineConfig.simulated("unc-lab", n_frames=n), ctx)
    t0 = probe.t0_s
    probe.close()
    _sim_trajectory(tmp_path / "traj.csv", t0, leave_s)
    (tmp_path / "faults.toml").write_text(
        f'variants = {json.dumps(VARIANTS)}\nn_frames = {n}\ndrop_frames = {drop}\n'
        f'dropouts = [[{dropout[0]}, {dropout[1]}]]\ntrajectory = "{tmp_path / "traj.csv"}"\nrecord = false\n'
        f'[models]\nlut = "{model_path}"\n')
    code = main(["run", "--sim", "--config", str(tmp_path / "faults.toml"), "--quiet", "--json",
                 "--out", str(tmp_path / "out")])
    result = json.loads(capsys.readouterr().out)
    assert code == 0
    rows = _rows(tmp_path / "out" / "registration_frames.csv")
    lut = {int(r["frame"]): r for r in rows if r["variant"] == "lut"}
    hybrid = {int(r["frame"]): r for r in rows if r["variant"] == "lut+vision"}
    assert sorted(lut) == [i for i in range(n) if i not in drop]
    # the oracle: the same simulated tracker records, read at the delivered frames' times
    source = SimSource(PipelineConfig.simulated("unc-lab", n_frames=n, dropouts=[dropout],
                                                trajectory=str(tmp_path / "traj.csv")), ctx)
    try:
        assert source.t0_s == t0
        frame_t = np.array([float(lut[i]["t_s"]) for i in sorted(lut)])
        pos, _, status = source.tracker_records().poses_at(frame_t)
    finally:
        source.close()
    inside = load_model(model_path).inside(np.where(np.isfinite(pos), pos, 0.0))
    for k, i in enumerate(sorted(lut)):
        flags = lut[i]["flags"].split(";") if lut[i]["flags"] else []
        assert ("frame_gap" in flags) == (i == drop[-1] + 1), i
        assert ("dropout" in flags) == (status[k] == "dropout"), i
        assert ("outside_table" in flags) == (status[k] == "ok" and not inside[k]), i
        if hybrid[i]["status"] in ("ok", "no_landmarks"):  # the hybrid looked for landmarks
            assert ("no_landmarks" in flags) == (hybrid[i]["n_landmarks_used"] == "0"), i
        assert lut[i]["status"] == ("dropout" if status[k] == "dropout" else
                                    "outside_table" if not inside[k] else "ok")
    f = result["faults"]
    flagged = f["frames_flagged"]
    assert flagged["frame_gap"] == 1 and f["frames_dropped"] == len(drop) and f["video"] is None
    assert min(flagged["dropout"], flagged["outside_table"], flagged["no_landmarks"]) >= 2, flagged
    campaign.record("pipeline_faults_sim", crashes=0, frames_in=f["frames_in"], frames_dropped=f["frames_dropped"],
                    **{k: v for k, v in flagged.items()})
