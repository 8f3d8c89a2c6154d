"""Full scales and 14-bit quantisation of Flock of Birds output words.

Words are 16-bit two's complement with data in bits 15..2, so a value is
``word / 32768 * full_scale`` in steps of ``4 / 32768 * full_scale``. With the Extended
Range Transmitter the position full scale is fixed at 144 inches (step ≈ 0.447 mm, the
paper's "0.45 mm").
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

INCH_M = 0.0254
POSITION_FULL_SCALE_IN = {"standard": 36.0, "scaling1": 72.0, "ert": 144.0}
ANGLE_FULL_SCALE_DEG = 180.0
UNIT_FULL_SCALE = 1.0  # matrix elements and quaternion components
WORD_STEP = 4  # bits 1..0 carry nothing


def step(full_scale: float) -> float:
    """Smallest representable change of a value with this full scale."""
    return WORD_STEP / 32768.0 * full_scale


def to_word(value: ArrayLike, full_scale: float) -> np.ndarray:
    """Signed 16-bit words (int) for values, rounded to the 14-bit grid and saturated."""
    v = np.asarray(value, dtype=float) / full_scale * 32768.0
    w = np.round(v / WORD_STEP) * WORD_STEP
    return np.clip(w, -32768, 32764).astype(np.int64)


def from_word(word: ArrayLike, full_scale: float) -> np.ndarray:
    return np.asarray(word, dtype=float) / 32768.0 * full_scale


def quantize(value: ArrayLike, full_scale: float) -> np.ndarray:
    """What a value looks like after a trip through the 14-bit output."""
    return from_word(to_word(value, full_scale), full_scale)


def quantize_position_m(position_m: ArrayLike, full_scale_in: float = POSITION_FULL_SCALE_IN["ert"]) -> np.ndarray:
    fs_m = full_scale_in * INCH_M
    return quantize(position_m, fs_m)
