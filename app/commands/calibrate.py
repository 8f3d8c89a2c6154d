"""``arreg calibrate camera|head-camera``: the camera's intrinsics and its pose on the head.

Both read frames of the tag fixture (a video, an image folder, or the simulated lab's
renders), print a human summary on stderr and write a JSON result atomically; ``--json``
puts the same JSON on stdout.
"""
from __future__ import annotations

import json
import sys

from arreg.app.commands.arg_types import count, positive, real
from arreg.app.commands.outputs import output_file
from arreg.calib.errors import InputError

# The distortion models of arreg.calib.intrinsics.DIST_MODELS, named here so that a wrong one is
# refused before OpenCV is imported (a test keeps the two lists equal).
DIST_MODEL_NAMES = ("k1k2", "k1k2p1p2", "k1k2p1p2k3", "rational")
# Rendered views and stations are held in memory and each costs a render and a detection: 500 is
# 25 times the default 20, past where more views change the fit.
MAX_VIEWS = 500
MAX_PASSES = 10  # the second pass (on undistorted images) is where the gain is; later ones repeat it
MIN_STATIONS = 3  # hand-eye needs two independent rotations between stations


def configure(top) -> None:
    top.description = "Camera calibration from frames of the tag fixture."
    sub = top.add_subparsers(dest="calibrate_command", metavar="WHAT", required=True)

    c = sub.add_parser("camera", help="intrinsics (K, distortion) with per-parameter uncertainty",
                       description="cv2.calibrateCamera on AprilTag corners from a video, an image folder or "
                                   "rendered frames of the simulated lab (--simulate, prints the truth beside).")
    src = c.add_mutually_exclusive_group(required=True)
    src.add_argument("--video", help="video file of the fixture")
    src.add_argument("--images", help="folder of images of the fixture")
    src.add_argument("--simulate", action="store_true", help="render views of the simulated lab's fixture")
    c.add_argument("--frames", type=count(1, MAX_VIEWS), default=20,
                   help=f"--simulate: number of views, frames 1..{MAX_VIEWS} (default %(default)s)")
    c.add_argument("--every", type=count(1), default=1,
                   help="use every Nth frame of a video/folder, frames (default %(default)s)")
    c.add_argument("--dist-model", default="k1k2p1p2k3", choices=DIST_MODEL_NAMES,
                   help="lens distortion coefficients fitted (default %(default)s)")
    c.add_argument("--passes", type=count(1, MAX_PASSES), default=2,
                   help=f"detect+calibrate passes, 1..{MAX_PASSES} times; later ones detect in undistorted images "
                        "(default %(default)s)")
    _common(c)
    c.set_defaults(func=run_camera)

    h = sub.add_parser("head-camera", help="cam2receiver: the camera's pose on the tracker receiver",
                       description="Hand-eye calibration of the head camera against the tracker (Bajura & "
                                   "Neumann): every cv2.calibrateHandEye method and calibrateRobotWorldHandEye, "
                                   "then refinement by the board's reprojection; station checks, the "
                                   "transmitter->receiver->camera->board consistency and leave-one-out error.")
    src = h.add_mutually_exclusive_group(required=True)
    src.add_argument("--simulate", action="store_true", help="stations from the simulated lab (rendered + tracker)")
    src.add_argument("--video", help="recorded video of the board (with --tracker-log)")
    h.add_argument("--tracker-log", help="tracker log from 'arreg fob record' for --video")
    h.add_argument("--camera", help="camera JSON from 'arreg calibrate camera' (default: the rig's truth when simulating)")
    h.add_argument("--lab", default="unc-lab", help="--simulate: lab name or TOML (default unc-lab)")
    h.add_argument("--rig", help="--simulate: head rig TOML (default assets/fixtures/head_rig.toml)")
    h.add_argument("--stations", type=count(MIN_STATIONS, MAX_VIEWS), default=20,
                   help=f"--simulate: number of stations, {MIN_STATIONS}..{MAX_VIEWS} (default %(default)s)")
    h.add_argument("--correction", metavar="TABLE",
                   help="correct tracker poses with this model (arreg lut build) before solving")
    h.add_argument("--refinement", default="joint", choices=("joint", "pose", "reprojection", "none"),
                   help="joint (default): bundle adjustment with per-station tracker corrections")
    h.add_argument("--pixel-sigma", type=positive, default=0.1, help="corner noise, px (default %(default)s)")
    h.add_argument("--tracker-rot-deg", type=positive, default=1.5,
                   help="tracker orientation noise, deg (default %(default)s)")
    h.add_argument("--tracker-pos-mm", type=positive, default=5.0,
                   help="tracker position noise, mm (default %(default)s)")
    h.add_argument("--video-start-s", type=real(), help="--video: host time of frame 0, s (default: first log time)")
    h.add_argument("--latency-s", type=real(), default=0.0,
                   help="--video: tracker-to-video delay, s (default %(default)s)")
    h.add_argument("--every", type=count(1), default=1, help="--video: use every Nth frame, frames (default %(default)s)")
    h.add_argument("--no-loo", action="store_true", help="skip the leave-one-out check")
    _common(h)
    h.set_defaults(func=run_head_camera)


