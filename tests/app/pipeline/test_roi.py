"""Tag detection in the tracker-predicted crop finds what the whole frame finds, or falls back."""
import cv2
import numpy as np
import pytest

from arreg.app.pipeline.config import PipelineConfig
from arreg.app.pipeline.roi import RoiDetector
from arreg.app.pipeline.frame import make_detector
from arreg.app.pipeline.sources.simulated import SimSource
from arreg.calib.transforms import transform_from_pq
from arreg.tracking.camera.model import CameraModel


@pytest.fixture(scope="module")
def frames(ctx):
    config = PipelineConfig.simulated("unc-lab", n_frames=4)
    source = SimSource(config, ctx)
    try:
        out = []
        for frame, truth in source.frames():
            p, q, _ = source.tracker_records().poses_at(frame.t_s)
            out.append((cv2.cvtColor(frame.image, cv2.COLOR_RGB2GRAY), transform_from_pq(p[0], q[0]) @ source.cam2receiver))
        return source, make_detector(config, 640), out
    finally:
        source.close()


def _same(a, b, atol):
    assert [d.tag_id for d in a] == [d.tag_id for d in b]
    for x, y in zip(a, b):
        np.testing.assert_allclose(x.corners_px, y.corners_px, atol=atol)
        np.testing.assert_allclose(x.centre_px, y.centre_px, atol=atol)


def test_crop_finds_the_whole_frames_tags(frames):
    source, detector, shots = frames
    roi = RoiDetector(detector, source.camera, source.fixture, source.board2world)
    for gray, pred in shots:
        box = roi.roi(pred)
        assert box is not None and (box[2] - box[0]) * (box[3] - box[1]) < 0.85 * 640 * 480
        assert box[0] % 24 == 0 and box[1] % 24 == 0
        whole = detector.detect(gray, source.camera)
        assert len(whole) >= 4
        _same(roi.detect(gray, pred), whole, atol=1e-3)
    assert roi.crops == len(shots) and roi.fallbacks == 0


def test_bad_or_missing_prediction_falls_back_to_the_whole_frame(frames):
    source, detector, shots = frames
    roi = RoiDetector(detector, source.camera, source.fixture, source.board2world)
    gray, pred = shots[0]
    whole = detector.detect(gray, source.camera)
    off = pred.copy()
    off[:3, 3] += off[:3, :3] @ [0.06, 0.0, 0.0]  # 6 cm sideways: tags cut or outside the crop
    assert roi.roi(off) is not None
    _same(roi.detect(gray, off), whole, atol=0)
    _same(roi.detect(gray, None), whole, atol=0)
    away = pred.copy()
    away[:3, :3] = away[:3, :3] @ np.diag([-1.0, 1.0, -1.0])  # looking away: corners behind the camera
    assert roi.roi(away) is None
    assert roi.crops == 0 and roi.fallbacks == 2
    distorted = CameraModel(source.camera.K, np.array([-0.1, 0.01, 0, 0, 0]), 640, 480)
    assert RoiDetector(detector, distorted, source.fixture, source.board2world).roi(pred) is None
