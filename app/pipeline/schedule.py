"""The order frames go through :class:`~arreg.app.pipeline.frame.FrameProcessor`: one after
another, or with the next frame's sensing overlapped on a worker thread.

Overlap (``PipelineConfig.overlap``): the tags and grid features of frame k+1 are found on one
worker thread while the main thread, which alone makes GL calls (moderngl contexts are not
thread-safe), corrects, renders, composites and measures frame k. Per-frame rows, statistics
and fault flags are bit-identical to the sequential order; only the timing differs, and frame k
is finished only after frame k+1 has arrived (with a camera: up to a frame period later).
"""
from __future__ import annotations

import time
from concurrent.futures import ThreadPoolExecutor
from typing import Iterable, Iterator

from arreg.app.pipeline.frame import FrameProcessor, FrameResult
from arreg.app.pipeline.sources.base import SourceFrame


def timed(frames: Iterable[SourceFrame], source_s: list) -> Iterator[SourceFrame]:
    """``frames`` with the time each took to arrive appended to ``source_s`` (s)."""
    it = iter(frames)
    while True:
        t0 = time.perf_counter()
        item = next(it, None)
        if item is None:
            return
        source_s.append(time.perf_counter() - t0)
        yield item


def sequential(processor: FrameProcessor, frames: Iterable[SourceFrame],
               source_s: list) -> Iterator[tuple[SourceFrame, FrameResult]]:
    """(frame, result) in source order, every stage on this thread."""
    for item in timed(frames, source_s):
        yield item, processor.process(item)


def overlapped(processor: FrameProcessor, frames: Iterable[SourceFrame],
               source_s: list) -> Iterator[tuple[SourceFrame, FrameResult]]:
    """(frame, result) in source order, with frame k+1's :meth:`~FrameProcessor.sense` on one
    worker thread while this thread (the GL context's) finishes frame k. The AprilTag C detector
    (ctypes) and OpenCV release the GIL, so the two run on both cores.

    Frame k+1 is taken from the source only after frame k's sensing is done, so the worker never
    works while the source renders (the source's time is reported apart and excluded from
    ``total``). The worker does run during the caller's recording of frame k, which ``total``
    also excludes: with recording on, ``fps`` credits detection hidden behind the encoding."""
    it = timed(frames, source_s)
    with ThreadPoolExecutor(max_workers=1, thread_name_prefix="arreg-sense") as pool:
        pending = None  # (frame, arrival time, tracker reading, reading time, future sensing)
        while True:
            if pending is not None:
                t0 = time.perf_counter()
                sensed = pending[4].result()  # re-raises the worker's exception here
                wait_s = time.perf_counter() - t0
            item = next(it, None)
            arrived = None
            if item is not None:
                t_in = time.perf_counter()
                reading = processor.tracker_reading(item.frame.t_s)
                read_s = time.perf_counter() - t_in
                arrived = (item, t_in, reading, read_s, pool.submit(processor.sense, item, reading))
            if pending is not None:
                done, t_in, reading, read_s, _ = pending
                result = processor.finish(done, reading, sensed, t_in, read_s, wait_s)
                result.latency_source_s = source_s[-1] if arrived is not None else 0.0
                yield done, result
            if arrived is None:
                return
            pending = arrived