def _common(p) -> None:
    p.add_argument("--fixture", help="fixture TOML (default assets/fixtures/board.toml)")
    p.add_argument("--seed", type=count(0), default=0, help="simulation seed (default 0)")
    p.add_argument("-o", "--output", required=True, help="JSON result to write")
    p.add_argument("--json", action="store_true", help="also print the JSON result on stdout")


# --- shared helpers ---------------------------------------------------------------------------

def _fixture(args):
    from arreg.tracking.landmarks.layout import DEFAULT_FIXTURE, load_fixture
    return load_fixture(args.fixture or DEFAULT_FIXTURE)


def _emit(args, result) -> None:
    result.save(args.output)
    if args.json:
        print(json.dumps(result.to_json(), indent=2))
    print(f"wrote {args.output}", file=sys.stderr)


def _err(line: str) -> None:
    print(line, file=sys.stderr)


# --- arreg calibrate camera -------------------------------------------------------------------

def run_camera(args) -> int:
    output_file(args.output)  # before any frame is read or rendered
    from arreg.app.calibration import intrinsics
    from arreg.app.progress import progress

    fixture = _fixture(args)
    if args.simulate:
        views = intrinsics.rendered_views(fixture, args.frames, args.seed)
    elif args.video:
        views = intrinsics.video_views(args.video, args.every)
    else:
        views = intrinsics.folder_views(args.images, args.every)
    with progress() as p:
        task = p.add_task("detect tags", total=views.count, status="", unit="frames")
        result = intrinsics.calibrate_camera(
            views, fixture, args.dist_model, args.passes, seed=args.seed, command=args.command_line,
            inputs={"video": args.video, "fixture": args.fixture},
            on_frame=lambda read, usable: p.update(task, advance=1, status=f"{usable} usable"))
    _print_camera(result)
    _emit(args, result)
    return 0


def _print_camera(result) -> None:
    fit, truth = result.fit, result.truth
    _err(f"intrinsics from {len(fit.per_view_rms_px)} of {result.frames_read} frames ({fit.n_points} corners, "
         f"{result.passes} passes): RMS {fit.rms_px:.3f} px"
         + (f"; {len(fit.views_rejected)} outlier views dropped" if fit.views_rejected else ""))
    for name, (row, col) in (("fx", (0, 0)), ("fy", (1, 1)), ("cx", (0, 2)), ("cy", (1, 2))):
        value = fit.K[row, col]
        line = f"  {name} {value:9.3f} +- {fit.std[name]:.3f} px"
        if truth is not None:
            t = truth.K[row, col]
            line += f"   truth {t:9.3f}  error {value - t:+.3f} px ({100 * (value / t - 1):+.3f} %)"
        _err(line)
    _err("  dist " + " ".join(f"{d:+.5f}" for d in fit.dist))
    if truth is not None:
        _err("  truth " + " ".join(f"{d:+.5f}" for d in truth.dist))


