"""The paper's §3.2 noise cut-offs: a sample whose readings spread more than these is
rejected before fitting.

Tracker (FOB): 20 mm position and 0.05 orientation (the unit-vector metric, about 2.9°);
truth (Faro arm): 7.5 mm and 0.018 (about 1.0°). Plain numbers in their own module, so a
command can offer them as option defaults without importing numpy.
"""
from __future__ import annotations

from dataclasses import dataclass

MAX_NOISE_POS_M = 0.020
MAX_NOISE_ORI = 0.05
TRUTH_MAX_NOISE_POS_M = 0.0075
TRUTH_MAX_NOISE_ORI = 0.018


@dataclass(frozen=True)
class NoiseCutoffs:
    """The four cut-offs together, named as :func:`arreg.calib.correction.base.build_model` takes them."""

    max_noise_pos: float = MAX_NOISE_POS_M  # m
    max_noise_ori: float = MAX_NOISE_ORI
    truth_max_noise_pos: float = TRUTH_MAX_NOISE_POS_M  # m
    truth_max_noise_ori: float = TRUTH_MAX_NOISE_ORI
