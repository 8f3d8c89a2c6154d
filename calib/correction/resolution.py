"""The table-resolution metric of the paper's §3.3/§4.2.

"To determine whether the table accurately captures the data in the sample set, one can
measure the error in approximating a table entry by interpolation from neighboring table
entries." For every computed (valid) grid point whose 8 diagonal neighbours
(i±1, j±1, k±1) are valid too, we interpolate its value from those neighbours — the
trilinear value at the centre of the doubled cell, i.e. the corners' mean for positions
and the same slerp sequence at t = ½ for rotations — and compare with the computed value.
The paper found 4.7 mm and 0.56° on average.
"""
from __future__ import annotations

import numpy as np

from arreg.calib import rotations as rot
from arreg.calib.correction.lut import LutModel


def table_resolution_error(model: LutModel) -> dict:
    """Mean/max position (mm) and orientation (deg) error of interpolated vs computed entries."""
    v = model.valid
    nx, ny, nz = v.shape
    if min(v.shape) < 3:
        raise ValueError(f"grid {v.shape} too small for the resolution metric (needs 3 points per axis)")
    centre = np.zeros_like(v)
    inner = v[1:-1, 1:-1, 1:-1].copy()
    for bx in (0, 2):
        for by in (0, 2):
            for bz in (0, 2):
                inner &= v[bx:nx - 2 + bx, by:ny - 2 + by, bz:nz - 2 + bz]
    centre[1:-1, 1:-1, 1:-1] = inner
    idx = np.argwhere(centre)
    if len(idx) == 0:
        raise ValueError("no valid grid point has all 8 diagonal neighbours valid")
    lo = idx - 1  # corner (0,0,0) of the doubled cell centred on each tested point
    corners = np.stack([model.delta_m[lo[:, 0] + bx, lo[:, 1] + by, lo[:, 2] + bz]
                        for bx in (0, 2) for by in (0, 2) for bz in (0, 2)], axis=1)
    quats = np.stack([model.error_quat_wxyz[lo[:, 0] + bx, lo[:, 1] + by, lo[:, 2] + bz]
                      for bx in (0, 2) for by in (0, 2) for bz in (0, 2)], axis=1)
    delta_interp = corners.mean(axis=1)
    half = np.full(len(idx), 0.5)
    qx = [rot.quat_slerp(quats[:, k], quats[:, k + 4], half) for k in range(4)]
    qy = [rot.quat_slerp(qx[k], qx[k + 2], half) for k in range(2)]
    quat_interp = rot.quat_slerp(qy[0], qy[1], half)
    computed_d = model.delta_m[idx[:, 0], idx[:, 1], idx[:, 2]]
    computed_q = model.error_quat_wxyz[idx[:, 0], idx[:, 1], idx[:, 2]]
    pos_mm = 1000 * np.linalg.norm(delta_interp - computed_d, axis=1)
    ori_deg = rot.angle_between_deg(quat_interp, computed_q)
    return {"points": int(len(idx)), "position_mm_mean": float(pos_mm.mean()), "position_mm_max": float(pos_mm.max()),
            "orientation_deg_mean": float(ori_deg.mean()), "orientation_deg_max": float(ori_deg.max()),
            "paper": {"position_mm_mean": 4.7, "orientation_deg_mean": 0.56}}
