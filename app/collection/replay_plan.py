"""A simulated operator replayed onto a serial FOB emulator: the pty collection path.

In process, the simulated operator hands each sample's measurements straight to the
emulator. A FOB behind a real serial port (``arreg emulate fob --link P``, or a real flock)
cannot be told where the receiver is; it can only *be* there. So the operator's session is
written out ahead of time as a plan, and both devices replay it on one schedule:

* ``trajectory.csv`` — the TRUE receiver poses for ``arreg emulate fob --trajectory``:
  sample ``k`` is held during ``[k D, (k + 1) D)`` of the emulator's clock (``D`` the dwell),
  its readings' poses (a moving sample moves) from ``k D + settle`` on, one row per
  measurement period; the trajectory repeats every ``N D`` seconds;
* ``truth.csv`` — an interchange CSV whose truth rows are the simulated Faro arm's readings
  of those samples, closed into the transmitter frame (``--truth-replay``);
* ``plan.json`` — lab, seed, samples, dwell and settle times.

:class:`ScheduledOperator` is the operator on the host side: for sample ``k`` it waits
until the emulator holds sample ``k`` (the next ``k D + settle`` of the repeating
schedule, so a resumed session finds its samples again), then points the replayed truth at
sample ``k``'s rows. The host needs the emulator's clock origin: ``arreg emulate fob``
starts its clock when it creates the link, so the link's creation time stands for it
(:func:`link_clock_origin`), or pass it explicitly.
"""
from __future__ import annotations

import json
import math
import os
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from arreg.calib.atomic_write import atomic_write
from arreg.calib.errors import InputError
from arreg.calib.readings_csv import Readings, write_readings

TRANSITION_S = 0.02  # the receiver moves from one sample's pose to the next in this time
LATE_S = 0.02  # a sample reached this late is still read in its window, later waits a cycle
MARGIN_S = 0.05  # the arm's readings and the commit, after the last FOB reading, within the dwell


@dataclass(frozen=True)
class ReplayPlan:
    """What ``plan.json`` holds; file names are relative to its folder."""

    lab: str
    seed: int
    samples: int
    dwell_s: float
    settle_s: float
    tracker_readings: int
    truth_readings: int
    trajectory: str = "trajectory.csv"
    truth: str = "truth.csv"

    @property
    def cycle_s(self) -> float:
        return self.samples * self.dwell_s

    def window_start_s(self, k: int, now_s: float) -> float:
        """Device time of the next moment (>= ``now_s`` - :data:`LATE_S`) sample ``k`` is held and settled."""
        start = k * self.dwell_s + self.settle_s
        m = max(0, math.ceil((now_s - LATE_S - start) / self.cycle_s))
        return start + m * self.cycle_s


@dataclass(frozen=True)
class PlanSummary:
    """A plan as written by :func:`write_plan`, and the folder holding its files."""

    plan: ReplayPlan
    folder: Path

    def to_json(self) -> dict:
        return {"plan": str(self.folder / "plan.json"), "trajectory": str(self.folder / self.plan.trajectory),
                "truth": str(self.folder / self.plan.truth), "samples": self.plan.samples,
                "cycle_s": self.plan.cycle_s}


def load_plan(path: str | os.PathLike) -> tuple[ReplayPlan, Path]:
    """The plan and its folder; :class:`InputError` on a bad file."""
    path = Path(path)
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
        plan = ReplayPlan(**doc)
    except OSError as exc:
        raise InputError(path, None, f"cannot read plan: {exc.strerror}") from None
    except (ValueError, TypeError) as exc:
        raise InputError(path, None, f"not a collection plan ({exc})") from None
    return plan, path.parent


