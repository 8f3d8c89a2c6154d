"""The look-up table's build options and their defaults (the paper's 5 cm table).

Plain values in their own module: ``arreg lut build`` offers them as option defaults before
numpy is imported, and :mod:`arreg.calib.correction.lut` fits with them.
"""
from __future__ import annotations

from dataclasses import dataclass

# How the eight corner rotations of a cell are combined: the paper's slerps, an SVD average of
# the weighted rotations, or the Gaussian-weighted average at the query point.
CORNER_MODES = ("slerp", "svd", "gaussian")


@dataclass(frozen=True)
class TableOptions:
    """``lut``'s parameters; the orientation-aware methods take the same for the table under them."""

    resolution: float = 0.05  # grid spacing, m
    sigma: float = 0.05  # Gaussian resampling sigma, m
    cutoff: float = 0.15  # kernel cut-off radius, m
    min_samples: int = 2  # samples needed within the cut-off for a grid point to be computed
    min_weight: float = 0.01  # total Gaussian weight needed
    corners: str = "slerp"  # one of CORNER_MODES
