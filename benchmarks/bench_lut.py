"""LUT speed: batch and single-reading correction against scipy's
RegularGridInterpolator on the same table, and the table build against a per-grid-point loop.

    python -m benchmarks.run lut

Batch baseline, precisely: ``RegularGridInterpolator(method="linear")`` on the table's
position corrections only (3 values per grid point, fill_value=None), the same 10^6 random
points inside the grid, median of 5 calls after a warm-up call. Ours corrects position and
orientation of the same points (``LutModel.correct``: the numba kernel, threaded with
numba's thread count, printed). The kernel's steps are timed the same way in the same run
(per-reading loop -> blocks, serial -> threaded, a padded 8-double row layout, FMA
contraction) and so is the vectorised numpy path (float64, the kernels' test reference).
Compile time is measured separately, in a fresh process with an empty numba cache.

Data: 12801 samples collected in the simulated UNC lab (the paper's table size), or, if
the simulator is not importable, 12801 synthetic samples (arreg.calib.correction.synthetic) in a
1.5 m ball. Ratios are medians measured in the same run.
"""
from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time
import types

import numba
import numpy as np
from scipy.interpolate import RegularGridInterpolator

from benchmarks.timing import median_seconds
from arreg.calib import rotations as rot
from arreg.calib.correction import build_model
from arreg.calib.correction import lut_kernel
from arreg.calib.correction.base import TrainingData
from arreg.calib.correction.lut_build import Grid, resample, resample_loop
from arreg.calib.correction.synthetic import make_samples

N_BATCH = 10 ** 6
N_SINGLE = 2000
N_LOOP_POINTS = 4000  # the per-point loop is timed on this many grid points and scaled up
N_NLERP = 10 ** 5  # points for the nlerp-vs-slerp check


def _samples():
    try:
        from arreg.tracking.resources import lab_path
        from arreg.tracking.sim.lab import Lab
        from arreg.tracking.sim.operator import collect_readings
    except ImportError:
        return "synthetic", make_samples(12801, seed=1, radius_m=1.5)
    from arreg.calib.samples import summarize_samples
    return "unc-lab", summarize_samples(collect_readings(Lab.from_toml(lab_path("unc-lab")), 12801, 1))


_COMPILE = """
import time, numpy as np
from arreg.calib.correction.lut_apply import CellTable
t = CellTable(np.zeros(3), 0.05, np.zeros((3, 3, 3, 3)), np.tile([1.0, 0, 0, 0], (3, 3, 3, 1)))
for n in (1, {n}):  # serial kernel, then the threaded one
    p, q = np.zeros((n, 3)), np.tile([1.0, 0, 0, 0], (n, 1))
    t0 = time.perf_counter(); t.correct(p, q, True); print(time.perf_counter() - t0)
"""


def _compile_seconds() -> tuple[float, float]:
    """First-call seconds of the serial and the threaded kernel in a process with an empty cache."""
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        out = subprocess.run([sys.executable, "-c", _COMPILE.format(n=lut_kernel.PARALLEL_MIN)], env=env,
                             capture_output=True, text=True, check=True).stdout.split()
    return float(out[0]), float(out[1])


def _per_reading_kernel():
    """The previous kernel: one reading at a time through :func:`lut_kernel._interpolate`."""
    interp, compose = lut_kernel._interpolate, lut_kernel._compose

    @numba.njit(**lut_kernel._JIT)
    def correct(values, shape, origin_m, inv_res, p, q, local, out_p, out_q):
        for r in range(p.shape[0]):
            e = interp(values, shape, origin_m, inv_res, p, r)
            for j in range(3):
                out_p[r, j] = p[r, j] + e[j]
            c = compose((q[r, 0], q[r, 1], q[r, 2], q[r, 3]), (e[3], e[4], e[5], e[6]), local)
            for j in range(4):
                out_q[r, j] = c[j]
    return correct


def _contracted_serial_kernel():
    """The serial block kernel recompiled with ``fastmath={'contract'}`` (FMA), for comparison."""
    opts = dict(lut_kernel._JIT, cache=False, fastmath={"contract"})
    scope = dict(vars(lut_kernel))

    def jit(name):
        return numba.njit(**opts)(types.FunctionType(getattr(lut_kernel, name).py_func.__code__, scope, name))
    scope["_correct_blocks"] = jit("_correct_blocks")
    return jit("_correct_serial")


def _nlerp_deviation_deg(table, p: np.ndarray) -> float:
    """Largest angle between the slerp chain and the same chain with nlerp, degrees."""
    c, t = table.corners(p)
    q = c[:, :, 3:]
    for stage, half in enumerate((4, 2, 1)):
        a, b = q[:, :half], q[:, half:2 * half]
        sign = np.sign(np.sum(a * b, axis=2, keepdims=True))
        w = t[:, stage, None, None]
        q = rot.normalize((1.0 - w) * a + w * sign * b)
    _, slerp_q = table.interpolate_numpy(p)
    return float(np.max(rot.angle_between_deg(q[:, 0], slerp_q)))


