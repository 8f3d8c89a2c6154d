"""Comparison recordings: the variants tiled in a grid, labelled, with the live error.

Written at once as a shareable ``comparison.mp4`` (H.264, at most 1280 px wide: the labelled
grid of every variant) and a lossless FFV1 ``comparison.mkv`` for measuring (frames read back
bit-exact), both through imageio-ffmpeg's bundled ffmpeg in their own processes (OpenCV's
FFV1 / ``mp4v`` writers if imageio-ffmpeg is missing), plus still PNGs of chosen frames like
the paper's Figure 2 (the grid and each variant's tile).

What ``comparison.mkv`` holds (``lossless``): by default ONE variant's composited frames at
the camera's resolution, without labels (the hybrid, ``lut+vision``: exactly the image the
pipeline produced, overlay over the camera frame, so its registration can be re-measured);
``"grid"`` the labelled grid of every variant as in the MP4; ``"none"`` no lossless file.
One variant keeps the lossless file a fraction of the grid's size (FFV1 pays for the simulated
sensor's noise; sizes in benchmarks/RESULTS.md). Files appear complete or not at all: videos
are encoded to a temporary name in the output folder and renamed on close.
"""
from __future__ import annotations

import math
import os
from pathlib import Path

import cv2
import numpy as np

from arreg.calib.atomic_write import atomic_write

FONT = cv2.FONT_HERSHEY_SIMPLEX


def _label_metrics(width: int, n_lines: int) -> tuple[float, int, int]:
    """Font scale, line step and band height (pixels) of a tile label."""
    scale = max(0.45, width / 1100)
    step = int(22 * scale / 0.5)
    return scale, step, step * (1 + n_lines) + 6


def label_band_px(width: int, n_lines: int) -> int:
    """Rows at the top of a ``width``-pixel tile that :func:`label_tile` changes."""
    return _label_metrics(width, n_lines)[2]


def label_tile(image_rgb: np.ndarray, title: str, lines: list[str]) -> np.ndarray:
    """A copy of a frame with ``title`` and status/error ``lines`` in a dark band at the top."""
    out = image_rgb.copy()
    scale, step, band = _label_metrics(out.shape[1], len(lines))
    out[:band] = (out[:band].astype(np.float32) * 0.35).astype(np.uint8)
    cv2.putText(out, title, (8, step), FONT, scale * 1.2, (255, 255, 80), 2, cv2.LINE_AA)
    for k, line in enumerate(lines):
        cv2.putText(out, line, (8, step * (k + 2)), FONT, scale, (240, 240, 240), 1, cv2.LINE_AA)
    return out


def format_error(v: float, unit: str) -> str:
    """A live error for a label or a progress line: one decimal and its unit, ``-`` when unmeasured."""
    return "-" if not np.isfinite(v) else f"{v:.1f} {unit}"


