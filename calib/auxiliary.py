"""The auxiliary transforms that turn truth-tracker readings into receiver poses.

The paper's loop (§3.5): the Faro arm reports ``tip2base``; the receiver sits on a rod on
the tip (``receiver2tip``) and the arm's base is fixed relative to the FOB transmitter
(``base2transmitter``). Then the true ``receiver2transmitter`` is

.. math:: T_{r\\to t} = T_{b\\to t}\\, T_{tip\\to b}\\, T_{r\\to tip}.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from arreg.calib import rotations as rot
from arreg.calib.transforms import Pose, pq_from_transform, transform_from_pq


@dataclass(frozen=True)
class AuxiliaryTransforms:
    """``receiver2tip`` and ``base2transmitter`` (Poses with those frame names)."""

    receiver2tip: Pose
    base2transmitter: Pose

    def __post_init__(self) -> None:
        for pose, (src, dst) in ((self.receiver2tip, ("receiver", "tip")),
                                 (self.base2transmitter, ("base", "transmitter"))):
            if (pose.src, pose.dst) != (src, dst):
                raise ValueError(f"expected {src}2{dst}, got {pose.name}")

    @classmethod
    def identity(cls) -> "AuxiliaryTransforms":
        """Truth tracker already reports receiver2transmitter (e.g. a replayed, resolved log)."""
        return cls(Pose(np.zeros(3), rot.IDENTITY_WXYZ, "receiver", "tip"),
                   Pose(np.zeros(3), rot.IDENTITY_WXYZ, "base", "transmitter"))

    def receiver2transmitter(self, tip2base: ArrayLike) -> np.ndarray:
        """True ``receiver2transmitter`` (..., 4, 4) from truth readings ``tip2base`` (..., 4, 4)."""
        return self.base2transmitter.as_matrix() @ np.asarray(tip2base, dtype=float) @ self.receiver2tip.as_matrix()

    def receiver2transmitter_pq(self, tip_position_m: ArrayLike, tip_quat_wxyz: ArrayLike
                                ) -> tuple[np.ndarray, np.ndarray]:
        """As :meth:`receiver2transmitter`, from and to (positions (..., 3), quaternions (..., 4))."""
        return pq_from_transform(self.receiver2transmitter(transform_from_pq(tip_position_m, tip_quat_wxyz)))
