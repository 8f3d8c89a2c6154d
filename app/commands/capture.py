"""``arreg capture``: record a live camera and a tracker together (video, frame times, tracker log).

The work is :func:`arreg.app.capture.session.capture_session`; this module checks the options,
calls it with a progress display and prints its summary.
"""
from __future__ import annotations

import json
import signal


def _size(text: str) -> tuple[int, int]:
    from arreg.calib.errors import InputError

    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise InputError(None, "--size", f"expected WIDTHxHEIGHT, e.g. 640x480, got {text!r}") from None
    if w < 1 or h < 1:
        raise InputError(None, "--size", f"must be positive, got {text!r}")
    return w, h


def run_capture(args) -> int:
    from arreg.calib.errors import InputError

    size = _size(args.size)
    if args.fps <= 0:
        raise InputError(None, "--fps", f"must be positive, got {args.fps:g}")
    from arreg.app.capture.session import capture_session, check_output_folder
    from arreg.app.progress import progress

    check_output_folder(args.output)  # before any device is opened

    def stop(signum, frame):
        raise KeyboardInterrupt
    signal.signal(signal.SIGTERM, stop)
    with progress(disable=args.no_progress) as bar:
        task = bar.add_task("capture", total=args.frames, status="")
        summary = capture_session(args.camera, args.port, args.output, args.frames, size, args.fps, args.timeout,
                                  on_frame=lambda i: bar.advance(task))
    print(json.dumps(summary.to_json()) if args.json else summary.line())
    return 0


def configure(p) -> None:
    p.description = ("Record a live camera (OpenCV index) and a tracker (FOB port, sim://, igtl://HOST:PORT/DEVICE) "
                     "on one host clock into a new folder: video.mkv (FFV1, lossless), frame_times.csv and "
                     "tracker_log.csv, the layout 'arreg run --video' and 'arreg calibrate camera|head-camera "
                     "--video' read. Until --frames, the camera stopping, Ctrl-C or SIGTERM; nothing is written "
                     "until the end, and a failed capture leaves nothing behind.")
    p.add_argument("--camera", type=int, required=True, metavar="INDEX", help="camera index (cv2.VideoCapture)")
    p.add_argument("--port", required=True, help="tracker: serial port, sim://LAB?..., or igtl://HOST:PORT/DEVICE")
    p.add_argument("-o", "--output", required=True, metavar="DIR", help="new (or empty) folder to write")
    p.add_argument("--frames", type=int, default=None, help="frames to record (default: until Ctrl-C)")
    p.add_argument("--size", default="640x480", help="frame size WIDTHxHEIGHT (default 640x480)")
    p.add_argument("--fps", type=float, default=30.0, help="frame rate the video declares, Hz (default 30; "
                                                           "frame_times.csv holds the true times)")
    p.add_argument("--timeout", type=float, default=None, metavar="SECONDS",
                   help="igtl://: wait this long for the server and the device's first message (default 5)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON on stdout")
    p.add_argument("--no-progress", dest="no_progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run_capture)
