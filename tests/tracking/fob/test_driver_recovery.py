"""Driver recovery against the emulator's faults: the reading loop rides through every one.

Faults: 1 % byte loss, bursts of garbage, a 3 s stall (in-process transport: the same
driver code, simulated time), and all of them plus a port that disappears and returns
over a real pseudo-terminal. For every fault the reading loop must go on, report what
happened (:attr:`FobDriver.events`), keep host timestamps monotonic and emit no reading
that was not sent: every reading's pose must be within quantisation of the emulator's
truth for one of the records it sent (same bird, a measurement on the grid up to 0.25 s
before the reading).

The one exception is measured, not hidden: garbage inserted inside a record can end in a
phasing byte exactly where it frames the record's genuine head plus a garbage tail of 1-2
bytes. The protocol has no checksum; the driver's content checks (address, quaternion
norm) reject almost all of these, but a garbage address byte equal to the other bird's,
or a quaternion high byte that keeps the norm within 1 %, passes (the full-scale count is
in the README's reliability table). Garbage readings are therefore bounded
(:func:`garbage_bound`); all other faults must give none.
"""
from __future__ import annotations

import logging
import threading
import time

import numpy as np
import pytest

from arreg.calib import rotations as rot
from arreg.tracking.fob import scaling
from arreg.tracking.fob.driver import FobDriver, FobError
from arreg.tracking.fob.faults import Faults
from arreg.tracking.fob.pty_link import PtyServer
from arreg.tracking.fob.transport import InProcessSerial
from arreg.tracking.readings import TrackerReadings

from .conftest import fast_config, head_emulator

STEP_M = scaling.step(144.0) * scaling.INCH_M  # ERT position quantum
POS_TOL_M = STEP_M / 2 + 1e-9
ANGLE_TOL_DEG = 0.05  # 14-bit quaternion components: ~0.02 deg
BIRDS = 2
GARBAGE_WRONG_PER_BURST = 1 / 300  # bound on readings damaged by garbage (5x the full-scale rate in the README)


def garbage_bound(bursts: int) -> float:
    """Readings garbage may damage: 1 + bursts / 300 (a pty run is not deterministic)."""
    return 1 + GARBAGE_WRONG_PER_BURST * bursts


def unsent_mask(readings, emu, addresses, device_minus_host_s=0.0, window_s=0.25) -> np.ndarray:
    """(R,) bool: readings whose pose matches no record the emulator sent (see the module docstring).

    Candidates: the measurements on the grid ``k / rate`` within ``window_s`` before the
    reading (its host time mapped to device time), for the reading's bird.
    """
    if not len(readings):
        return np.zeros(0, dtype=bool)
    rate = emu.measurement_rate_hz
    t_dev = readings.t_host_s + device_minus_host_s
    n_back = int(np.ceil(window_s * rate))
    ticks = np.floor(t_dev * rate)[:, None] + np.arange(-n_back, 2)  # (R, W)
    p, q = emu.source.true_poses_at((ticks / rate).ravel(), addresses)  # (R*W, birds, 3|4)
    k = np.repeat([addresses.index(b) for b in readings.bird.tolist()], ticks.shape[1])
    p = p[np.arange(len(k)), k].reshape(ticks.shape + (3,))
    q = q[np.arange(len(k)), k].reshape(ticks.shape + (4,))
    got_p = readings.position_m[:, None]
    got_q = readings.quat_wxyz[:, None]
    dp = np.abs(p - got_p).max(axis=-1)
    dq = rot.angle_between_deg(q, np.broadcast_to(got_q, q.shape))
    return ~np.any((dp <= POS_TOL_M) & (dq <= ANGLE_TOL_DEG), axis=1)


def collect(fob, clock, until_s, actions=()) -> TrackerReadings:
    """Stream until ``clock() >= until_s``; ``actions`` are (t, callable) run once when due."""
    pending = sorted(actions, key=lambda a: a[0])
    out = []
    for batch in fob.readings():
        out.append(batch)
        now = clock()
        while pending and pending[0][0] <= now:
            pending.pop(0)[1]()
        if now >= until_s:
            break
    return TrackerReadings.concat(out)


def rate_in(readings, lo, hi, offset=0.0) -> float:
    t = readings.t_host_s + offset
    return float(np.count_nonzero((t >= lo) & (t < hi)) / (hi - lo) / BIRDS)


