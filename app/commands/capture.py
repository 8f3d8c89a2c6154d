"""``arreg capture``: record a live camera and a tracker together (video, frame times, tracker log).

The work is :func:`arreg.app.capture.session.capture_session`; this module checks the options,
calls it with a progress display and prints its summary.
"""
from __future__ import annotations

import json
import signal

from arreg.app.commands.arg_types import count, frame_size, real

# A day at 30 fps: more is a typo. The frames stream to disk; the tracker readings are held in memory.
MAX_FRAMES = 2_592_000
MAX_FPS_HZ = 1000.0
MAX_TIMEOUT_S = 3600.0


def run_capture(args) -> int:
    from arreg.app.commands.outputs import output_folder

    output_folder(args.output, empty=True)  # before any device is opened
    from arreg.app.capture.session import capture_session, check_output_folder
    from arreg.app.progress import progress

    check_output_folder(args.output)  # the capture's own rule: its parent folder exists

    def stop(signum, frame):
        raise KeyboardInterrupt
    signal.signal(signal.SIGTERM, stop)
    with progress(disable=args.quiet) as bar:
        task = bar.add_task("capture", total=args.frames, status="", unit="frames")
        summary = capture_session(args.camera, args.port, args.output, args.frames, args.size, args.fps, args.timeout,
                                  on_frame=lambda i: bar.advance(task))
    print(json.dumps(summary.to_json()) if args.json else summary.line())
    return 0


def configure(p) -> None:
    p.description = ("Record a live camera (OpenCV index) and a tracker (FOB port, sim://, igtl://HOST:PORT/DEVICE) "
                     "on one host clock into a new folder: video.mkv (FFV1, lossless), frame_times.csv and "
                     "tracker_log.csv, the layout 'arreg run --video' and 'arreg calibrate camera|head-camera "
                     "--video' read. Until --frames, the camera stopping, Ctrl-C or SIGTERM; nothing is written "
                     "until the end, and a failed capture leaves nothing behind.")
    p.add_argument("--camera", type=count(0, 255), required=True, metavar="INDEX",
                   help="camera index, 0-255 (cv2.VideoCapture)")
    p.add_argument("--port", required=True, help="tracker: serial port, sim://LAB?..., or igtl://HOST:PORT/DEVICE")
    p.add_argument("-o", "--output", required=True, metavar="DIR",
                   help="new (or empty) folder to write, in an existing folder")
    p.add_argument("--frames", type=count(1, MAX_FRAMES), default=None,
                   help=f"frames to record, 1-{MAX_FRAMES} (default: until Ctrl-C)")
    p.add_argument("--size", type=frame_size(), default=(640, 480), metavar="WxH",
                   help="frame size WIDTHxHEIGHT, px (default 640x480)")
    p.add_argument("--fps", type=real(0, MAX_FPS_HZ, open_minimum=True), default=30.0,
                   help="frame rate the video declares, Hz (default 30; frame_times.csv holds the true times)")
    p.add_argument("--timeout", type=real(0, MAX_TIMEOUT_S, open_minimum=True), default=None, metavar="SECONDS",
                   help="igtl://: wait this long for the server and the device's first message, s (default 5)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON on stdout")
    p.add_argument("--quiet", "--no-progress", dest="quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run_capture)
