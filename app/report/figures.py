"""The report's PNG plots: analogues of the paper's Figures 4-8 and 11, and misregistration.

Each function draws one figure into ``path`` (written atomically) and returns ``path``.
Positions are plotted in metres (transmitter frame), errors in mm and degrees as the paper
plots them. Subsampling uses a fixed seed so the same run gives the same pictures.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from arreg.calib.samples import MAX_NOISE_ORI, MAX_NOISE_POS_M, SampleSet
from arreg.app.studies.orientation_plots import figure, save
from arreg.app.report.calibration import SampleErrors
from arreg.app.pipeline.frames_csv import FrameTable

MAX_ARROWS = 1500


def _finish(plt, fig, path: Path, tight: bool = True) -> Path:
    """Lay out, write atomically, free the figure."""
    if tight:
        fig.tight_layout()
    save(fig, path)
    plt.close(fig)
    return path


def _subset(n: int, limit: int) -> np.ndarray:
    return np.arange(n) if n <= limit else np.sort(np.random.default_rng(0).choice(n, limit, replace=False))


def error_vectors(training: SampleSet, path: Path) -> Path:
    """Figure 5: every quiet sample's position error (true - measured) as an arrow at the measured position."""
    plt = figure()
    s = training.subset(training.quiet_mask())
    idx = _subset(len(s), MAX_ARROWS)
    p, d = s.tracker_position_m[idx], (s.truth_position_m - s.tracker_position_m)[idx]
    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    mag = 1000 * np.linalg.norm(d, axis=1)
    scale = plt.Normalize(0, max(mag.max(), 1e-9))
    ax.quiver(*p.T, *(5 * d).T, colors=plt.cm.viridis(scale(mag)), linewidth=0.6)
    fig.colorbar(plt.cm.ScalarMappable(norm=scale, cmap="viridis"), ax=ax, shrink=0.6, pad=0.1,
                 label="|position error| (mm)")
    ax.scatter([0], [0], [0], color="red", s=30, label="transmitter")
    ax.invert_zaxis()  # the transmitter frame's Z points down: show the floor at the bottom
    ax.set(xlabel="x (m)", ylabel="y (m)", zlabel="z (m, down)",
           title=f"position error vectors x5 ({len(idx)} of {len(s)} quiet samples; max {mag.max():.0f} mm)")
    ax.legend(loc="upper left")
    return _finish(plt, fig, path, tight=False)


def noise_vs_distance(training: SampleSet, path: Path) -> Path:
    """Figure 4 analogue: the tracker noise metrics vs distance, with the paper's cut-offs."""
    plt = figure()
    dist = np.linalg.norm(training.tracker_position_m, axis=1)
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for ax, values, cut, label in ((axes[0], 1000 * training.tracker_noise_pos_m, 1000 * MAX_NOISE_POS_M, "position noise (mm)"),
                                   (axes[1], training.tracker_noise_ori, MAX_NOISE_ORI, "orientation noise")):
        over = values > cut
        ax.scatter(dist[~over], values[~over], s=2, alpha=0.4, label="kept")
        ax.scatter(dist[over], values[over], s=2, alpha=0.6, color="tab:red", label=f"rejected ({over.sum()})")
        ax.axhline(cut, color="k", linestyle="--", linewidth=1, label=f"cut-off {cut:g}")
        ax.set(xlabel="distance from transmitter (m)", ylabel=label, yscale="log")
        ax.legend(markerscale=4)
    fig.suptitle("tracker noise metric (bounding-box diagonal of 11 readings) vs distance")
    return _finish(plt, fig, path)


def _plane(model, axis: int):
    """Index of the grid plane nearest coordinate 0 along ``axis`` (0 = x, 1 = y)."""
    g = model.grid
    i = int(round(-g.origin_m[axis] / g.resolution_m))
    return min(max(i, 0), g.shape[axis] - 1)