def figures(fob, readings, emu, fault_lo, fault_hi, offset=0.0, settle_s=2.5) -> dict:
    """Figures of one fault in [fault_lo, fault_hi) (device seconds): reading rate before /
    during / after, the events noticed from its start to ``settle_s`` after its end, the
    longest reading gap and recovery time among them."""
    events = [e for e in fob.events if fault_lo <= e.t_s + offset < fault_hi + settle_s]
    gaps = [e.gap_s for e in events if e.gap_s is not None]
    return dict(rate_hz=round(emu.measurement_rate_hz, 2),
                readings_per_s_before=round(rate_in(readings, fault_lo - 1.0, fault_lo, offset), 1),
                readings_per_s_during=round(rate_in(readings, fault_lo, fault_hi, offset), 1),
                readings_per_s_after=round(rate_in(readings, fault_hi + 1.0, fault_hi + 2.0, offset), 1),
                events={k: sum(e.kind == k for e in events) for k in sorted({e.kind for e in events})},
                sync_losses=sum(e.attempts for e in events if e.kind == "resync"),
                max_gap_s=round(max(gaps, default=0.0), 3),
                recovery_s=round(max((e.recovery_s for e in events if e.kind != "resync"), default=0.0), 3),
                recovery_attempts_failed=sum(e.attempts for e in events if e.kind != "resync"))


def totals(fob, readings, emu, offset=0.0, garbage=None) -> dict:
    """Whole-run figures: counters, readings that were never sent, timestamp order.

    ``garbage`` (lo, hi) device seconds: readings that were not sent are counted apart
    there (``wrong_readings_in_garbage``, see the module docstring).
    """
    t = readings.t_host_s
    unsent = unsent_mask(readings, emu, fob.config.addresses, offset)
    in_garbage = np.zeros(len(readings), bool) if garbage is None else \
        (t + offset >= garbage[0]) & (t + offset < garbage[1] + 0.5)
    return dict(readings=len(readings), resyncs=fob.parser.resyncs, implausible=fob.implausible,
                distrusted=fob.distrusted, reinitialisations=fob.reinitialisations, reopenings=fob.reopenings,
                unsent_readings=int(np.count_nonzero(unsent & ~in_garbage)),
                wrong_readings_in_garbage=int(np.count_nonzero(unsent & in_garbage)),
                monotonic=bool(np.all(np.diff(t) >= 0)))


def in_process(seed=0):
    faults = Faults(seed=seed)
    emu = head_emulator(birds=BIRDS, ert=True, faults=faults)
    port = InProcessSerial(emu, timeout=0.1)
    fob = FobDriver(port, fast_config(birds=BIRDS, ert=True))
    fob.initialize()
    return faults, emu, port, fob


def assert_recovered(fig: dict, total: dict) -> None:
    assert total["unsent_readings"] == 0 and total["monotonic"], total
    assert fig["readings_per_s_after"] > 0.95 * fig["rate_hz"], fig  # the stream is back at full rate
    assert fig["events"], fig  # and the driver said what happened


@pytest.mark.reliability
@pytest.mark.slow
def test_byte_loss_garbage_and_stall_in_process(campaign):
    """Each fault for `duration` simulated seconds (the stall: 3 s), then 3 s clean."""
    duration = campaign.size(test=8.0, full=600.0)
    results = {}

    faults, emu, port, fob = in_process(seed=1)
    lo, hi = 2.0, 2.0 + duration
    readings = collect(fob, port.monotonic, hi + 3.0, [(lo, lambda: setattr(faults, "drop_prob", 0.01)),
                                                       (hi, lambda: setattr(faults, "drop_prob", 0.0))])
    fig = results["byte_loss_1pct"] = figures(fob, readings, emu, lo, hi)
    fig.update(total := totals(fob, readings, emu))
    assert_recovered(fig, total)
    assert total["reinitialisations"] == 0 and set(fig["events"]) == {"resync"}  # the parser copes alone
    assert fig["sync_losses"] == total["resyncs"] > 0
    assert fig["readings_per_s_during"] > 0.7 * fig["rate_hz"] and fig["max_gap_s"] < 0.1

    faults, emu, port, fob = in_process(seed=2)
    faults.garbage_len = (1, 32)
    readings = collect(fob, port.monotonic, hi + 3.0, [(lo, lambda: setattr(faults, "garbage_rate_hz", 5.0)),
                                                       (hi, lambda: setattr(faults, "garbage_rate_hz", 0.0))])
    fig = results["garbage_5_bursts_per_s"] = figures(fob, readings, emu, lo, hi)
    fig.update(total := totals(fob, readings, emu, garbage=(lo, hi)), garbage_bytes=faults.garbage_bytes,
               garbage_bursts=faults.garbage_bursts)
    assert_recovered(fig, total)
    assert total["wrong_readings_in_garbage"] <= garbage_bound(faults.garbage_bursts), total
    assert faults.garbage_bursts > duration * 5 * 0.7 and fig["events"].get("resync", 0) > 0
    assert fig["readings_per_s_during"] > 0.8 * fig["rate_hz"]

    faults, emu, port, fob = in_process(seed=3)
    faults.stall(lo, 3.0)
    readings = collect(fob, port.monotonic, lo + 3.0 + 3.0)
    fig = results["stall_3s"] = figures(fob, readings, emu, lo, lo + 3.0)
    fig.update(total := totals(fob, readings, emu))
    assert_recovered(fig, total)
    assert fig["events"].get("stall") == 1 and 3.0 <= fig["max_gap_s"] < 3.0 + fob.config.stall_s
    stall = next(e for e in fob.events if e.kind == "stall")
    assert stall.attempts >= 1  # the device was still silent at the first try: retried with backoff

    campaign.record("driver_recovery_in_process", fault_seconds=duration, **results)


