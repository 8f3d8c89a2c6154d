"""PNG plots of the orientation study (paper Figure 11, extended to position error and roll)."""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from arreg.calib.atomic_write import atomic_write


def figure():
    """``matplotlib.pyplot`` on the Agg backend (files only), for every plot of the project."""
    import matplotlib
    matplotlib.use("Agg")  # files only; never a display
    import matplotlib.pyplot as plt
    return plt


def save(fig, path: Path) -> None:
    """Write ``fig`` to ``path`` as a PNG, atomically (never a half-written file)."""
    with atomic_write(path, "wb") as handle:
        fig.savefig(handle, format="png", dpi=110)


def plot_error_maps(studies, out_dir: str | os.PathLike, which=None) -> list[Path]:
    """Per position: orientation and position error over azimuth × elevation at roll 0 (Figure 11).

    ``which`` picks the studies to map (indices; default every one); the file of study ``i`` is
    ``orientation_map_<i>.png``. A study whose grid has no roll 0 gets no map.
    """
    plt = figure()
    out_dir = Path(out_dir)
    paths = []
    for i in range(len(studies)) if which is None else which:
        s = studies[i]
        at_roll0 = np.isclose(s.angles_deg[:, 2], 0.0)
        if not at_roll0.any():
            continue
        az, el = s.angles_deg[at_roll0, 0], s.angles_deg[at_roll0, 1]
        azs, els = np.unique(az), np.unique(el)
        fig, axes = plt.subplots(1, 2, figsize=(11, 3.8), constrained_layout=True)
        for ax, values, label in ((axes[0], s.orientation_error_deg, "orientation error (deg)"),
                                  (axes[1], s.position_error_mm, "position error (mm)")):
            grid = np.full((len(els), len(azs)), np.nan)
            grid[np.searchsorted(els, el), np.searchsorted(azs, az)] = values[at_roll0]
            mesh = ax.pcolormesh(azs, els, grid, shading="nearest", cmap="viridis")
            fig.colorbar(mesh, ax=ax, label=label)
            ax.set_xlabel("azimuth (deg)")
            ax.set_ylabel("elevation (deg)")
        p = np.round(s.position_m, 3).tolist()
        fig.suptitle(f"error vs receiver orientation at {p} m (roll 0)")
        path = out_dir / f"orientation_map_{i}.png"
        save(fig, path)
        plt.close(fig)
        paths.append(path)
    return paths


def plot_error_vs_angles(studies, out_dir: str | os.PathLike) -> Path:
    """Orientation and position error against azimuth, elevation and roll, every position."""
    plt = figure()
    fig, axes = plt.subplots(2, 3, figsize=(13, 7), sharex="col", constrained_layout=True)
    for i, s in enumerate(studies):
        for col, name in enumerate(("azimuth", "elevation", "roll")):
            x = s.angles_deg[:, col]
            axes[0, col].plot(x, s.orientation_error_deg, ".", ms=3, alpha=0.5, label=f"position {i}")
            axes[1, col].plot(x, s.position_error_mm, ".", ms=3, alpha=0.5)
            axes[1, col].set_xlabel(f"{name} (deg)")
    axes[0, 0].set_ylabel("orientation error (deg)")
    axes[1, 0].set_ylabel("position error (mm)")
    axes[0, 0].legend(fontsize=7, markerscale=3)
    path = Path(out_dir) / "error_vs_angles.png"
    save(fig, path)
    plt.close(fig)
    return path


def plot_budget(rows: list[dict], out_dir: str | os.PathLike, reference: dict | None = None,
                split: str | None = None) -> Path:
    """Mean error after correction against the number of samples, one line per method; the
    ``reference`` row (the 3D table at the paper's 12801 samples) as a dashed horizontal line."""
    plt = figure()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), constrained_layout=True)
    for method in dict.fromkeys(r["method"] for r in rows):
        mine = [r for r in rows if r["method"] == method]
        n = [r["samples"] for r in mine]
        axes[0].plot(n, [r["orientation_deg"] for r in mine], "o-", label=method)
        axes[1].plot(n, [r["position_mm"] for r in mine], "o-", label=method)
    for ax, label in ((axes[0], "orientation error (deg)"), (axes[1], "position error (mm)")):
        ax.set_xscale("log")
        ax.set_xlabel("collection samples")
        ax.set_ylabel(f"mean {label} after correction")
        ax.grid(True, which="both", alpha=0.3)
    if reference is not None:
        ref_label = f"lut at {reference['samples']} samples"
        axes[0].axhline(reference["orientation_deg"], color="k", ls="--", lw=1, label=ref_label)
        axes[1].axhline(reference["position_mm"], color="k", ls="--", lw=1, label=ref_label)
    if split is not None:
        fig.suptitle(f"{split} split")
    axes[0].legend()
    path = Path(out_dir) / "sample_budget.png"
    save(fig, path)
    plt.close(fig)
    return path
