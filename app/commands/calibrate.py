"""``arreg calibrate camera|head-camera``: the camera's intrinsics and its pose on the head.

Both read frames of the tag fixture (a video, an image folder, or the simulated lab's
renders), print a human summary on stderr and write a JSON result atomically; ``--json``
puts the same JSON on stdout.
"""
from __future__ import annotations

import datetime
import json
import os
import sys

import cv2
import numpy as np

from arreg.calib import rotations as rot
from arreg.calib.metrics import orientation_bias_deg
from arreg.calib.atomic_write import atomic_write
from arreg.calib.errors import InputError
from arreg.calib.pose_json import pose_to_json
from arreg.calib.provenance import file_sha256, package_version
from arreg.calib.transforms import pq_from_transform


def configure(parser) -> None:
    top = parser
    top.description = "Camera calibration from frames of the tag fixture."
    sub = top.add_subparsers(dest="calibrate_command", metavar="WHAT", required=True)

    c = sub.add_parser("camera", help="intrinsics (K, distortion) with per-parameter uncertainty",
                       description="cv2.calibrateCamera on AprilTag corners from a video, an image folder or "
                                   "rendered frames of the simulated lab (--simulate, prints the truth beside).")
    src = c.add_mutually_exclusive_group(required=True)
    src.add_argument("--video", help="video file of the fixture")
    src.add_argument("--images", help="folder of images of the fixture")
    src.add_argument("--simulate", action="store_true", help="render views of the simulated lab's fixture")
    c.add_argument("--frames", type=int, default=20, help="--simulate: number of views (default 20)")
    c.add_argument("--every", type=int, default=1, help="use every Nth frame of a video/folder (default 1)")
    c.add_argument("--dist-model", default="k1k2p1p2k3", help="k1k2 | k1k2p1p2 | k1k2p1p2k3 | rational")
    c.add_argument("--passes", type=int, default=2,
                   help="detect+calibrate passes; later ones detect in undistorted images (default 2)")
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
    h.add_argument("--stations", type=int, default=20, help="--simulate: number of stations (default 20)")
    h.add_argument("--correction", metavar="TABLE",
                   help="correct tracker poses with this model (arreg lut build) before solving")
    h.add_argument("--refinement", default="joint", choices=("joint", "pose", "reprojection", "none"),
                   help="joint (default): bundle adjustment with per-station tracker corrections")
    h.add_argument("--pixel-sigma", type=float, default=0.1, help="corner noise, px (default 0.1)")
    h.add_argument("--tracker-rot-deg", type=float, default=1.5, help="tracker orientation noise, deg (default 1.5)")
    h.add_argument("--tracker-pos-mm", type=float, default=5.0, help="tracker position noise, mm (default 5)")
    h.add_argument("--video-start-s", type=float, help="--video: host time of frame 0 (default: first log time)")
    h.add_argument("--latency-s", type=float, default=0.0, help="--video: tracker-to-video delay, s")
    h.add_argument("--every", type=int, default=1, help="--video: use every Nth frame (default 1)")
    h.add_argument("--no-loo", action="store_true", help="skip the leave-one-out check")
    _common(h)
    h.set_defaults(func=run_head_camera)


def _common(p) -> None:
    p.add_argument("--fixture", help="fixture TOML (default assets/fixtures/board.toml)")
    p.add_argument("--seed", type=int, default=0, help="simulation seed (default 0)")
    p.add_argument("-o", "--output", required=True, help="JSON result to write")
    p.add_argument("--json", action="store_true", help="also print the JSON result on stdout")


# --- shared helpers ---------------------------------------------------------------------------

def _provenance(args, inputs: dict[str, str | None]) -> dict:
    files = {k: {"path": v, "sha256": file_sha256(v)} for k, v in inputs.items() if v and os.path.isfile(v)}
    return {"arreg": package_version(), "command": " ".join(["arreg"] + sys.argv[1:]), "seed": args.seed,
            "created_utc": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
            "inputs": files}


def _emit(args, result: dict) -> None:
    with atomic_write(args.output) as f:
        json.dump(result, f, indent=2)
        f.write("\n")
    if args.json:
        print(json.dumps(result, indent=2))
    print(f"wrote {args.output}", file=sys.stderr)


def _fixture(args):
    from arreg.tracking.landmarks.layout import DEFAULT_FIXTURE, load_fixture
    return load_fixture(args.fixture or DEFAULT_FIXTURE)


def _check_positive(name: str, value: int) -> None:
    if value < 1:
        raise InputError(None, name, f"must be >= 1, got {value}")


# --- arreg calibrate camera -------------------------------------------------------------------