def test_a_lost_in_process_port_is_a_clear_error():
    """No path to reopen (an open port object was given): the loop ends with a one-line error."""
    _, _, port, fob = in_process()
    stream = fob.readings()
    next(stream)
    port.close()
    with pytest.raises(FobError, match="port was lost .*nothing to reopen"):
        for _ in range(BIRDS):  # at most a batch decoded before the port is read again
            next(stream)


@pytest.fixture
def pty_flock(tmp_path):
    emu = head_emulator(birds=BIRDS, ert=True, baud=115200, faults=Faults(seed=5))
    path = tmp_path / "fob"
    with PtyServer(emu, path) as link:
        yield emu, path, link


@pytest.mark.reliability
@pytest.mark.slow
def test_every_fault_over_a_real_pty_including_a_port_that_vanishes(pty_flock, campaign, caplog):
    """1 % loss, garbage, a 3 s stall, then the port gone for 2 s: one driver, one reading loop."""
    emu, path, link = pty_flock
    faults = emu.faults
    phase = campaign.size(test=1.5, full=60.0)
    fob = FobDriver(str(path), fast_config(birds=BIRDS, ert=True))
    fob.initialize()
    offset = -link.t0  # host monotonic -> device time
    t = link.now() + 1.0
    gap = 2.5  # between faults: the "after" window (1..2 s after) must be clean
    plan = {"byte_loss_1pct": (t, t + phase)}
    t += phase + gap
    plan["garbage_5_bursts_per_s"] = (t, t + phase)
    t_stall = t + phase + gap
    plan["stall_3s"] = (t_stall, t_stall + 3.0)
    t_vanish = t_stall + 3.0 + 1.5 + gap  # the stall's recovery takes up to ~1.5 s more
    plan["port_vanishes_2s"] = (t_vanish, t_vanish + 2.0)
    faults.stall(t_stall, 3.0)
    link.vanish(t_vanish, 2.0)
    actions = [(plan["byte_loss_1pct"][0], lambda: setattr(faults, "drop_prob", 0.01)),
               (plan["byte_loss_1pct"][1], lambda: setattr(faults, "drop_prob", 0.0)),
               (plan["garbage_5_bursts_per_s"][0], lambda: setattr(faults, "garbage_rate_hz", 5.0)),
               (plan["garbage_5_bursts_per_s"][1], lambda: setattr(faults, "garbage_rate_hz", 0.0))]
    with caplog.at_level(logging.WARNING, logger="arreg.tracking.fob.driver"):
        readings = collect(fob, link.now, t_vanish + 2.0 + 1.5 + 2.0, actions)
    fob.close()
    total = totals(fob, readings, emu, offset, garbage=plan["garbage_5_bursts_per_s"])
    total["garbage_bursts"] = faults.garbage_bursts
    assert total["wrong_readings_in_garbage"] <= garbage_bound(faults.garbage_bursts), total
    results = {}
    for name, (lo, hi) in plan.items():
        # the stall and the vanishing port are over when readings resume (<= 1.5 s later)
        results[name] = fig = figures(fob, readings, emu, lo, hi + (1.5 if name in ("stall_3s", "port_vanishes_2s")
                                                                  else 0.0), offset, settle_s=1.0)
        assert_recovered(fig, total)
    assert results["stall_3s"]["events"].get("stall") == 1
    assert results["port_vanishes_2s"]["events"].get("port-lost") == 1 and fob.reopenings == 1
    lost = next(e for e in fob.events if e.kind == "port-lost")
    assert 2.0 <= lost.gap_s < 4.0 and "reopening the port" in caplog.text
    assert link.vanished_count == 1
    assert set(results["byte_loss_1pct"]["events"]) == set(results["garbage_5_bursts_per_s"]["events"]) == {"resync"}
    campaign.record("driver_recovery_pty", phase_seconds=phase, totals=total, **results)


def test_a_port_that_never_returns_is_a_clear_error(pty_flock):
    emu, path, link = pty_flock
    fob = FobDriver(str(path), fast_config(birds=BIRDS, ert=True, recover_timeout_s=1.0))
    fob.initialize()
    link.vanish(link.now() + 0.3, 60.0)
    t0 = time.monotonic()
    message = rf"port {path} did not recover within 1 s after port-lost .*no such serial port"
    with pytest.raises(FobError, match=message):
        for _ in fob.readings():
            pass
    assert time.monotonic() - t0 < 3.0
    assert [e.kind for e in fob.events][-1] == "port-lost" and fob.events[-1].attempts >= 3