def write_plan(lab_name: str, samples: int, seed: int, out_dir: str | os.PathLike, dwell_s: float = 0.3,
               settle_s: float = 0.08, n_tracker: int = 11, n_truth: int = 3) -> PlanSummary:
    """Write trajectory.csv, truth.csv and plan.json for the simulated operator's session ``seed``.

    Unreachable samples (see :func:`arreg.app.collection.sim_placement.reachable_sessions`) have no
    truth rows; the host skips them as the in-process path does.
    """
    from dataclasses import replace

    from arreg.app.collection.sim_placement import CHUNK, reachable_sessions
    from arreg.tracking.resources import lab_path
    from arreg.tracking.sim.lab import Lab

    lab = Lab.from_toml(lab_path(lab_name))
    read_s = settle_s + (n_tracker - 1) / lab.measurement_rate_hz
    need_s = read_s + LATE_S + MARGIN_S + TRANSITION_S
    if not TRANSITION_S < settle_s or need_s >= dwell_s:
        raise InputError(None, "--dwell/--settle", f"a sample needs {need_s:.2f} s of dwell after a settle "
                                                   f"> {TRANSITION_S} s")
    cfg = dict(lab.config)
    cfg["operator"] = {**cfg["operator"], "tracker_readings": n_tracker, "truth_readings": n_truth}
    lab = replace(lab, config=cfg)
    rows, ids, pos, quat = [], [], [], []
    for lo in range(0, samples, CHUNK):
        for s in reachable_sessions(lab, min(CHUNK, samples - lo), seed, lo):
            tip_p, tip_e = lab.faro.read_from_normals(s.truth_position_m.reshape(-1, 3),
                                                      s.truth_quat_wxyz.reshape(-1, 4), s.truth_normals.reshape(-1, 6))
            p, q = lab.faro.tip2base_to_receiver2transmitter(tip_p, tip_e)
            ids.append(np.repeat(s.sample_id, n_truth))
            pos.append(p)
            quat.append(q)
            for i, k in enumerate(s.sample_id):
                w = k * dwell_s
                reads = w + settle_s + np.arange(n_tracker) / lab.measurement_rate_hz
                times = np.concatenate([[w + TRANSITION_S], reads, [w + dwell_s]])
                p_k, q_k = s.tracker_position_m[i], s.tracker_quat_wxyz[i]
                rows.append(np.column_stack([times, np.concatenate([p_k[:1], p_k, p_k[-1:]]),
                                             np.concatenate([q_k[:1], q_k, q_k[-1:]])]))
    if not rows:
        raise InputError(None, "--samples", "no sample of this session is reachable")
    traj = np.concatenate(rows)
    traj = np.vstack([np.concatenate([[0.0], traj[-1, 1:]]), traj])  # t = 0 continues the last sample: period N D
    traj[-1, 0] = samples * dwell_s
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    plan = ReplayPlan(lab_name, int(seed), int(samples), float(dwell_s), float(settle_s), n_tracker, n_truth)
    with atomic_write(out / plan.trajectory, "w") as handle:
        handle.write(f"# true receiver poses of session {seed} in {lab_name}: sample k held from k*{dwell_s} s\n")
        handle.write("t,x,y,z,qw,qx,qy,qz\n")
        for r in traj:
            handle.write(",".join(repr(float(v)) for v in r) + "\n")
    ids = np.concatenate(ids)
    write_readings(out / plan.truth, Readings(ids, np.full(len(ids), "truth", dtype="<U7"), np.concatenate(pos),
                                              np.concatenate(quat)),
                   [f"simulated Faro arm readings of session {seed}, closed into the transmitter frame",
                    f"lab: {lab_name}", f"seed: {seed}", f"receiver_serial: {lab.receiver_serial}"])
    with atomic_write(out / "plan.json", "w") as handle:
        handle.write(json.dumps(asdict(plan), indent=2) + "\n")
    return PlanSummary(plan, out)


def link_clock_origin(link: str | os.PathLike) -> float:
    """``time.monotonic()`` at which ``arreg emulate fob`` created ``link`` (its clock origin).

    The symlink's change time is wall-clock; shifted onto the monotonic clock it is good to
    a few milliseconds (the kernel's coarse file-time clock), far inside a dwell.
    """
    try:
        created = os.lstat(link).st_ctime
    except OSError as exc:
        raise InputError(link, None, f"cannot read the link's creation time: {exc.strerror}") from None
    return time.monotonic() - (time.time() - created)


class ReplayOperator:
    """With a replayed truth log, sample ``k`` reads the log's rows of sample ``k``.

    A sample the log lacks (nobody could reach it) is skipped; a resumed session finds its
    samples' rows again whatever was taken before.
    """

    def __init__(self, truth, sample_ids: np.ndarray):
        self.truth = truth
        ids = np.asarray(sample_ids)
        first = np.flatnonzero(np.r_[True, ids[1:] != ids[:-1]])
        self._row = {int(ids[i]): int(i) for i in first}

    def order(self, todo: list[int]) -> list[int]:
        return todo

    def prepare(self, k: int) -> bool:
        row = self._row.get(int(k))
        if row is None:
            return False
        self.truth.seek(row)
        return True


class ScheduledOperator(ReplayOperator):
    """Waits for the emulator to hold sample ``k``, then points the replayed truth at its rows."""

    def __init__(self, plan: ReplayPlan, truth, sample_ids: np.ndarray, clock_origin_s: float,
                 clock=time.monotonic, sleep=time.sleep):
        super().__init__(truth, sample_ids)
        self.plan, self.origin = plan, float(clock_origin_s)
        self._clock, self._sleep = clock, sleep

    def order(self, todo: list[int], lead_s: float = 0.05) -> list[int]:
        """``todo`` starting from the first sample the schedule reaches after ``lead_s`` from now,
        so a session (or a resumed one) does not wait up to a cycle for its first sample."""
        if not todo:
            return todo
        now = self._clock() - self.origin + lead_s
        first = min(range(len(todo)), key=lambda i: self.plan.window_start_s(todo[i], now))
        return todo[first:] + todo[:first]

    def prepare(self, k: int) -> bool:
        if int(k) not in self._row:
            return False  # nobody could reach this sample: it has no truth readings
        now = self._clock() - self.origin
        self._sleep(max(0.0, self.plan.window_start_s(k, now) - now))
        return super().prepare(k)
