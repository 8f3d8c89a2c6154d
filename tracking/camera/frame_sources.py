"""Where frames come from: a renderer (the simulated lab), a video file, or a folder of images.

Every source iterates ``Frame(index, t_s, image)`` with RGB uint8 images, so the pipeline
treats simulated and recorded video alike. The rendered source takes any callable that
maps a camera pose to an image (``tracking`` cannot import ``arreg.app.render``).
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterator

import cv2
import numpy as np

from arreg.calib.errors import InputError

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")


@dataclass(frozen=True)
class Frame:
    """One video frame: ``index``, time ``t_s`` (seconds), ``image`` (H, W, 3) RGB uint8."""

    index: int
    t_s: float
    image: np.ndarray


class RenderedSource:
    """Frames rendered at given camera poses ``world2cam`` (N, 4, 4), at ``fps``."""

    def __init__(self, render: Callable[[np.ndarray], np.ndarray], poses_world2cam: np.ndarray, fps: float = 30.0):
        self.render, self.poses, self.fps = render, np.asarray(poses_world2cam, float), fps

    def __len__(self) -> int:
        return len(self.poses)

    def __iter__(self) -> Iterator[Frame]:
        for i, pose in enumerate(self.poses):
            yield Frame(i, i / self.fps, self.render(pose))


class VideoFileSource:
    """Frames of a video file (anything OpenCV's FFmpeg backend reads; FFV1 is lossless)."""

    def __init__(self, path: str | os.PathLike):
        self.path = os.fspath(path)
        if not Path(self.path).is_file():
            raise InputError(self.path, None, "no such file")
        cap = cv2.VideoCapture(self.path)
        ok = cap.isOpened() and cap.read()[0]
        self.fps = float(cap.get(cv2.CAP_PROP_FPS) or 0.0) or 30.0
        cap.release()
        if not ok:
            raise InputError(self.path, "frame 0", "not a video OpenCV can decode")

    def __iter__(self) -> Iterator[Frame]:
        cap = cv2.VideoCapture(self.path)
        try:
            i = 0
            while True:
                ok, bgr = cap.read()
                if not ok:
                    return
                yield Frame(i, i / self.fps, cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB))
                i += 1
        finally:
            cap.release()


class ImageFolderSource:
    """Images in a folder, in name order, at a nominal ``fps``."""

    def __init__(self, folder: str | os.PathLike, fps: float = 30.0):
        self.folder = Path(folder)
        if not self.folder.is_dir():
            raise InputError(self.folder, None, "no such folder")
        self.paths = sorted(p for p in self.folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
        if not self.paths:
            raise InputError(self.folder, None, f"no images ({', '.join(IMAGE_SUFFIXES)})")
        self.fps = fps

    def __len__(self) -> int:
        return len(self.paths)

    def __iter__(self) -> Iterator[Frame]:
        for i, p in enumerate(self.paths):
            bgr = cv2.imread(str(p), cv2.IMREAD_COLOR)
            if bgr is None:
                raise InputError(p, None, "not an image OpenCV can decode")
            yield Frame(i, i / self.fps, cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB))


def open_source(path: str | os.PathLike, fps: float = 30.0):
    """A video file or an image folder, by what ``path`` is."""
    return ImageFolderSource(path, fps) if Path(path).is_dir() else VideoFileSource(path)
