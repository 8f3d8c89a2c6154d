"""Comparison recordings: the variants tiled in a grid, labelled, with the live error.

Written at once as a lossless FFV1 ``comparison.mkv`` (frames read back bit-exact, for
measuring) and a shareable ``comparison.mp4`` (H.264 through imageio-ffmpeg's bundled
ffmpeg; OpenCV's ``mp4v`` if that is missing), plus still PNGs of chosen frames like the
paper's Figure 2 (the grid and each variant's tile). Files appear complete or not at all:
videos are encoded to a temporary name in the output folder and renamed on close.
"""
from __future__ import annotations

import math
import os
from pathlib import Path

import cv2
import numpy as np

from calib.atomic_write import atomic_write

FONT = cv2.FONT_HERSHEY_SIMPLEX


def label_tile(image_rgb: np.ndarray, title: str, lines: list[str]) -> np.ndarray:
    """A copy of a frame with ``title`` and status/error ``lines`` in a dark band at the top."""
    out = image_rgb.copy()
    scale = max(0.45, out.shape[1] / 1100)
    step = int(22 * scale / 0.5)
    band = step * (1 + len(lines)) + 6
    out[:band] = (out[:band].astype(np.float32) * 0.35).astype(np.uint8)
    cv2.putText(out, title, (8, step), FONT, scale * 1.2, (255, 255, 80), 2, cv2.LINE_AA)
    for k, line in enumerate(lines):
        cv2.putText(out, line, (8, step * (k + 2)), FONT, scale, (240, 240, 240), 1, cv2.LINE_AA)
    return out


def tile(images: list[np.ndarray]) -> np.ndarray:
    """Images of equal size in a near-square grid (black where the grid is not full)."""
    n = len(images)
    cols = math.ceil(math.sqrt(n))
    rows = math.ceil(n / cols)
    h, w = images[0].shape[:2]
    grid = np.zeros((rows * h, cols * w, 3), np.uint8)
    for k, img in enumerate(images):
        r, c = divmod(k, cols)
        grid[r * h:(r + 1) * h, c * w:(c + 1) * w] = img
    return grid


class ComparisonRecorder:
    """Writes ``comparison.mkv`` + ``comparison.mp4`` + ``stills/`` in ``out_dir``."""

    def __init__(self, out_dir: Path, fps: float, stills: set[int], max_mp4_width: int = 1920):
        self.out_dir = Path(out_dir)
        self.fps, self.stills = fps, set(stills)
        self.max_mp4_width = max_mp4_width
        self._ffv1 = self._mp4 = None
        self._tmp: list[tuple[Path, Path]] = []
        self.mp4_codec = ""
        self.frames = 0

    def _open(self, size: tuple[int, int]) -> None:
        w, h = size
        mkv = self.out_dir / "comparison.mkv"
        tmp = self.out_dir / ".comparison.partial.mkv"
        self._ffv1 = cv2.VideoWriter(str(tmp), cv2.VideoWriter_fourcc(*"FFV1"), self.fps, (w, h))
        if not self._ffv1.isOpened():
            raise RuntimeError("OpenCV cannot write FFV1 video (FFmpeg backend missing)")
        self._tmp.append((tmp, mkv))
        scale = min(1.0, self.max_mp4_width / w)
        self._mp4_size = (int(w * scale) // 16 * 16, int(h * scale) // 16 * 16)
        mp4, tmp4 = self.out_dir / "comparison.mp4", self.out_dir / ".comparison.partial.mp4"
        try:
            import imageio_ffmpeg
            self._mp4 = imageio_ffmpeg.write_frames(str(tmp4), self._mp4_size, fps=self.fps, codec="libx264",
                                                    quality=7, macro_block_size=16, output_params=["-f", "mp4"])
            self._mp4.send(None)
            self.mp4_codec = "h264"
        except Exception:  # noqa: BLE001 - no bundled ffmpeg: fall back to OpenCV's MPEG-4 part 2
            self._mp4 = cv2.VideoWriter(str(tmp4), cv2.VideoWriter_fourcc(*"mp4v"), self.fps, self._mp4_size)
            self.mp4_codec = "mp4v"
        self._tmp.append((tmp4, mp4))

    def add(self, index: int, tiles: dict[str, np.ndarray]) -> None:
        """One frame: labelled tiles (RGB) by variant name, display order."""
        grid = tile(list(tiles.values()))
        if self._ffv1 is None:
            self._open((grid.shape[1], grid.shape[0]))
        self._ffv1.write(cv2.cvtColor(grid, cv2.COLOR_RGB2BGR))
        small = cv2.resize(grid, self._mp4_size, interpolation=cv2.INTER_AREA) \
            if (grid.shape[1], grid.shape[0]) != self._mp4_size else grid
        if self.mp4_codec == "h264":
            self._mp4.send(np.ascontiguousarray(small))
        else:
            self._mp4.write(cv2.cvtColor(small, cv2.COLOR_RGB2BGR))
        if index in self.stills:
            self._still(f"frame{index:05d}_grid.png", grid)
            for name, img in tiles.items():
                self._still(f"frame{index:05d}_{name.replace('+', '_')}.png", img)
        self.frames += 1

    def _still(self, name: str, rgb: np.ndarray) -> None:
        (self.out_dir / "stills").mkdir(parents=True, exist_ok=True)
        ok, png = cv2.imencode(".png", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
        if not ok:
            raise RuntimeError(f"PNG encoding failed for {name}")
        with atomic_write(self.out_dir / "stills" / name, "wb") as f:
            f.write(png.tobytes())

    def close(self, keep: bool = True) -> dict:
        """Finish the files (``keep=False`` after a failure: delete the partial ones)."""
        if self._ffv1 is not None:
            self._ffv1.release()
        if self._mp4 is not None:
            self._mp4.close() if self.mp4_codec == "h264" else self._mp4.release()
        self._ffv1 = self._mp4 = None
        out = {}
        for tmp, final in self._tmp:
            if keep and tmp.exists() and tmp.stat().st_size > 0:
                os.replace(tmp, final)
                out[final.name] = str(final)
            elif tmp.exists():
                tmp.unlink()
        self._tmp.clear()
        return out