def _interleaved_medians(fns: dict, repeats: int = 5) -> dict:
    """Median seconds of each callable, timed round-robin so a change of machine load hits all alike."""
    for fn in fns.values():
        fn()  # warm-up
    times = {name: [] for name in fns}
    for _ in range(repeats):
        for name, fn in fns.items():
            t0 = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - t0)
    return {name: statistics.median(t) for name, t in times.items()}


def _batch(model, rgi, p: np.ndarray, q: np.ndarray) -> dict:
    """Seconds (median of 5, interleaved) of RGI, the shipped path and each kernel step on the batch.

    Every step's output is checked equal to the shipped path's; the contracted step's and the
    shipped path's deviation from the numpy reference are measured. "gain" is against the
    last step kept (padded rows and contraction were not kept).
    """
    table, args = model.table, model.table._kernel_args
    padded = np.zeros((len(table.values), 8))
    padded[:, :7] = table.values  # one 64-byte row per grid point
    out = np.empty_like(p), np.empty_like(q)
    expect = table.correct(p, q, True)
    ref_d, ref_e = table.interpolate_numpy(p)
    ref = p + ref_d, rot.quat_multiply(q, ref_e)

    def deviation(pq):
        return float(np.max(np.abs(pq[0] - ref[0]))), float(np.max(rot.angle_between_deg(pq[1], ref[1])))
    per_reading, contracted = _per_reading_kernel(), _contracted_serial_kernel()
    steps = {
        "per-reading loop, 1 thread": lambda: per_reading(*args, p, q, True, *out),
        "blocks of 64, 1 thread": lambda: lut_kernel._correct_serial(*args, p, q, True, *out),
        "blocks, padded 8-double rows, 1 thread": lambda: lut_kernel._correct_serial(padded, *args[1:], p, q, True, *out),
        "blocks, fastmath contract, 1 thread": lambda: contracted(*args, p, q, True, *out),
        f"blocks, {numba.get_num_threads()} threads": lambda: lut_kernel._correct_parallel(*args, p, q, True, *out),
    }
    for name, fn in steps.items():
        fn()
        if "contract" in name:
            contract_dev = deviation(out)
        else:
            assert np.array_equal(out[0], expect[0]) and np.array_equal(out[1], expect[1]), name
    sec = _interleaved_medians({"rgi": lambda: rgi(p), "shipped": lambda: model.correct(p, q), **steps})
    print(f"{'kernel step (10^6 readings, pos+ori)':44}{'s':>12}{'RGI/ours':>12}{'gain':>8}")
    prev = None
    for name in steps:
        ratio_prev = "" if prev is None else f"{sec[prev] / sec[name]:8.2f}"
        print(f"{name:44}{sec[name]:12.3f}{sec['rgi'] / sec[name]:12.2f}{ratio_prev}")
        prev = name if "padded" not in name and "contract" not in name else prev
    shipped_dev = deviation(expect)
    print(f"max deviation from the numpy reference: shipped {shipped_dev[0]:.1e} m, {shipped_dev[1]:.1e} deg; "
          f"fastmath contract {contract_dev[0]:.1e} m, {contract_dev[1]:.1e} deg (budget 1e-9 m, 1e-7 deg)")
    return {"seconds": sec, "shipped_vs_numpy_max_m_deg": shipped_dev, "contract_vs_numpy_max_m_deg": contract_dev}


def main() -> dict:
    source, samples = _samples()
    t0 = time.perf_counter()
    model = build_model("lut", samples, bound=False)  # the table alone (the error bound's cost: RESULTS.md, Error bound)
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
    compile_serial_s, compile_threaded_s = _compile_seconds()
    t0 = time.perf_counter()
    model.correct(p[:1], q[:1])  # loads the cached machine code (or compiles it, first run on a machine)
    first_call_s = time.perf_counter() - t0
    batch = _batch(model, rgi, p, q)
    rgi_batch, ours_batch = batch["seconds"]["rgi"], batch["seconds"]["shipped"]
    numpy_batch = median_seconds(lambda: model.table.interpolate_numpy(p), repeats=3)
    nlerp_deg = _nlerp_deviation_deg(model.table, p[:N_NLERP])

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
        "threads": numba.get_num_threads(), "threading_layer": numba.threading_layer(),
        "load_average_1min": os.getloadavg()[0], "batch_steps": batch, "nlerp_max_deviation_deg": nlerp_deg,
        "kernel_compile_serial_s": compile_serial_s, "kernel_compile_threaded_s": compile_threaded_s,
        "kernel_first_call_s": first_call_s,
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
    print(f"{'kernel compile, s (serial, threaded; no cache)':44}{compile_serial_s:12.2f}{compile_threaded_s:12.2f}")
    print(f"{'kernel first call with the cache, s':44}{first_call_s:12.2f}")
    print(f"numba threads {res['threads']} ({res['threading_layer']}), load average {res['load_average_1min']:.1f}; "
          f"nlerp instead of slerp would move orientations by up to {nlerp_deg:.1e} deg (budget 1e-7)")
    return res


if __name__ == "__main__":
    main()
