"""A graph of named frames, like pytransform3d's ``TransformManager``.

Edges are rigid transforms ``a2b``, either one (4, 4) matrix or a batch (N, 4, 4) (e.g.
the FOB's per-sample ``receiver2transmitter``); each edge is usable in both directions.
:meth:`FrameGraph.get` resolves any chain by the shortest path; :meth:`FrameGraph.check_loop`
composes a closed loop and measures how far it is from the identity — the paper's §3.5
composite error, which should lie within the calibration residuals.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from arreg.calib import rotations as rot
from arreg.calib.transforms import Pose, invert_transform


@dataclass(frozen=True)
class LoopCheck:
    """How far a closed loop is from the identity.

    Attributes
    ----------
    frames : the loop, first frame repeated at the end.
    position_m : shape (...,), translation of the composed loop, metres.
    angle_deg : shape (...,), rotation angle of the composed loop, degrees.
    tolerance_m, tolerance_deg : the bounds the check used.
    """

    frames: tuple[str, ...]
    position_m: np.ndarray
    angle_deg: np.ndarray
    tolerance_m: float
    tolerance_deg: float

    @property
    def closed(self) -> bool:
        """True when every composed loop is within both tolerances."""
        return bool(np.all(self.position_m <= self.tolerance_m) and np.all(self.angle_deg <= self.tolerance_deg))


class FrameGraph:
    """Named frames joined by rigid transforms; resolves chains and checks loops."""

    def __init__(self) -> None:
        self._edges: dict[tuple[str, str], np.ndarray] = {}
        self._neighbours: dict[str, set[str]] = {}

    def add(self, src: str, dst: str, src2dst: ArrayLike | Pose) -> "FrameGraph":
        """Add (or replace) the transform mapping ``src`` into ``dst``; returns self.

        ``src2dst`` is a :class:`Pose` (its frames must match) or a (4, 4) / (N, 4, 4) array.
        """
        if isinstance(src2dst, Pose):
            if (src2dst.src, src2dst.dst) != (src, dst):
                raise ValueError(f"pose {src2dst.name} added as {src}2{dst}")
            m = src2dst.as_matrix()
        else:
            m = np.asarray(src2dst, dtype=float)
        if m.shape[-2:] != (4, 4) or m.ndim > 3:
            raise ValueError(f"{src}2{dst} must be (4, 4) or (N, 4, 4), got {m.shape}")
        if src == dst:
            raise ValueError(f"{src}2{dst}: a frame cannot be joined to itself")
        self._edges[(src, dst)] = m
        self._edges[(dst, src)] = invert_transform(m)
        self._neighbours.setdefault(src, set()).add(dst)
        self._neighbours.setdefault(dst, set()).add(src)
        return self

    @property
    def frames(self) -> list[str]:
        return sorted(self._neighbours)

    def has_frame(self, name: str) -> bool:
        return name in self._neighbours

    def path(self, src: str, dst: str) -> list[str]:
        """Shortest list of frames from ``src`` to ``dst`` (breadth-first)."""
        for name in (src, dst):
            if name not in self._neighbours:
                raise KeyError(f"unknown frame {name!r}; known: {', '.join(self.frames)}")
        previous: dict[str, str | None] = {src: None}
        queue = deque([src])
        while queue:
            here = queue.popleft()
            if here == dst:
                break
            for nxt in sorted(self._neighbours[here]):
                if nxt not in previous:
                    previous[nxt] = here
                    queue.append(nxt)
        if dst not in previous:
            raise KeyError(f"no chain of transforms from {src!r} to {dst!r}")
        out = [dst]
        while out[-1] != src:
            out.append(previous[out[-1]])
        return out[::-1]

    def compose(self, frames: list[str] | tuple[str, ...]) -> np.ndarray:
        """``frames[0]2frames[-1]`` along the given chain; every hop must be an edge."""
        result = np.eye(4)
        for a, b in zip(frames[:-1], frames[1:]):
            if (a, b) not in self._edges:
                raise KeyError(f"no transform between {a!r} and {b!r}")
            result = self._edges[(a, b)] @ result
        return result

    def get(self, src: str, dst: str) -> np.ndarray:
        """``src2dst`` resolved by the shortest chain; (4, 4) or (N, 4, 4)."""
        if src == dst:
            return np.eye(4)
        return self.compose(self.path(src, dst))

    def get_pose(self, src: str, dst: str) -> Pose:
        """``src2dst`` as a :class:`Pose` (single transforms only)."""
        m = self.get(src, dst)
        if m.ndim != 2:
            raise ValueError(f"{src}2{dst} is a batch of {len(m)} transforms; use get()")
        return Pose.from_matrix(m, src, dst)

    def check_loop(self, frames: list[str] | tuple[str, ...], tolerance_m: float = np.inf,
                   tolerance_deg: float = np.inf) -> LoopCheck:
        """Compose ``frames`` (closed back to ``frames[0]``) and measure the distance to identity."""
        loop = tuple(frames) if frames[0] == frames[-1] else tuple(frames) + (frames[0],)
        if len(loop) < 3:
            raise ValueError("a loop needs at least two distinct frames")
        m = self.compose(loop)
        position = np.linalg.norm(m[..., :3, 3], axis=-1)
        angle = rot.angle_between_deg(rot.quat_from_matrix(m[..., :3, :3]), rot.IDENTITY_WXYZ)
        return LoopCheck(loop, position, angle, float(tolerance_m), float(tolerance_deg))
