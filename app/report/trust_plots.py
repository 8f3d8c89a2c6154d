"""The trust section's figures: the 95 % bound against the actual residual, and the distortion
flag's timeline. Each draws one PNG into ``path`` (atomically) and returns ``path``."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from arreg.app.pipeline.distortion_score import TRUE_ERROR_M
from arreg.app.pipeline.frames_csv import FrameTable
from arreg.app.studies.orientation_plots import figure, save

DISTORTION = "distortion"


def coverage_plot(readings: dict, path: Path) -> Path:
    """Per held-out reading, the predicted 95 % bound against the actual residual (log axes, the
    y = x line: points above it are covered), position and orientation, coloured by distance."""
    plt = figure()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.6), constrained_layout=True)
    distance = np.asarray(readings["distance_m"], float)
    sc = None
    for ax, res, bound, unit in ((axes[0], "pos_residual_mm", "pos_bound_mm", "mm"),
                                 (axes[1], "ori_residual_deg", "ori_bound_deg", "deg")):
        r, b = np.asarray(readings[res], float), np.asarray(readings[bound], float)
        lo = max(min(np.nanmin(r[r > 0]) if (r > 0).any() else 1e-3, np.nanmin(b)), 1e-4) / 1.5
        hi = max(np.nanmax(r), np.nanmax(b)) * 1.5
        sc = ax.scatter(np.clip(r, lo, None), b, c=distance, s=8, cmap="viridis", alpha=0.8)
        ax.plot([lo, hi], [lo, hi], color="k", linewidth=1, label="y = x (bound = residual)")
        ax.set(xscale="log", yscale="log", xlim=(lo, hi), ylim=(lo, hi), xlabel=f"actual residual ({unit})",
               ylabel=f"predicted 95 % bound ({unit})",
               title=f"{'position' if unit == 'mm' else 'orientation'}: {np.mean(r <= b) * 100:.1f} % covered")
        ax.legend(loc="upper left", fontsize=8)
        _plain_log_ticks(ax.xaxis, ax.yaxis)
    fig.colorbar(sc, ax=axes, label="distance from the transmitter (m)")
    save(fig, path)
    plt.close(fig)
    return path


def flagged_mask(table: FrameTable) -> np.ndarray:
    """(F,) bool: the frame carries the ``distortion`` flag (False in a run without flags)."""
    if table.flags is None:
        return np.zeros(len(table.status), bool)
    return np.array([DISTORTION in f.split(";") for f in table.flags], bool)


def distortion_timeline(table: FrameTable, path: Path) -> Path:
    """Per frame: the TRUE error of the judged reading, the tracker-landmark disagreement and its
    threshold (mm), the flagged frames shaded, the 5 mm line."""
    plt = figure()
    fig, ax = plt.subplots(figsize=(10, 4.2), constrained_layout=True)
    t = table["t_s"] - np.nanmin(table["t_s"])
    flagged = flagged_mask(table)
    dt = float(np.nanmedian(np.diff(t))) if len(t) > 1 else 1 / 30
    for k in np.flatnonzero(flagged):  # one span per flagged frame: exact, and few hundred at most
        ax.axvspan(t[k] - dt / 2, t[k] + dt / 2, color="tab:red", alpha=0.15, linewidth=0)
    ax.plot(t, table["distortion_true_error_mm"], color="k", linewidth=1.2, label="true error of the corrected reading")
    ax.plot(t, table["distortion_disagreement_mm"], color="tab:blue", linewidth=1,
            label="tracker - landmark disagreement")
    ax.plot(t, table["distortion_threshold_mm"], color="tab:orange", linewidth=1, linestyle="--",
            label="flag threshold (tracker bound + landmark radius)")
    ax.axhline(1000 * TRUE_ERROR_M, color="tab:red", linewidth=1, linestyle=":", label="5 mm (a bad frame)")
    ax.plot([], [], color="tab:red", alpha=0.3, linewidth=8, label=f"flagged ({int(flagged.sum())} frames)")
    ax.set(xlabel="time from the first frame (s)", ylabel="mm", yscale="log")
    _plain_log_ticks(ax.yaxis)
    ax.legend(fontsize=8, loc="upper left")
    save(fig, path)
    plt.close(fig)
    return path


def _plain_log_ticks(*axes) -> None:
    """Log axes labelled 0.5, 1, 2, 5, 10 ... (no 2 x 10^0, no crowded minor labels)."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    for axis in axes:
        axis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
        axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        axis.set_minor_formatter(NullFormatter())