def _camera_frames(args, fixture):
    """(frames iterable, truth CameraModel or None, image size or None)."""
    if args.simulate:
        from arreg.app.render.head_rig import HeadRig
        from arreg.app.render.sim_camera import SimulatedCamera
        rig = HeadRig.from_toml()
        sim = SimulatedCamera(rig.camera, fixture, rig.sensor)
        rng = np.random.default_rng(args.seed)
        views = sim.board_views(args.frames, rng, distance_m=(0.35, 0.75), max_tilt_deg=50)
        return (sim.capture(v, rng) for v in views), rig.camera
    from arreg.tracking.camera.frame_sources import ImageFolderSource, VideoFileSource
    src = VideoFileSource(args.video) if args.video else ImageFolderSource(args.images)
    return (f.image for f in src if f.index % args.every == 0), None


def run_camera(args) -> int:
    from arreg.app.progress import progress
    from arreg.calib.intrinsics import DIST_MODELS, calibrate_intrinsics
    from arreg.tracking.camera.model import CameraModel
    from arreg.tracking.landmarks.apriltags import TagDetector
    from arreg.tracking.landmarks.board_pose import correspondences

    _check_positive("--frames", args.frames)
    _check_positive("--every", args.every)
    _check_positive("--passes", args.passes)
    if args.dist_model not in DIST_MODELS:
        raise InputError(None, "--dist-model", f"choose from {', '.join(DIST_MODELS)}")
    fixture = _fixture(args)
    frames, truth = _camera_frames(args, fixture)
    detector = TagDetector()
    grays, obj, img, size, n_frames = [], [], [], None, 0
    with progress() as p:
        task = p.add_task("detect tags", total=args.frames if args.simulate else None, status="")
        for image in frames:
            n_frames += 1
            size = size or (image.shape[1], image.shape[0])
            if (image.shape[1], image.shape[0]) != size:
                raise InputError(args.video or args.images, f"frame {n_frames - 1}", "image size changed")
            gray = cv2.cvtColor(image, cv2.COLOR_RGB2GRAY)
            _, o, i = correspondences(detector.detect(gray), fixture)
            if len(o) >= 8:
                grays.append(gray), obj.append(o), img.append(i)
            p.update(task, advance=1, status=f"{len(obj)} usable")
    if size is None:
        raise InputError(args.video or args.images, None, "no frames")
    try:
        res = calibrate_intrinsics(obj, img, size, args.dist_model)
        for _ in range(args.passes - 1):
            # Tag edges are fitted as straight lines, which distortion bends: detect again in
            # images undistorted with the estimate so far, and recalibrate.
            estimate = CameraModel(res.K, res.dist, *size)
            pairs = [correspondences(detector.detect(g, estimate), fixture)[1:] for g in grays]
            pairs = [(o, i) for o, i in pairs if len(o) >= 8]
            res = calibrate_intrinsics([o for o, _ in pairs], [i for _, i in pairs], size, args.dist_model)
    except ValueError as exc:
        raise InputError(args.video or args.images, None, f"{exc} (of {n_frames} frames)") from None
    cam = CameraModel(res.K, res.dist, *size)
    out = {**cam.to_dict(), "camera": cam.to_dict(), **res.summary(), "dist_model": args.dist_model,
           "passes": args.passes,
           "frames_read": n_frames, "provenance": _provenance(args, {"video": args.video, "fixture": args.fixture})}
    k, s = res.K, res.std
    print(f"intrinsics from {len(res.per_view_rms_px)} of {n_frames} frames ({res.n_points} corners, "
          f"{args.passes} passes): RMS {res.rms_px:.3f} px"
          + (f"; {len(res.views_rejected)} outlier views dropped" if res.views_rejected else ""),
          file=sys.stderr)
    for name, value in (("fx", k[0, 0]), ("fy", k[1, 1]), ("cx", k[0, 2]), ("cy", k[1, 2])):
        line = f"  {name} {value:9.3f} +- {s[name]:.3f} px"
        if truth is not None:
            t = {"fx": truth.K[0, 0], "fy": truth.K[1, 1], "cx": truth.K[0, 2], "cy": truth.K[1, 2]}[name]
            line += f"   truth {t:9.3f}  error {value - t:+.3f} px ({100 * (value / t - 1):+.3f} %)"
        print(line, file=sys.stderr)
    print("  dist " + " ".join(f"{d:+.5f}" for d in res.dist), file=sys.stderr)
    if truth is not None:
        out["truth"] = {"camera": truth.to_dict(),
                        "focal_error_pct": (100 * (np.diag(res.K)[:2] / np.diag(truth.K)[:2] - 1)).tolist()}
        print("  truth " + " ".join(f"{d:+.5f}" for d in truth.dist), file=sys.stderr)
    _emit(args, out)
    return 0


# --- arreg calibrate head-camera --------------------------------------------------------------

