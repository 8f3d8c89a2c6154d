"""A live camera through OpenCV: opened once with a one-line error when it is not there."""
from __future__ import annotations

import cv2

from arreg.calib.errors import InputError


def open_capture(index: int, size: tuple[int, int]):
    """``cv2.VideoCapture(index)`` asked for ``size`` (width, height); InputError (one line) when
    no camera opens there. OpenCV's own warnings about the failed open are silenced for the
    call: the error says it once. A camera may ignore the size asked for: callers check the
    frames they get."""
    level = cv2.utils.logging.getLogLevel()
    cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_SILENT)
    try:
        capture = cv2.VideoCapture(int(index))
        opened = capture.isOpened()
    finally:
        cv2.utils.logging.setLogLevel(level)
    if not opened:
        capture.release()
        raise InputError(f"camera {index}", None, "cannot open the camera (no such device, or it is busy)")
    capture.set(cv2.CAP_PROP_FRAME_WIDTH, size[0])
    capture.set(cv2.CAP_PROP_FRAME_HEIGHT, size[1])
    return capture
