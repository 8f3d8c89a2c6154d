"""A PNG of one slice of a :class:`~arreg.app.correction.volume_file.SafeVolume`, for the report.

Planes are named as 3D Slicer shows the NRRD file ``arreg lut volume`` writes (transmitter
x, y, z = Slicer's R, A, S): ``axial`` is a plane of constant z (horizontal: the transmitter's
z points down), ``coronal`` one of constant y, ``sagittal`` one of constant x. The bound is
drawn in mm with a colorbar, the 1, 2 and 5 mm contours over it, and voxels outside the
calibrated data left blank (grey).
"""
from __future__ import annotations

import os

import numpy as np

from arreg.app.correction.volume_file import THRESHOLDS_M, SafeVolume
from arreg.calib.atomic_write import atomic_write

PLANES = {"sagittal": 0, "coronal": 1, "axial": 2}  # plane name -> the transmitter axis held constant
_AXIS_NAMES = ("x forward", "y right", "z down")
COLOR_CAP_MM = 10.0  # colours saturate here: the map is about the 1-5 mm regions


def default_index(volume: SafeVolume, plane: str) -> int:
    """The slice holding the most voxels under 2 mm (the middle of the calibrated data when none)."""
    axis = PLANES[plane]
    other = tuple(k for k in range(3) if k != axis)
    safe = (volume.inside & (volume.bound_m < 0.002)).sum(axis=other)
    if safe.any():
        return int(np.argmax(safe))
    inside = np.argwhere(volume.inside)
    return int(np.median(inside[:, axis])) if len(inside) else volume.shape[axis] // 2


def slice_figure(volume: SafeVolume, plane: str = "axial", index: int | None = None, title: str | None = None):
    """The matplotlib figure of slice ``index`` (default :func:`default_index`) of ``plane``:
    its axes are the slice and the colorbar. The caller closes it."""
    from arreg.app.studies.orientation_plots import figure

    if plane not in PLANES:
        raise ValueError(f"plane must be one of {', '.join(PLANES)}")
    axis = PLANES[plane]
    index = default_index(volume, plane) if index is None else int(index)
    if not 0 <= index < volume.shape[axis]:
        raise ValueError(f"{plane} slice {index} is outside the volume (0..{volume.shape[axis] - 1})")
    u, v = (k for k in range(3) if k != axis)
    values_mm = np.take(volume.bound_m, index, axis=axis) * 1000.0  # (n_u, n_v), NaN outside
    axes_mm = [a * 1000.0 for a in volume.axes_m()]
    plt = figure()
    fig, ax = plt.subplots(figsize=(6.4, 5.2), constrained_layout=True)
    cmap = plt.get_cmap("viridis").with_extremes(bad="0.85")
    shown = np.ma.masked_invalid(values_mm.T)  # rows: v, columns: u
    mesh = ax.pcolormesh(axes_mm[u], axes_mm[v], shown, shading="nearest", cmap=cmap, vmin=0.0, vmax=COLOR_CAP_MM)
    fig.colorbar(mesh, ax=ax, label="95 % position bound (mm)", extend="max")
    if np.isfinite(values_mm).any():
        levels = [1000.0 * t for t in THRESHOLDS_M]
        lines = ax.contour(axes_mm[u], axes_mm[v], shown, levels=levels, colors="white", linewidths=1.0)
        ax.clabel(lines, fmt="%g mm", fontsize=8)
    ax.set_aspect("equal")
    ax.set_xlabel(f"{_AXIS_NAMES[u]} (mm)")
    ax.set_ylabel(f"{_AXIS_NAMES[v]} (mm)")
    if v == 2:
        ax.invert_yaxis()  # z points down: draw it downwards
    at_mm = axes_mm[axis][index]
    ax.set_title(title or f"{volume.method}: {plane} slice {_AXIS_NAMES[axis].split()[0]} = {at_mm:.0f} mm "
                          f"({volume.orientation} orientation)")
    return fig


def render_slice(volume: SafeVolume, path: str | os.PathLike, plane: str = "axial", index: int | None = None,
                 title: str | None = None) -> int:
    """Write :func:`slice_figure` to ``path`` as a PNG, atomically; returns the slice index drawn."""
    from arreg.app.studies.orientation_plots import figure

    index = default_index(volume, plane) if index is None and plane in PLANES else index
    fig = slice_figure(volume, plane, index, title)
    try:
        with atomic_write(path, "wb") as handle:
            fig.savefig(handle, format="png", dpi=110)
    finally:
        figure().close(fig)
    return index
