"""Static field of point magnetic dipoles, batched.

Units: the transmitter's three dipoles have unit moment and the ``1/4π`` is dropped, so a
field is ``T(d) @ m`` with the dipole tensor

.. math:: T(d) = \\frac{3\\hat d \\hat d^T - I}{|d|^3}

(metres\\ :sup:`-3` times moment). Only ratios of fields matter to the pose solver, so this
normalisation loses nothing. A *field matrix* has column ``j`` = field of transmitter dipole
``j``; sources are stored as (position (K, 3), moment matrix (K, 3, 3)) where the moment
matrix's column ``j`` is that source's moment while transmitter dipole ``j`` is on.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

# Points are processed in chunks so the (chunk, K, 3) temporaries stay a few MB.
_CHUNK = 8192


def dipole_tensor(offset_m: ArrayLike) -> np.ndarray:
    """``T(d)`` for offsets ``d`` (..., 3) from the dipole to the field point -> (..., 3, 3)."""
    d = np.asarray(offset_m, dtype=float)
    r2 = np.sum(d * d, axis=-1)[..., None, None]
    outer = d[..., :, None] * d[..., None, :]
    return (3.0 * outer / r2 - np.eye(3)) / r2 ** 1.5


def dipole_tensor_derivative(offset_m: ArrayLike) -> np.ndarray:
    """``dT/dd_k`` (..., 3, 3, 3), last axis k, for offsets (..., 3) (used by the solver's Jacobian)."""
    d = np.asarray(offset_m, dtype=float)
    r2 = np.sum(d * d, axis=-1)[..., None, None, None]
    eye = np.eye(3)
    # T = 3 d d^T r^-5 - I r^-3
    term = 3.0 * (eye[:, None, :] * d[..., None, :, None] + d[..., :, None, None] * eye[None, :, :])
    outer = d[..., :, None, None] * d[..., None, :, None] * d[..., None, None, :]
    return term / r2 ** 2.5 - 15.0 * outer / r2 ** 3.5 + 3.0 * eye[:, :, None] * d[..., None, None, :] / r2 ** 2.5


def field_of_sources(points_m: ArrayLike, source_positions_m: ArrayLike, source_moments: ArrayLike) -> np.ndarray:
    """Summed field matrix (N, 3, 3) at points (N, 3) of K dipole sources.

    Parameters
    ----------
    points_m : (N, 3) field points, transmitter frame, metres.
    source_positions_m : (K, 3) source positions, transmitter frame.
    source_moments : (K, 3, 3) moment matrices (column j: moment while transmitter dipole j is on).
    """
    p = np.asarray(points_m, dtype=float).reshape(-1, 3)
    s = np.asarray(source_positions_m, dtype=float).reshape(-1, 3)
    m = np.asarray(source_moments, dtype=float).reshape(-1, 3, 3)
    out = np.zeros((len(p), 3, 3))
    if len(s) == 0:
        return out
    flat_m = m.reshape(len(s), 9)
    for lo in range(0, len(p), _CHUNK):
        d = s[:, None, :] - p[None, lo:lo + _CHUNK, :]  # (K, n, 3), sign irrelevant: T is even
        inv_r = 1.0 / np.sqrt(np.sum(d * d, axis=-1))  # (K, n)
        u = d * inv_r[..., None]
        w = inv_r ** 3
        # T m = (3 u (u^T m) - m) / r^3: batched matmuls over K instead of forming every
        # (n, K, 3, 3) tensor.
        v = u @ m  # (K, n, 3): u^T m per source
        out[lo:lo + _CHUNK] = 3.0 * np.einsum("kna,knb->nab", u * w[..., None], v, optimize=True) \
            - (w.T @ flat_m).reshape(-1, 3, 3)
    return out
