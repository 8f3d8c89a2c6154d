"""LUT speed (issue 4 §6): batch and single-reading correction against scipy's
RegularGridInterpolator on the same table, and the table build against a per-grid-point loop.
The batch path is a numba kernel: its compile time (without the on-disk cache) is reported,
and so is the vectorised numpy path it replaced (float64, the kernel's test reference).

    python -m benchmarks.run lut

Data: 12801 samples collected in the simulated UNC lab (the paper's table size), or, if
the simulator is not importable, 12801 synthetic samples (calib.correction.synthetic) in a
1.5 m ball. Ratios are medians measured in the same run.
"""
from __future__ import annotations

import time

import numba
import numpy as np
from scipy.interpolate import RegularGridInterpolator

from benchmarks.timing import median_seconds
from calib import rotations as rot
from calib.correction import build_model
from calib.correction import lut_kernel
from calib.correction.base import TrainingData
from calib.correction.lut_build import Grid, resample, resample_loop
from calib.correction.synthetic import make_samples

N_BATCH = 10 ** 6
N_SINGLE = 2000
N_LOOP_POINTS = 4000  # the per-point loop is timed on this many grid points and scaled up


def _samples():
    try:
        from tracking.resources import lab_path
        from tracking.sim.lab import Lab
        from tracking.sim.operator import collect_readings
    except ImportError:
        return "synthetic", make_samples(12801, seed=1, radius_m=1.5)
    from calib.samples import summarize_samples
    return "unc-lab", summarize_samples(collect_readings(Lab.from_toml(lab_path("unc-lab")), 12801, 1))


def _compile_seconds(table) -> float:
    """Compile time of the batch kernel from scratch (the installed one loads from cache)."""
    opts = {k: v for k, v in lut_kernel._JIT.items() if k != "cache"}
    fresh = numba.njit(**opts)(lut_kernel.correct_slerp.py_func)
    p, q = np.zeros((1, 3)), np.array([[1.0, 0.0, 0.0, 0.0]])
    t0 = time.perf_counter()
    fresh(*table._kernel_args, p, q, True, np.empty_like(p), np.empty_like(q))
    return time.perf_counter() - t0


def main() -> dict:
    source, samples = _samples()
    t0 = time.perf_counter()
    model = build_model("lut", samples)
    build_s = time.perf_counter() - t0

    data = TrainingData.from_samples(samples.subset(samples.quiet_mask()), model.error_frame)
    grid = Grid.covering(data.measured_position_m, 0.05)
    pts = grid.points()
    args = (data.measured_position_m, data.position_delta_m, data.error_quat_wxyz, 0.05, 0.15, 2, 0.01)
    resample_s = median_seconds(lambda: resample(pts, *args), repeats=3)
    sub = pts[np.random.default_rng(0).choice(len(pts), N_LOOP_POINTS, replace=False)]
    loop_s = median_seconds(lambda: resample_loop(sub, *args), repeats=1, warmup=0) * len(pts) / N_LOOP_POINTS

    g = model.grid
    axes = [g.origin_m[d] + g.resolution_m * np.arange(g.shape[d]) for d in range(3)]
    rgi = RegularGridInterpolator(axes, model.delta_m, bounds_error=False, fill_value=None)
    rng = np.random.default_rng(2)
    p = rng.uniform(g.origin_m, g.origin_m + g.resolution_m * (np.array(g.shape) - 1), (N_BATCH, 3))
    q = rot.normalize(rng.normal(size=(N_BATCH, 4)))
    compile_s = _compile_seconds(model.table)
    t0 = time.perf_counter()
    model.correct(p[:1], q[:1])  # loads the cached machine code (or compiles it, first run on a machine)
    first_call_s = time.perf_counter() - t0
    rgi_batch = median_seconds(lambda: rgi(p), repeats=5)
    ours_batch = median_seconds(lambda: model.correct(p, q), repeats=5)
    numpy_batch = median_seconds(lambda: model.table.interpolate_numpy(p), repeats=3)

    one_p, one_q = p[:N_SINGLE], q[:N_SINGLE]
    rgi_one = median_seconds(lambda: [rgi(x) for x in one_p], repeats=3) / N_SINGLE
    ours_one = median_seconds(lambda: [model.correct_one(x, y) for x, y in zip(one_p, one_q)], repeats=3) / N_SINGLE

    res = {
        "data": source, "grid_shape": list(g.shape), "grid_points": int(np.prod(g.shape)),
        "build_total_s": build_s, "resample_vectorised_s": resample_s, "resample_loop_s_extrapolated": loop_s,
        "build_speedup_vs_loop": loop_s / resample_s,
        "batch_1e6_ours_pos_ori_s": ours_batch, "batch_1e6_rgi_pos_only_s": rgi_batch,
        "batch_speedup_vs_rgi": rgi_batch / ours_batch,
        "batch_1e6_numpy_path_interp_only_s": numpy_batch, "numpy_path_vs_rgi": rgi_batch / numpy_batch,
        "kernel_compile_s": compile_s, "kernel_first_call_s": first_call_s,
        "single_ours_us": ours_one * 1e6, "single_rgi_us": rgi_one * 1e6, "single_speedup_vs_rgi": rgi_one / ours_one,
    }
    print(f"table {g.shape} ({res['grid_points']} points) from 12801 {source} samples")
    print(f"{'measure':44}{'ours':>12}{'baseline':>12}{'ratio':>8}")
    print(f"{'build: resampling, s (loop extrapolated)':44}{resample_s:12.3f}{loop_s:12.1f}{res['build_speedup_vs_loop']:8.1f}")
    print(f"{'build: whole lut incl. fill, s':44}{build_s:12.3f}")
    print(f"{'10^6 readings, s (ours pos+ori, RGI pos)':44}{ours_batch:12.3f}{rgi_batch:12.3f}{res['batch_speedup_vs_rgi']:8.1f}")
    print(f"{'one reading, us (ours pos+ori, RGI pos)':44}{ours_one * 1e6:12.1f}{rgi_one * 1e6:12.1f}"
          f"{res['single_speedup_vs_rgi']:8.1f}")
    print(f"{'10^6 readings, s (numpy path interp, RGI pos)':44}{numpy_batch:12.3f}{rgi_batch:12.3f}"
          f"{res['numpy_path_vs_rgi']:8.1f}")
    print(f"{'kernel compile, s (first call in process)':44}{compile_s:12.2f}{first_call_s:12.2f}")
    return res


if __name__ == "__main__":
    main()