def lut_slices(model, path: Path) -> Path:
    """Figure 6: the table's position correction magnitude on the y = 0 and x = 0 planes."""
    plt = figure()
    g = model.grid
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    for ax, axis, (u, name) in ((axes[0], 1, (0, "x")), (axes[1], 0, (1, "y"))):
        i = _plane(model, axis)
        take = (slice(None), i) if axis == 1 else (i,)
        delta = 1000 * model.delta_m[take]  # (n_u, nz, 3) mm
        valid = model.valid[take]
        mag = np.linalg.norm(delta, axis=-1)
        lo_u = g.origin_m[u]
        extent = (lo_u, lo_u + (g.shape[u] - 1) * g.resolution_m, g.origin_m[2], g.origin_m[2] + (g.shape[2] - 1) * g.resolution_m)
        # Colour by the computed points' range: filled points far outside the data can be
        # much larger and would wash out the picture (their maximum goes in the title).
        vmax = float(mag[valid].max()) if valid.any() else float(mag.max())
        im = ax.imshow(mag.T, origin="lower", extent=extent, cmap="magma", aspect="equal", vmin=0, vmax=vmax)
        ax.contour(np.linspace(*extent[:2], g.shape[u]), np.linspace(*extent[2:], g.shape[2]), valid.T.astype(float),
                   levels=[0.5], colors="cyan", linewidths=0.8)
        plane = g.origin_m[axis] + i * g.resolution_m
        other = "y" if axis == 1 else "x"
        ax.invert_yaxis()  # Z down
        ax.set(xlabel=f"{name} (m)", ylabel="z (m, down)",
               title=f"{other} = {plane:+.2f} m (cyan: computed from samples)\nfilled max {mag.max():.3g} mm")
        fig.colorbar(im, ax=ax, label="|correction| (mm)")
    fig.suptitle(f"LUT position correction, {g.resolution_m * 100:.0f} cm grid {tuple(g.shape)}")
    return _finish(plt, fig, path)


def error_vs_distance(errors: SampleErrors, title: str, path: Path) -> Path:
    """Figures 7 and 8: position and orientation error vs distance, before and after correction."""
    plt = figure()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for ax, before, after, unit in ((axes[0], errors.pos_before_mm, errors.pos_after_mm, "position error (mm)"),
                                    (axes[1], errors.ori_before_deg, errors.ori_after_deg, "orientation error (deg)")):
        ax.scatter(errors.distance_m, before, s=4, alpha=0.5, label=f"before (mean {before.mean():.2f})")
        ax.scatter(errors.distance_m, after, s=4, alpha=0.5, label=f"after (mean {after.mean():.2f})")
        ax.set(xlabel="distance from transmitter (m)", ylabel=unit)
        ax.legend(markerscale=3)
    fig.suptitle(f"{title} ({len(errors.distance_m)} samples)")
    return _finish(plt, fig, path)


def orientation_vs_angles(errors: SampleErrors, path: Path) -> Path:
    """Figure 11 analogue: orientation error over the measured azimuth and elevation."""
    plt = figure()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), sharey=True)
    vmax = float(max(errors.ori_before_deg.max(), 1e-9))
    for ax, values, label in ((axes[0], errors.ori_before_deg, "before correction"),
                              (axes[1], errors.ori_after_deg, "after LUT correction")):
        sc = ax.scatter(errors.azimuth_deg, errors.elevation_deg, c=values, s=10, cmap="viridis", vmin=0, vmax=vmax)
        ax.set(xlabel="azimuth (deg)", title=f"{label} (mean {values.mean():.2f} deg)")
    axes[0].set_ylabel("elevation (deg)")
    fig.colorbar(sc, ax=axes, label="orientation error (deg)")
    return _finish(plt, fig, path, tight=False)


def _finite(a: np.ndarray) -> np.ndarray:
    return a[np.isfinite(a)]


def misregistration_histogram(frames: dict[str, FrameTable], path: Path) -> Path:
    """Per-frame median misregistration (px) per variant, log-spaced bins."""
    plt = figure()
    fig, ax = plt.subplots(figsize=(8, 4))
    values = {v: _finite(t["px_median"]) for v, t in frames.items()}
    everything = np.concatenate([a for a in values.values() if len(a)] or [np.ones(1)])
    lo, hi = max(everything.min(), 1e-2), max(everything.max(), 1e-1)
    bins = np.geomspace(lo, hi * 1.01, 40)
    for v, a in values.items():
        if len(a):
            ax.hist(np.clip(a, lo, None), bins=bins, alpha=0.5, label=f"{v} (median {np.median(a):.2f} px)")
    ax.set(xscale="log", xlabel="per-frame median misregistration (px)", ylabel="frames")
    ax.legend(fontsize=8)
    return _finish(plt, fig, path)


def misregistration_over_time(frames: dict[str, FrameTable], path: Path) -> Path:
    """Per-frame median misregistration (px) against video time, one line per variant."""
    plt = figure()
    fig, ax = plt.subplots(figsize=(9, 4))
    t0 = min(float(np.nanmin(t["t_s"])) for t in frames.values())
    for v, t in frames.items():
        ax.plot(t["t_s"] - t0, t["px_median"], linewidth=1, label=v)
    ax.set(yscale="log", xlabel="time from the first frame (s)", ylabel="median misregistration (px)")
    ax.legend(fontsize=8, ncol=2, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    return _finish(plt, fig, path)
