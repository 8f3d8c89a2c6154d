"""Vision: rendered frames per second (vs a 30 fps video source), tag detection per frame,
hand-eye solve time per method (vs Park, the default), head-camera refinement.

    python -m benchmarks.run vision
"""
from __future__ import annotations

import numpy as np

from benchmarks.timing import median_seconds

SOURCE_FPS = 30.0


def _render_rates(ctx) -> dict:
    from arreg.app.render.lab_scene import look_at
    from arreg.app.render.sim_camera import SimulatedCamera
    from arreg.tracking.camera.model import CameraModel
    from arreg.tracking.landmarks.layout import load_fixture

    fixture = load_fixture()
    world2cam = look_at([0.1, -0.35, 1.3], [0, 0, 0.75])
    out = {}
    for w, h in ((640, 480), (1280, 720)):
        for label, dist in (("pinhole", (0, 0, 0, 0, 0)), ("distorted", (-0.1, 0.02, 0, 0, 0))):
            sim = SimulatedCamera(CameraModel.from_fov(w, h, 60, dist=dist), fixture, ctx=ctx)
            s = median_seconds(lambda: sim.render_ideal(world2cam), repeats=15, warmup=2)
            out[f"{w}x{h}_{label}"] = {"fps": 1 / s, "ratio_to_30fps": 1 / s / SOURCE_FPS}
            sim.renderer.release()
    return out


def _detection(ctx) -> dict:
    from arreg.app.render.lab_scene import look_at
    from arreg.app.render.sensor import SensorModel
    from arreg.app.render.sim_camera import SimulatedCamera
    from arreg.tracking.camera.model import CameraModel
    from arreg.tracking.landmarks.apriltags import TagDetector
    from arreg.tracking.landmarks.layout import load_fixture

    cam = CameraModel.from_fov(640, 480, 60, dist=(-0.1, 0.02, 0, 0, 0))
    sim = SimulatedCamera(cam, load_fixture(), SensorModel(blur_sigma_px=0.5, read_noise=1.5), ctx=ctx)
    frame = sim.capture(look_at([0.1, -0.35, 1.3], [0, 0, 0.75]), np.random.default_rng(0))
    det = TagDetector()
    plain = median_seconds(lambda: det.detect(frame), repeats=15)
    undist = median_seconds(lambda: det.detect(frame, cam), repeats=15)
    sim.renderer.release()
    return {"tags_in_frame": len(det.detect(frame)), "detect_ms": 1000 * plain,
            "detect_undistorted_ms": 1000 * undist, "undistort_overhead_ratio": undist / plain}


def _hand_eye() -> dict:
    from arreg.calib import rotations as rot
    from arreg.calib.hand_eye import AX_XB_METHODS, AX_YB_CHOICES, calibrate_hand_eye, solve_ax_yb
    from arreg.calib.transforms import invert_transform, transform_from_pq

    rng = np.random.default_rng(0)
    n = 20
    x = transform_from_pq([0.04, -0.07, 0.03], rot.quat_from_rotvec([0.3, -0.2, 1.5]))
    z = transform_from_pq([0.3, 0.0, 1.2], rot.quat_from_rotvec([3.1, 0, 0]))
    g = transform_from_pq(rng.normal(scale=0.3, size=(n, 3)), rot.quat_from_rotvec(rng.normal(scale=0.6, size=(n, 3))))
    c = invert_transform(g @ x) @ z
    times = {m: median_seconds(lambda m=m: calibrate_hand_eye(g, c, m), repeats=9) for m in AX_XB_METHODS}
    times.update({m: median_seconds(lambda m=m: solve_ax_yb(c, invert_transform(g), m), repeats=5)
                  for m in AX_YB_CHOICES})
    base = times["park"]
    return {m: {"ms": 1000 * t, "ratio_to_park": t / base} for m, t in times.items()}


def main() -> dict:
    from arreg.app.render.context import create_context

    ctx = create_context()
    results = {"render": _render_rates(ctx), "detection_640x480": _detection(ctx), "hand_eye_20_stations": _hand_eye()}
    print(f"{'render (lab scene, 4x MSAA, read back)':<42} {'fps':>8} {'x 30 fps':>9}")
    for k, v in results["render"].items():
        print(f"  {k:<40} {v['fps']:8.1f} {v['ratio_to_30fps']:9.2f}")
    d = results["detection_640x480"]
    print(f"tag detection 640x480 ({d['tags_in_frame']} tags): {d['detect_ms']:.2f} ms; with undistortion "
          f"{d['detect_undistorted_ms']:.2f} ms ({d['undistort_overhead_ratio']:.2f}x)")
    print(f"{'hand-eye method (20 stations)':<30} {'ms':>8} {'x park':>8}")
    for k, v in results["hand_eye_20_stations"].items():
        print(f"  {k:<28} {v['ms']:8.3f} {v['ratio_to_park']:8.2f}")
    ctx.release()
    return results


if __name__ == "__main__":
    main()