# --- arreg calibrate head-camera --------------------------------------------------------------

def run_head_camera(args) -> int:
    if not args.simulate:
        if not args.tracker_log:
            raise InputError(None, "--tracker-log", "required with --video")
        if not args.camera:
            raise InputError(None, "--camera", "required with --video (run 'arreg calibrate camera' first)")
    output_file(args.output)  # before any input is read or a station rendered
    from arreg.app.calibration import head_camera as hc
    from arreg.calib.head_camera import NoiseModel

    fixture = _fixture(args)
    if args.simulate:
        stations = hc.simulated_stations(fixture, args.lab, args.rig, args.camera, args.stations, args.seed,
                                         args.correction, log=_err)
    else:
        stations = hc.recorded_stations(fixture, args.video, args.tracker_log, args.camera, args.correction,
                                        args.video_start_s, args.latency_s, args.every)
    noise = NoiseModel(args.pixel_sigma, args.tracker_rot_deg, args.tracker_pos_mm / 1000)
    result = hc.calibrate_head_camera(
        stations, args.refinement, noise, not args.no_loo, seed=args.seed, command=args.command_line,
        inputs={"video": args.video, "tracker_log": args.tracker_log, "camera": args.camera,
                "correction": args.correction, "fixture": args.fixture, "rig": args.rig},
        on_solve=_print_solve)
    if result.improvement_from_correction() is not None:
        raw, corrected = result.solves["raw"].truth_error, result.solves["corrected"].truth_error
        _err(f"LUT-corrected vs raw tracker poses: rotation error {corrected['rotation_error_deg']:.3f}"
             f" vs {raw['rotation_error_deg']:.3f} deg, translation "
             f"{corrected['translation_error_mm']:.2f} vs {raw['translation_error_mm']:.2f} mm")
    _emit(args, result)
    return 0


def _print_solve(name: str, s) -> None:
    import numpy as np

    from arreg.calib.pose_json import pose_to_json

    _err(f"[{name}] {s.stations} stations, best closed form {s.method}, refinement {s.refinement}")
    te = s.tracker_error
    if te:
        _err(f"  tracker error vs truth: {te['position_mm_mean']:.1f} mm, {te['orientation_deg_mean']:.2f} deg (mean); "
             f"its mean receiver-frame orientation error {te['orientation_bias_deg']:.2f} deg is the floor for "
             "cam2receiver's rotation")
    pose = pose_to_json(s.cam2receiver)
    p, e = pose["position_m"], pose["euler_zyx_deg"]
    _err(f"  cam2receiver  [{p[0]:+.4f} {p[1]:+.4f} {p[2]:+.4f}] m  zyx [{e[0]:+.2f} {e[1]:+.2f} {e[2]:+.2f}] deg")
    cons = s.board_consistency
    _err(f"  reprojection RMS {s.reprojection_rms_px:.2f} px; board consistency (T X C spread) "
         f"{cons['rotation_rms_deg']:.2f} deg / {cons['translation_rms_mm']:.1f} mm RMS")
    if s.leave_one_out_px is not None:
        loo = s.leave_one_out_px
        _err(f"  leave-one-out reprojection: median {np.median(loo):.1f} px, max {loo.max():.1f} px")
    _err(f"  {'method':<11} {'rms px':>8}" + ("  rot err deg  trans err mm" if s.truth_error is not None else ""))
    for k, v in s.closed_forms.items():
        line = f"  {k:<11} {v['rms_px']:8.2f}"
        if "rotation_error_deg" in v:
            line += f"  {v['rotation_error_deg']:11.3f}  {v['translation_error_mm']:12.2f}"
        _err(line)
    if s.truth_error is not None:
        t = s.truth_error
        _err(f"  RESULT vs simulator truth: rotation error {t['rotation_error_deg']:.3f} deg, "
             f"translation error {t['translation_error_mm']:.2f} mm")
    for w in s.warnings:
        _err(f"  warning: {w}")
