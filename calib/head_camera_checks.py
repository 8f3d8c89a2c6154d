"""Checks around a head-to-camera calibration: is the data good, and is the answer consistent?

* :func:`station_warnings` — guidance before solving (Tsai & Lenz's conditions): hand-eye
  needs relative rotations that are large and about non-parallel axes; a board seen
  fronto-parallel couples its distance with the focal length and flips easily.
* :func:`board_consistency` — the board is fixed, so ``transmitter -> receiver -> camera
  -> board`` (``T_i X C_i``) must be one transform; its spread measures everything wrong.
* :func:`leave_one_out` — calibrate without station j, predict the board's image at j from
  the tracker alone, compare with what the camera saw.
"""
from __future__ import annotations

import numpy as np

from arreg.calib import rotations as rot
from arreg.calib.head_camera import (NoiseModel, Station, board_from_stations, mean_transform, predicted_board2cam,
                               project_board, solve_head_camera)
from arreg.calib.transforms import invert_transform

MIN_MEDIAN_ROTATION_DEG = 15.0
MIN_AXIS_SPREAD = 0.05
FRONTO_PARALLEL_DEG = 10.0


def _angles_axes(r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    rv = rot.rotvec_from_quat(rot.quat_from_matrix(r))
    ang = np.linalg.norm(rv, axis=-1)
    return np.degrees(ang), rv / np.maximum(ang, 1e-12)[..., None]


def station_warnings(receiver2transmitter: np.ndarray, board2cam: np.ndarray) -> list[str]:
    """Human-readable warnings (empty if the stations look fine).

    Raises ValueError for fewer than 3 stations (the problem is then not determined).
    """
    T, C = np.asarray(receiver2transmitter, float), np.asarray(board2cam, float)
    n = len(T)
    if n < 3:
        raise ValueError(f"need at least 3 stations, got {n}")
    warnings = []
    i, j = np.triu_indices(n, 1)
    rel = np.swapaxes(T[i, :3, :3], -1, -2) @ T[j, :3, :3]
    ang, axes = _angles_axes(rel)
    if np.median(ang) < MIN_MEDIAN_ROTATION_DEG:
        warnings.append(f"rotations too small: median rotation between stations {np.median(ang):.1f} deg "
                        f"(want >= {MIN_MEDIAN_ROTATION_DEG:.0f}); tilt and turn the head more between stations")
    big = ang > 5.0
    if big.sum() >= 2:
        # axes are sign-free: spread = second eigenvalue of the mean outer product
        a = axes[big]
        ev = np.sort(np.linalg.eigvalsh(a.T @ a / len(a)))[::-1]
        if ev[1] < MIN_AXIS_SPREAD:
            warnings.append(f"rotation axes nearly parallel (spread {ev[1]:.3f} < {MIN_AXIS_SPREAD}); "
                            "rotate about at least two different axes")
    else:
        warnings.append("fewer than two station pairs differ by more than 5 deg: rotation is not determined")
    # fronto-parallel: camera z axis (in board frame) vs board normal
    z_cam_in_board = np.swapaxes(C[:, :3, :3], -1, -2)[:, :, 2]
    tilt = np.degrees(np.arccos(np.clip(np.abs(z_cam_in_board[:, 2]), 0, 1)))
    flat = np.nonzero(tilt < FRONTO_PARALLEL_DEG)[0]
    if len(flat):
        warnings.append(f"stations {', '.join(map(str, flat))} view the board fronto-parallel "
                        f"(< {FRONTO_PARALLEL_DEG:.0f} deg tilt): pose is ambiguous; view it obliquely")
    return warnings


def board_consistency(receiver2transmitter: np.ndarray, cam2receiver: np.ndarray,
                      board2cam: np.ndarray) -> dict:
    """Spread of ``board2transmitter = T_i X C_i`` over stations.

    Returns RMS and max of each station's rotation (deg) and translation (mm) from the mean.
    """
    z = board_from_stations(np.asarray(receiver2transmitter), np.asarray(cam2receiver), np.asarray(board2cam))
    m = mean_transform(z)
    rel = invert_transform(m)[None] @ z
    ang, _ = _angles_axes(rel[:, :3, :3])
    d = np.linalg.norm(z[:, :3, 3] - m[:3, 3], axis=1) * 1000
    return {"rotation_rms_deg": float(np.sqrt(np.mean(ang ** 2))), "rotation_max_deg": float(ang.max()),
            "translation_rms_mm": float(np.sqrt(np.mean(d ** 2))), "translation_max_mm": float(d.max())}


def leave_one_out(stations: list[Station], K, dist, refinement: str = "joint",
                  noise: NoiseModel = NoiseModel(), board2cam: np.ndarray | None = None) -> np.ndarray:
    """Per-station reprojection RMS (N,) px of the board predicted from the tracker pose with
    the calibration fitted to the other stations (needs >= 4 stations)."""
    n = len(stations)
    if n < 4:
        raise ValueError(f"leave-one-out needs at least 4 stations, got {n}")
    out = np.empty(n)
    for j in range(n):
        keep = [i for i in range(n) if i != j]
        sol = solve_head_camera([stations[i] for i in keep], K, dist, refinement, noise,
                                None if board2cam is None else np.asarray(board2cam)[keep])
        s = stations[j]
        c = predicted_board2cam(s.receiver2transmitter, sol.cam2receiver, sol.board2transmitter)
        err = project_board(c, s.object_points, np.asarray(K, float), np.asarray(dist, float)) - s.image_points
        out[j] = np.sqrt(np.mean(np.sum(err ** 2, axis=1)))
    return out