def labelled_tiles(rows: list[dict], images: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """One frame's composited images by variant, each labelled with its variant, status and
    live error (``rows``: the frame's ``registration_frames.csv`` rows)."""
    return {r["variant"]: label_tile(images[r["variant"]], r["variant"], [
        f"{r['status']}  landmarks {r['n_landmarks_used']}  features {r['n_features_measured']}",
        f"median {format_error(r['px_median'], 'px')}  max {format_error(r['px_max'], 'px')}  "
        f"{format_error(r['mm_mean'], 'mm')}"])
        for r in rows}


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


class VideoWriter:
    """Frames (RGB uint8, one size) to a video file written under a temporary name and renamed
    on :meth:`close` (``keep=False`` deletes it).

    ``codec`` "ffv1" (lossless, bit-exact read-back) or "h264"; both run ffmpeg from
    imageio-ffmpeg in its own process, so encoding overlaps the frame loop. Without
    imageio-ffmpeg, OpenCV's FFV1 / ``mp4v`` writers are used (``self.codec`` says which).
    """

    def __init__(self, path: Path, size: tuple[int, int], fps: float, codec: str):
        self.path = Path(path)
        self.tmp = self.path.with_name(f".{self.path.stem}.partial{self.path.suffix}")
        self.size = size
        try:
            import imageio_ffmpeg
        except ImportError:
            imageio_ffmpeg = None
        if imageio_ffmpeg is not None:
            if codec == "ffv1":
                params = dict(codec="ffv1", pix_fmt_out="bgr0", macro_block_size=1,
                              output_params=["-level", "3", "-slices", "4", "-threads", "2", "-f", "matroska"])
            else:
                params = dict(codec="libx264", quality=None, macro_block_size=16,
                              output_params=["-preset", "veryfast", "-crf", "23", "-f", "mp4"])
            self._gen = imageio_ffmpeg.write_frames(str(self.tmp), size, fps=fps, **params)
            self._gen.send(None)
            self._cv = None
            self.codec = codec
        else:
            self._gen = None
            self.codec = "ffv1" if codec == "ffv1" else "mp4v"
            self._cv = cv2.VideoWriter(str(self.tmp), cv2.VideoWriter_fourcc(*self.codec.upper()), fps, size)
            if not self._cv.isOpened():
                raise RuntimeError(f"cannot write {self.codec} video to {self.tmp}")

    def write(self, rgb: np.ndarray) -> None:
        if rgb.shape[1::-1] != tuple(self.size):
            rgb = cv2.resize(rgb, self.size, interpolation=cv2.INTER_AREA)
        if self._gen is not None:
            self._gen.send(np.ascontiguousarray(rgb))
        else:
            self._cv.write(cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))

    def close(self, keep: bool = True) -> str | None:
        if self._gen is not None:
            self._gen.close()
        elif self._cv is not None:
            self._cv.release()
        self._gen = self._cv = None
        if keep and self.tmp.exists() and self.tmp.stat().st_size > 0:
            os.replace(self.tmp, self.path)
            return str(self.path)
        self.tmp.unlink(missing_ok=True)
        return None


def write_png(path: Path, rgb: np.ndarray) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    ok, png = cv2.imencode(".png", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    if not ok:
        raise RuntimeError(f"PNG encoding failed for {path}")
    with atomic_write(path, "wb") as f:
        f.write(png.tobytes())


class ComparisonRecorder:
    """Writes ``comparison.mp4`` (H.264, <= ``max_mp4_width``) + ``comparison.mkv`` (FFV1, what
    ``lossless`` says: a variant name, ``"grid"`` or ``"none"``; module docstring) + ``stills/``
    in ``out_dir``."""

    def __init__(self, out_dir: Path, fps: float, stills: set[int], lossless: str, max_mp4_width: int = 1280):
        self.out_dir = Path(out_dir)
        self.fps, self.stills, self.max_mp4_width = fps, set(stills), max_mp4_width
        self.lossless = lossless
        self._writers: list[tuple[VideoWriter, str]] = []
        self.frames = 0

    def add(self, index: int, tiles: dict[str, np.ndarray], images: dict[str, np.ndarray]) -> None:
        """One frame: labelled tiles (RGB) by variant name, display order, and the unlabelled
        composited images by variant name."""
        grid = tile(list(tiles.values()))
        if not self._writers:
            w, h = grid.shape[1], grid.shape[0]
            scale = min(1.0, self.max_mp4_width / w)
            small = (int(w * scale) // 16 * 16, int(h * scale) // 16 * 16)
            self._writers = [(VideoWriter(self.out_dir / "comparison.mp4", small, self.fps, "h264"), "grid")]
            if self.lossless != "none":
                lossless = grid if self.lossless == "grid" else images[self.lossless]
                self._writers.append((VideoWriter(self.out_dir / "comparison.mkv", lossless.shape[1::-1], self.fps,
                                                  "ffv1"), self.lossless))
        for writer, what in self._writers:
            writer.write(grid if what == "grid" else images[what])
        if index in self.stills:
            write_png(self.out_dir / "stills" / f"frame{index:05d}_grid.png", grid)
            for name, img in tiles.items():
                write_png(self.out_dir / "stills" / f"frame{index:05d}_{name.replace('+', '_')}.png", img)
        self.frames += 1

    @property
    def mp4_codec(self) -> str:
        return self._writers[0][0].codec if self._writers else ""

    def close(self, keep: bool = True) -> dict:
        """Finish the files (``keep=False`` after a failure: delete the partial ones)."""
        out = {}
        for w, _ in self._writers:
            path = w.close(keep)
            if path:
                out[Path(path).name] = path
        self._writers = []
        return out