def _correct(args, position_m: np.ndarray, quat_wxyz: np.ndarray):
    """Apply ``--correction TABLE`` through the correction API (``load_model(path).correct``)."""
    from arreg.calib.correction import load_model
    model = load_model(args.correction)
    return model.correct(position_m, quat_wxyz)


def _stations_simulated(args, fixture):
    from arreg.app.render.head_rig import DEFAULT_RIG, HeadRig, simulate_stations
    from arreg.calib.transforms import transform_from_pq
    from arreg.tracking.camera.model import load_camera
    from arreg.tracking.camera.stations import station_from_frame
    from arreg.tracking.landmarks.apriltags import TagDetector
    from arreg.tracking.resources import lab_path
    from arreg.tracking.sim.lab import Lab

    _check_positive("--stations", args.stations)
    rig = HeadRig.from_toml(args.rig or DEFAULT_RIG)
    camera = load_camera(args.camera) if args.camera else rig.camera
    lab = Lab.from_toml(lab_path(args.lab))
    rng = np.random.default_rng(args.seed)
    print(f"rendering {args.stations} stations of the simulated rig in {lab.name}", file=sys.stderr)
    sim, ss = simulate_stations(rig, fixture, args.stations, rng)
    p, q = pq_from_transform(ss.receiver2transmitter_true)
    mp, mq = lab.measure(p, q, rng)
    variants = {"raw": (mp, mq)}
    if args.correction:
        variants["corrected"] = _correct(args, mp, mq)
    detector = TagDetector()
    out = {}
    for name, (vp, vq) in variants.items():
        t = transform_from_pq(vp, vq)
        stations = [station_from_frame(f, t[i], fixture, camera, detector) for i, f in enumerate(ss.frames)]
        tracker_err = {"position_mm_mean": float(1000 * np.mean(np.linalg.norm(vp - p, axis=1))),
                       "orientation_deg_mean": float(np.mean(rot.angle_between_deg(vq, q))),
                       "orientation_bias_deg": orientation_bias_deg(q, vq)}
        out[name] = ([s for s in stations if s is not None], tracker_err)
    truth = {"cam2receiver": rig.cam2receiver, "board2transmitter": sim.board2world}
    return out, camera, truth, {"lab": lab.name, "rig": str(args.rig or DEFAULT_RIG)}


def _stations_recorded(args, fixture):
    from dataclasses import replace

    from arreg.tracking.camera.model import load_camera
    from arreg.tracking.camera.frame_sources import open_source
    from arreg.tracking.camera.stations import stations_from_recording
    from arreg.tracking.fob.log import read_log

    if not args.tracker_log:
        raise InputError(None, "--tracker-log", "required with --video")
    if not args.camera:
        raise InputError(None, "--camera", "required with --video (run 'arreg calibrate camera' first)")
    _check_positive("--every", args.every)
    camera = load_camera(args.camera)
    readings = read_log(args.tracker_log).readings
    if args.correction:
        p, q = _correct(args, readings.position_m, readings.quat_wxyz)
        readings = replace(readings, position_m=p, quat_wxyz=q)
    stations, frames = stations_from_recording(open_source(args.video), readings, fixture, camera,
                                               args.video_start_s, args.latency_s, args.every)
    name = "corrected" if args.correction else "raw"
    return {name: (stations, None)}, camera, None, {"frames_used": frames}


def _solve(stations, camera, args, truth) -> dict:
    from arreg.calib.hand_eye import residuals_between
    from arreg.calib.head_camera import NoiseModel, board2cam_pnp, solve_head_camera
    from arreg.calib.head_camera_checks import board_consistency, leave_one_out, station_warnings

    if len(stations) < 3:
        raise InputError(args.video, None, f"only {len(stations)} stations see >= 2 tags: need at least 3")
    noise = NoiseModel(args.pixel_sigma, args.tracker_rot_deg, args.tracker_pos_mm / 1000)
    t = np.array([s.receiver2transmitter for s in stations])
    c = np.array([board2cam_pnp(s, camera.K, camera.dist) for s in stations])
    sol = solve_head_camera(stations, camera.K, camera.dist, args.refinement, noise, c)

    def vs_truth(x):
        if truth is None:
            return {}
        r = residuals_between(x[None], truth["cam2receiver"][None])
        return {"rotation_error_deg": float(r.rotation_deg[0]), "translation_error_mm": float(1000 * r.translation_m[0])}

    out = {"cam2receiver": pose_to_json(sol.cam2receiver), "board2transmitter": pose_to_json(sol.board2transmitter),
           "method": sol.method, "refinement": sol.refinement, "stations": len(stations),
           "warnings": station_warnings(t, c),
           "residuals": {"reprojection_rms_px": sol.reprojection_rms_px,
                         "board_consistency": board_consistency(t, sol.cam2receiver, c)},
           "closed_forms": {k: {"rms_px": v["rms_px"], "cam2receiver": pose_to_json(v["cam2receiver"]),
                                **vs_truth(v["cam2receiver"])} for k, v in sol.closed_forms.items()},
           **({"truth": vs_truth(sol.cam2receiver)} if truth is not None else {})}
    if not args.no_loo and len(stations) >= 4:
        # the fast pose-space refinement per fold: a full bundle adjustment N times is slow
        loo = leave_one_out(stations, camera.K, camera.dist, "pose", noise, c)
        out["residuals"]["leave_one_out_rms_px"] = {"median": float(np.median(loo)), "max": float(loo.max()),
                                                     "per_station": loo.tolist()}
    return out


