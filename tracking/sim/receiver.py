"""The receiver: three imperfect coils and their electronics' noise.

Coil ``i`` measures the field along its own axis with its own gain, so the receiver sees
``C @ R^T @ F`` where ``F`` is the field matrix in the transmitter frame, ``R`` the
receiver2transmitter rotation and ``C`` the per-receiver coil matrix (row i = gain_i ×
axis_i in receiver coordinates). ``C = I`` is a perfect receiver. Because ``C`` acts in the
receiver frame it does not commute with ``R``: an ideal-dipole solver then makes errors that
depend on the receiver's orientation (the paper's §4.7 finding). Split ``C = g (I + S + A)``
(``S`` symmetric, ``A`` antisymmetric): the solver's position comes from the
rotation-invariant ``F^T R C^T C R^T F``, so only ``S`` (``C^T C ≈ g² (I + 2S)``) makes the
POSITION error depend on orientation; the common gain ``g`` only scales range (a
position-only error) and ``A``, a small rigid rotation of the coil triad, only rotates the
reported orientation by a fixed receiver-frame rotation.

Noise is white, additive and of constant size on every field element. The signal falls as
r⁻³, so relative noise grows as r³: orientation noise ∝ r³ and position noise ∝ r⁴
(δr/r = δB/(3B)), the FOB's known behaviour with dipole fields.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from arreg.calib import rotations as rot


@dataclass(frozen=True)
class Receiver:
    """One physical receiver: its ``serial``, coil matrix ``coil_matrix`` (3, 3) and the
    standard deviation ``field_noise`` of each measured field element (module units of
    :mod:`arreg.calib.physics.dipole`, i.e. relative to the field 1 m from a unit dipole)."""

    serial: str
    coil_matrix: np.ndarray
    field_noise: float

    def sense(self, field_transmitter: ArrayLike, quat_r2t_wxyz: ArrayLike, normals: ArrayLike | None = None) -> np.ndarray:
        """Coil measurements (N, 3, 3) of field matrices (N, 3, 3) for receivers at orientations (N, 4).

        ``normals`` (N, 3, 3) are standard-normal draws scaled by ``field_noise``; ``None`` is noise-free.
        """
        r_t = np.swapaxes(rot.matrix_from_quat(quat_r2t_wxyz), -1, -2)
        measured = np.asarray(self.coil_matrix) @ r_t @ np.asarray(field_transmitter, float)
        if normals is not None:
            measured = measured + self.field_noise * np.asarray(normals, float)
        return measured
