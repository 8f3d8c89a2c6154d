"""What every pipeline source gives the frame loop: the :class:`Source` protocol.

A source is a camera rigidly mounted on the tracker's receiver, looking at the fixture, with
the tracker's records on the same host clock. The simulated lab
(:mod:`~arreg.app.pipeline.sources.simulated`), a recording
(:mod:`~arreg.app.pipeline.sources.recorded`) and live devices
(:mod:`~arreg.app.pipeline.sources.live`) implement it; :mod:`arreg.app.pipeline.run` relies
on nothing else.
"""
from __future__ import annotations

from typing import Iterator, NamedTuple, Protocol

import numpy as np

from arreg.app.pipeline.tracker_stream import FrameReading, TrackerStream
from arreg.tracking.camera.frame_sources import Frame
from arreg.tracking.camera.model import CameraModel
from arreg.tracking.landmarks.layout import Fixture


class SourceFrame(NamedTuple):
    """A frame and, in simulation, the TRUE camera pose (4, 4) at its time (None otherwise)."""

    frame: Frame
    truth_cam2world: np.ndarray | None = None


class Source(Protocol):
    """What the pipeline reads.

    Attributes
    ----------
    camera : the intrinsics the pipeline uses (calibrated, or the simulator's own).
    fixture : the board the camera looks at.
    board2world : (4, 4) the fixture in the transmitter frame ("world").
    cam2receiver : (4, 4) the camera on the receiver (head-camera calibration).
    fps : the nominal frame rate, frames per second.
    t0_s : host time of frame 0 (None until a live camera delivers its first frame).
    """

    camera: CameraModel
    fixture: Fixture
    board2world: np.ndarray
    cam2receiver: np.ndarray
    fps: float
    t0_s: float | None

    def frames(self) -> Iterator[SourceFrame]:
        """The frames in time order."""
        ...

    def reading_at(self, t_s: float) -> FrameReading:
        """The raw tracker reading at host time ``t_s`` (interpolated; a live source first
        reads the tracker until it has a record past ``t_s``, or gives up after its gap limit)."""
        ...

    def tracker_records(self) -> TrackerStream | None:
        """Every tracker record the source holds (a live one: those read so far); None with
        fewer than two."""
        ...

    def faults(self) -> dict | None:
        """Faults of the source itself (a recording: video frames vs frame times), or None."""
        ...

    def close(self) -> None:
        ...