def _print_solution(name: str, r: dict, tracker_err: dict | None) -> None:
    pose = r["cam2receiver"]
    res = r["residuals"]
    print(f"[{name}] {r['stations']} stations, best closed form {r['method']}, refinement {r['refinement']}",
          file=sys.stderr)
    if tracker_err:
        print(f"  tracker error vs truth: {tracker_err['position_mm_mean']:.1f} mm, "
              f"{tracker_err['orientation_deg_mean']:.2f} deg (mean); its mean receiver-frame orientation error "
              f"{tracker_err['orientation_bias_deg']:.2f} deg is the floor for cam2receiver's rotation", file=sys.stderr)
    p, e = pose["position_m"], pose["euler_zyx_deg"]
    print(f"  cam2receiver  [{p[0]:+.4f} {p[1]:+.4f} {p[2]:+.4f}] m  zyx [{e[0]:+.2f} {e[1]:+.2f} {e[2]:+.2f}] deg",
          file=sys.stderr)
    cons = res["board_consistency"]
    print(f"  reprojection RMS {res['reprojection_rms_px']:.2f} px; board consistency (T X C spread) "
          f"{cons['rotation_rms_deg']:.2f} deg / {cons['translation_rms_mm']:.1f} mm RMS", file=sys.stderr)
    if "leave_one_out_rms_px" in res:
        loo = res["leave_one_out_rms_px"]
        print(f"  leave-one-out reprojection: median {loo['median']:.1f} px, max {loo['max']:.1f} px", file=sys.stderr)
    print(f"  {'method':<11} {'rms px':>8}" + ("  rot err deg  trans err mm" if "truth" in r else ""), file=sys.stderr)
    for k, v in r["closed_forms"].items():
        line = f"  {k:<11} {v['rms_px']:8.2f}"
        if "rotation_error_deg" in v:
            line += f"  {v['rotation_error_deg']:11.3f}  {v['translation_error_mm']:12.2f}"
        print(line, file=sys.stderr)
    if "truth" in r:
        t = r["truth"]
        print(f"  RESULT vs simulator truth: rotation error {t['rotation_error_deg']:.3f} deg, "
              f"translation error {t['translation_error_mm']:.2f} mm", file=sys.stderr)
    for w in r["warnings"]:
        print(f"  warning: {w}", file=sys.stderr)


def run_head_camera(args) -> int:
    fixture = _fixture(args)
    if args.simulate:
        variants, camera, truth, extra = _stations_simulated(args, fixture)
    else:
        variants, camera, truth, extra = _stations_recorded(args, fixture)
    results = {}
    for name, (stations, tracker_err) in variants.items():
        results[name] = _solve(stations, camera, args, truth)
        if tracker_err:
            results[name]["tracker_error"] = tracker_err
        _print_solution(name, results[name], tracker_err)
    main = results.get("corrected", results.get("raw"))
    out = {"format": "arreg-head-camera/1", **main, "camera": camera.to_dict(),
           "provenance": {**_provenance(args, {"video": args.video, "tracker_log": args.tracker_log,
                                               "camera": args.camera, "correction": args.correction,
                                               "fixture": args.fixture, "rig": args.rig}), **extra}}
    if len(results) > 1 and truth is not None:
        out["uncorrected"] = results["raw"]
        diff = {k: results["raw"]["truth"][k] - results["corrected"]["truth"][k] for k in results["raw"]["truth"]}
        out["improvement_from_correction"] = diff
        print(f"LUT-corrected vs raw tracker poses: rotation error {results['corrected']['truth']['rotation_error_deg']:.3f}"
              f" vs {results['raw']['truth']['rotation_error_deg']:.3f} deg, translation "
              f"{results['corrected']['truth']['translation_error_mm']:.2f} vs "
              f"{results['raw']['truth']['translation_error_mm']:.2f} mm", file=sys.stderr)
    _emit(args, out)
    return 0
