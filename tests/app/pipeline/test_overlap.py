"""Overlapped detection: same results as one frame after another, detection only
on the worker, GL only on the main thread, the next frame taken only after the sensing is done."""
import threading
import time
from types import SimpleNamespace

import pytest

from arreg.app.pipeline.config import PipelineConfig
from arreg.app.pipeline.frame import FrameProcessor, FrameResult, Sensed
from arreg.app.pipeline.overlay import Overlay
from arreg.app.pipeline.run import run_pipeline
from arreg.app.pipeline.schedule import overlapped
from arreg.app.pipeline.sources import SourceFrame
from arreg.tracking.landmarks.apriltags import TagDetector

N_FRAMES = 14
VARIANTS = ["raw", "lut", "lut+vision", "vision", "truth"]


def _config(**kw) -> PipelineConfig:
    # a tracker dropout and a frame the camera never delivers: the fault flags must match too
    kw = {"n_frames": N_FRAMES, "variants": VARIANTS, "dropouts": [(0.15, 0.12)], "drop_frames": [5], **kw}
    return PipelineConfig.simulated("unc-lab", record=False, **kw)


def _threads_of(monkeypatch, cls, name: str, seen: list) -> None:
    original = getattr(cls, name)

    def wrapper(self, *args, **kwargs):
        seen.append(threading.get_ident())
        return original(self, *args, **kwargs)
    monkeypatch.setattr(cls, name, wrapper)


@pytest.mark.slow
def test_overlap_is_bit_identical_and_keeps_gl_on_the_main_thread(tmp_path, monkeypatch, ctx):
    main = threading.get_ident()
    seq = run_pipeline(_config(overlap=False), tmp_path / "seq", show_progress=False, ctx=ctx)
    detect_threads, draw_threads, read_threads = [], [], []
    _threads_of(monkeypatch, TagDetector, "detect", detect_threads)
    _threads_of(monkeypatch, Overlay, "draw", draw_threads)
    _threads_of(monkeypatch, Overlay, "read", read_threads)
    ovl = run_pipeline(_config(overlap=True), tmp_path / "ovl", show_progress=False, ctx=ctx)

    a, b = ((tmp_path / d / "registration_frames.csv").read_bytes() for d in ("seq", "ovl"))
    assert a == b
    assert len(a.splitlines()) == 1 + (N_FRAMES - 1) * len(VARIANTS)
    for key in ("variants", "faults", "tag_roi", "tracker_latency", "n_frames"):
        assert ovl[key] == seq[key], key
    assert seq["faults"]["frames_flagged"].get("frame_gap") == 1
    assert seq["variants"]["lut+vision"]["frames"].get("dropout", 0) >= 1
    assert (seq["overlap"], ovl["overlap"]) == (False, True)

    assert detect_threads and main not in detect_threads  # the prepass ran before (latency given: none)
    assert draw_threads and set(draw_threads) == {main} and set(read_threads) == {main}
    for r in (seq, ovl):
        t = r["timing_ms"]
        assert t["detect_wait"] >= 0 and t["total"] >= t["correct"] + t["render"]
        assert r["latency_ms_without_source"] <= r["latency_ms"] + 1e-9
    assert seq["timing_ms"]["detect_wait"] == 0.0
    assert seq["latency_ms_without_source"] == seq["latency_ms"]


class _FakeProcessor:
    """Records the order of events; sensing takes 20 ms on whatever thread runs it."""

    def __init__(self, events: list, fail_at: int | None = None):
        self.events, self.fail_at = events, fail_at

    def tracker_reading(self, t_s):
        return None, None, "ok"

    def sense(self, item, reading):
        frame = item.frame
        self.events.append(("sense start", frame.index))
        time.sleep(0.02)
        if frame.index == self.fail_at:
            raise RuntimeError(f"detector failed on frame {frame.index}")
        self.events.append(("sense end", frame.index))
        return Sensed([], None, 0.02)

    def finish(self, item, reading, sensed, t_in, read_s, wait_s):
        assert wait_s is not None and wait_s >= 0
        self.events.append(("finish", item.frame.index))
        return FrameResult([], {}, {}, {}, 0.0)


def _frames(events: list, n: int):
    for i in range(n):
        events.append(("pull", i))
        yield SourceFrame(SimpleNamespace(index=i, t_s=i / 30, image=None))


def test_next_frame_is_taken_only_after_the_sensing_and_order_is_kept():
    events, source_s = [], []
    out = [f.frame.index for f, _ in overlapped(_FakeProcessor(events), _frames(events, 5), source_s)]
    assert out == [0, 1, 2, 3, 4] and len(source_s) == 5
    for k in range(1, 5):
        # frame k is pulled after frame k-1's sensing ended and before frame k-1 is finished
        assert events.index(("sense end", k - 1)) < events.index(("pull", k)) < events.index(("finish", k - 1))
    assert [e for e in events if e[0] == "finish"] == [("finish", k) for k in range(5)]


def test_a_worker_failure_reaches_the_caller_and_writes_nothing(tmp_path, monkeypatch, ctx):
    events = []
    with pytest.raises(RuntimeError, match="frame 2"):
        list(overlapped(_FakeProcessor(events, fail_at=2), _frames(events, 5), []))
    assert ("finish", 1) in events and ("finish", 2) not in events

    def failing(self, item, reading):
        raise RuntimeError(f"detector failed on frame {item.frame.index}")
    monkeypatch.setattr(FrameProcessor, "sense", failing)
    with pytest.raises(RuntimeError, match="frame 0"):
        run_pipeline(_config(overlap=True, n_frames=3), tmp_path / "x", show_progress=False, ctx=ctx)
    assert not (tmp_path / "x" / "registration_frames.csv").exists()
