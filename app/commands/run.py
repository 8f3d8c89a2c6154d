"""``arreg run``: the video see-through pipeline, its misregistration and comparison recordings."""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from arreg.app.commands.arg_types import count, frame_size, positive, real
from arreg.calib.errors import InputError

# One hour at 30 fps: every frame's rows (one per variant) are kept for the summary, and a
# simulated run records the tracker for the whole duration up front.
MAX_FRAMES = 108_000
MAX_FPS_HZ = 1000.0
MAX_LATENCY_S = 10.0     # a tracker-to-video latency beyond this is a wrong unit (ms), not a latency


def _latency(text: str):
    """``--latency``: seconds or 'auto'."""
    if text == "auto":
        return "auto"
    return real(-MAX_LATENCY_S, MAX_LATENCY_S)(text)


def _window(text: str) -> tuple[float, float]:
    """``--dropout``: START:DURATION, seconds, DURATION > 0."""
    start, sep, duration = text.partition(":")
    try:
        pair = (real()(start), positive(duration)) if sep else None
    except argparse.ArgumentTypeError:
        pair = None
    if pair is None:
        raise argparse.ArgumentTypeError(f"expected START:DURATION in seconds (DURATION > 0), got {text!r}")
    return pair


def _indices(text: str) -> list[int]:
    """``--stills``: comma-separated frame indices >= 0."""
    try:
        values = [int(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated frame indices, got {text!r}") from None
    if not values or min(values) < 0:
        raise argparse.ArgumentTypeError(f"expected frame indices >= 0, got {text!r}")
    return values


def configure(p) -> None:
    p.description = ("Per frame: tracker reading -> correction -> camera pose -> landmarks -> orientation "
                     "correction -> overlay, for every variant side by side; misregistration measured from the "
                     "frames (pixels, mm on the fixture), comparison video (FFV1 + MP4) and stills. Sources: "
                     "--sim (simulated lab + FOB emulator), --video/--tracker-log/--calib (a recording), or "
                     "--camera/--port/--calib (live devices, recorded to files).")
    src = p.add_mutually_exclusive_group()
    src.add_argument("--sim", nargs="?", const="unc-lab", metavar="LAB",
                     help="simulated lab (default unc-lab when no other source is given)")
    src.add_argument("--video", metavar="FILE", help="recorded video (needs --tracker-log and --calib)")
    src.add_argument("--camera", type=count(0, 255), metavar="INDEX",
                     help="live camera index, 0-255 (needs --port and --calib; no default)")
    p.add_argument("--rig", help="--sim head rig: 'pipeline' (default) or 'head' / a head-rig TOML (the rig "
                                 "'arreg calibrate head-camera --simulate' calibrates)")
    p.add_argument("--intrinsics", metavar="FILE",
                   help="--sim: camera JSON the pipeline uses ('arreg calibrate camera'; default the simulator's)")
    p.add_argument("--head-camera", metavar="FILE",
                   help="--sim: cam2receiver from 'arreg calibrate head-camera' (default the rig's truth)")
    p.add_argument("--tracker-log", metavar="FILE", help="tracker log of the recording ('arreg fob record')")
    p.add_argument("--port", help="live tracker serial port (or sim:// URL)")
    p.add_argument("--calib", metavar="DIR",
                   help="folder with camera.json, head_camera.json and any *.npz models (none: the model-free "
                        "variants raw, raw+vision, raw+pnp, vision)")
    p.add_argument("--fixture", metavar="TOML",
                   help="the board in view (--sim renders it); default: the one --calib's results were made with, "
                        "else assets/fixtures/board.toml")
    p.add_argument("--holdout-tags", metavar="IDS",
                   help="comma-separated tag ids measured, never corrected with (default: the fixture's [tags] holdout)")
    p.add_argument("--config", metavar="FILE", help="pipeline configuration (.toml/.json); options override it")
    p.add_argument("--model", action="append", default=[], metavar="NAME=FILE",
                   help="correction model for variant base NAME (repeatable); in --sim, NAME without a file "
                        "fits a quick one of method NAME (or lut)")
    p.add_argument("--variants", help="comma-separated, e.g. raw,lut,lut+vision,lut+pnp,vision,truth (default: "
                                      "the simulation's set; for a recording raw, each model and its +vision)")
    p.add_argument("--frames", type=count(1, MAX_FRAMES),
                   help=f"frames to process, 1-{MAX_FRAMES} (default 300, or the configuration's)")
    p.add_argument("--size", type=frame_size((64, 48)), metavar="WxH",
                   help="frame size in px, 640x480 or 1280x720 (default 640x480)")
    p.add_argument("--fps", type=real(0, MAX_FPS_HZ, open_minimum=True), metavar="HZ",
                   help="frame rate, Hz (default 30)")
    p.add_argument("--seed", type=count(0), help="simulation seed, an integer >= 0 (default 0)")
    p.add_argument("--latency", type=_latency, metavar="SECONDS",
                   help=f"tracker-to-video latency, s (within +-{MAX_LATENCY_S:g}), or 'auto' to estimate it "
                        "from the frames (default 0)")
    p.add_argument("--sim-latency", type=real(-MAX_LATENCY_S, MAX_LATENCY_S), metavar="SECONDS",
                   help="simulator's true tracker latency, s (default 0)")
    p.add_argument("--dropout", type=_window, action="append", default=[], metavar="START:DURATION",
                   help="simulated tracker dropout window, s after the first frame (repeatable; default none)")
    p.add_argument("--motion-blur", type=count(1, 64), metavar="N",
                   help="simulated motion blur: renders per exposure, 1-64 (default 1: none)")
    p.add_argument("--msaa", type=count(0, 16), metavar="N",
                   help="overlay anti-aliasing samples, 0-16 (default 0: fastest; 4: smooth lines, several "
                        "times the render cost)")
    p.add_argument("--overlap", action=argparse.BooleanOptionalAction, default=None,
                   help="detect the next frame's tags on a worker thread while this frame is corrected and "
                        "rendered: more throughput, one frame more latency, same results (default: off)")
    p.add_argument("--no-record", action="store_true", help="skip the videos and stills")
    p.add_argument("--lossless", metavar="WHAT",
                   help="what the lossless comparison.mkv holds: 'auto' (default: the hybrid variant's composited "
                        "frames, unlabelled), a variant name, 'grid' (every variant, labelled; many times the bytes) "
                        "or 'none'")
    p.add_argument("--save-source", action="store_true",
                   help="also save frames + tracker log + calibration under OUT/source (replay with --video)")
    p.add_argument("--stills", type=_indices, metavar="FRAMES",
                   help="comma-separated frame indices saved as PNG (default: the first frame, one third and "
                        "two thirds in)")
    p.add_argument("--out", default="runs/pipeline", help="output folder (default runs/pipeline)")
    p.add_argument("--json", action="store_true", help="print registration.json on stdout (table on stderr)")
    p.add_argument("--quiet", "--no-progress", dest="quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_run)


def _models(items: list[str]) -> dict:
    out = {}
    for item in items:
        name, sep, path = item.partition("=")
        if not name:
            raise InputError(None, "--model", f"expected NAME=FILE or NAME, got {item!r}")
        out[name] = path if sep else None
    return out


def _overrides(args) -> dict:
    o = {}
    if args.variants:
        o["variants"] = [v.strip() for v in args.variants.split(",") if v.strip()]
    if args.frames is not None:
        o["n_frames"] = args.frames
    if args.size:
        o["size"] = args.size
    for key, attr in (("fps", "fps"), ("seed", "seed"), ("rig", "rig"), ("overlay_samples", "msaa"), ("sim_latency_s", "sim_latency"),
                      ("motion_blur_samples", "motion_blur")):
        if getattr(args, attr) is not None:
            o[key] = getattr(args, attr)
    if args.latency is not None:
        o["tracker_latency_s"] = None if args.latency == "auto" else args.latency
    if args.intrinsics:
        o["camera"] = args.intrinsics
    if args.head_camera:
        o["cam2receiver"] = args.head_camera
    if args.dropout:
        o["dropouts"] = args.dropout
    if args.stills:
        o["stills"] = args.stills
    if args.save_source:
        o["save_source"] = True
    if args.lossless:
        o["lossless"] = args.lossless
    if args.no_record:
        o["record"] = False
    if args.overlap is not None:
        o["overlap"] = args.overlap
    if args.model:
        o["models"] = _models(args.model)
    if args.holdout_tags is not None:
        try:
            o["holdout_tags"] = tuple(int(x) for x in args.holdout_tags.split(",") if x.strip())
        except ValueError:
            raise InputError(None, "--holdout-tags", f"expected comma-separated tag ids, got {args.holdout_tags!r}") from None
    return o


def build_config(args):
    """The :class:`~arreg.app.pipeline.config.PipelineConfig` the options describe."""
    from arreg.app.pipeline.config import PipelineConfig, load_config, resolve_calib_dir

    base = load_config(args.config) if args.config else PipelineConfig()
    o = _overrides(args)
    if args.fixture:  # before --calib: a fixture named here wins over the one its results recorded
        base = base.with_(fixture=args.fixture)
    if base.variants is not None and (args.video or args.camera is not None):
        o.setdefault("variants", [v for v in base.variants if v != "truth"])
    if args.video:
        if not (args.tracker_log and args.calib):
            raise InputError(None, "--video", "needs --tracker-log FILE and --calib DIR")
        for path in (args.video, args.tracker_log):  # the recording first: it is what the run is of
            if not Path(path).is_file():
                raise InputError(path, None, "no such file" if not Path(path).exists() else "is not a file")
        base = resolve_calib_dir(base.with_(source="recording", video=args.video, tracker_log=args.tracker_log),
                                 args.calib)
    elif args.camera is not None:
        if not (args.port and args.calib):
            raise InputError(None, "--camera", "needs --port P and --calib DIR")
        base = resolve_calib_dir(base.with_(source="live", camera_index=args.camera, port=args.port), args.calib)
    elif args.sim or not args.config:
        base = base.with_(source="sim", lab=args.sim or base.lab)
    try:
        return base.with_(**o)
    except (ValueError, TypeError) as exc:
        raise InputError(args.config, None, str(exc)) from None


def _fmt(v) -> str:
    return "-" if v is None or not math.isfinite(v) else f"{v:.2f}"


def print_table(result: dict, file) -> None:
    w = max(14, *(len(n) for n in result["variants"]))
    print(f"{'variant':{w}s} {'px mean':>8s} {'median':>7s} {'max':>7s} {'mm mean':>8s} {'pos mm':>7s} "
          f"{'ori deg':>7s}  frames", file=file)
    for name, v in result["variants"].items():
        frames = " ".join(f"{k}={n}" for k, n in sorted(v["frames"].items()))
        print(f"{name:{w}s} {_fmt(v['pixels']['mean']):>8s} {_fmt(v['pixels']['median']):>7s} "
              f"{_fmt(v['pixels']['max']):>7s} {_fmt(v['mm']['mean']):>8s} "
              f"{_fmt(v['pose']['position_mm']['median']):>7s} {_fmt(v['pose']['orientation_deg']['median']):>7s}"
              f"  {frames}", file=file)
    print_faults(result.get("faults"), file)
    t = result["timing_ms"]
    stages = "  ".join(f"{k} {t[k]:.1f}" for k in ("detect", "correct", "render", "readback", "composite", "measure"))
    print(f"\nper frame (median ms): {stages}  total {t['total']:.1f}", file=file)
    print(f"throughput {result['fps']:.1f} fps = {result['realtime_ratio']:.2f}x real time (30 fps); "
          f"frame-in to composited-out {result['latency_ms']:.1f} ms"
          + (f" ({result['latency_ms_without_source']:.1f} ms without taking the next frame)" if result.get("overlap") else "")
          + f"; tracker latency used "
          f"{result['tracker_latency']['used_s'] * 1000:.1f} ms", file=file)


def print_faults(faults: dict | None, file) -> None:
    """One line of fault counts (registration.json ``faults``; arreg.app.pipeline.faults)."""
    if not faults:
        return
    kinds = " ".join(f"{k}={n}" for k, n in faults["frames_flagged"].items())
    line = f"\nfaults: {faults['frames_in']} frames in, {faults['frames_clean']} clean; {kinds}; " \
           f"~{faults['frames_dropped']} frames dropped"
    if faults.get("tracker"):
        tr = faults["tracker"]
        line += f"; tracker {tr['records']} records, {tr['duplicate_timestamps']} duplicate stamps, " \
                f"{tr['gaps']} gaps (longest {tr['longest_gap_s'] * 1000:.0f} ms)"
    if faults.get("video"):
        v = faults["video"]
        line += f"; video {v['frames']} frames, {v['timestamps']} frame times"
        if v["frames_without_time"] or v["times_without_frame"]:
            line += f" (WARNING: {v['frames_without_time']} frames without a time, " \
                    f"{v['times_without_frame']} times without a frame)"
    print(line, file=file)


def _run(args) -> int:
    from arreg.app.commands.outputs import made_folder, output_file, output_folder

    out = output_folder(args.out)  # before any input is read, a source opened or a frame rendered
    if out.is_dir():  # a re-run replaces the summary files; nothing may stand in their way
        for name in ("registration.json", "registration_frames.csv"):
            output_file(out / name)
    from arreg.app.pipeline.run import run_pipeline

    config = build_config(args)
    with made_folder(out):  # a failed run leaves no empty folder behind
        result = run_pipeline(config, out, show_progress=not args.quiet)
    print_table(result, sys.stderr if args.json else sys.stdout)
    if args.json:
        json.dump(result, sys.stdout, indent=2)
        sys.stdout.write("\n")
    else:
        print(f"\nwrote {out}/registration.json, registration_frames.csv"
              + (", comparison.mkv/.mp4, stills/" if config.record else ""))
    return 0
