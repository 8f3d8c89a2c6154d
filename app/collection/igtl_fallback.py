"""A minimal ``igtl://HOST:PORT/DEVICE`` tracker, used only until ``arreg.tracking.igtl`` lands.

The OpenIGTLink client proper (reconnection, POSITION messages, health events) is
:func:`arreg.tracking.tracker_port.open_tracker`'s; :func:`open_stream` prefers it and falls
back to :class:`IgtlStream`: one TCP connection, TRANSFORM messages of one device decoded by
:mod:`pyigtl`, every message kept (pyigtl's own client keeps only the latest per device, which
would drop readings at 100 Hz). It implements :class:`arreg.tracking.tracker_port.Tracker`.
"""
from __future__ import annotations

import queue
import socket
import threading
import time
from typing import Iterator
from urllib.parse import parse_qs, urlparse

import numpy as np

from arreg.calib import rotations as rot
from arreg.calib.errors import InputError
from arreg.tracking.readings import TrackerReadings
from arreg.tracking.tracker_port import TrackerError

HEADER_BYTES = 58


def open_stream(url: str, src: str, dst: str):
    """The tracker at ``url`` with frames ``src``/``dst``: the igtl client when installed, else :class:`IgtlStream`."""
    try:
        from arreg.tracking.tracker_port import open_tracker  # the igtl helper's client
    except ImportError:
        tracker = IgtlStream(url)
    else:
        tracker = open_tracker(url)
    tracker.src, tracker.dst = src, dst
    return tracker


class IgtlStream:
    """One device's TRANSFORM messages from an OpenIGTLink server (see the module docstring)."""

    clock = staticmethod(time.monotonic)

    def __init__(self, url: str, connect_timeout_s: float = 5.0):
        parsed = urlparse(url)
        if parsed.scheme != "igtl" or not parsed.hostname or not parsed.path.strip("/"):
            raise InputError(url, None, "expected igtl://HOST:PORT/DEVICE")
        self.port = url
        self.device = parsed.path.strip("/")
        units = parse_qs(parsed.query).get("units", ["mm"])[0]
        if units not in ("mm", "m"):
            raise InputError(url, "units", f"expected mm or m, got {units!r}")
        self._scale = 1e-3 if units == "mm" else 1.0
        self.src, self.dst = "src", "dst"
        try:
            self._sock = socket.create_connection((parsed.hostname, parsed.port or 18944), timeout=connect_timeout_s)
        except OSError as exc:
            raise InputError(url, None, f"cannot connect: {exc.strerror or exc}") from None
        self._sock.settimeout(0.2)
        self._queue: queue.Queue = queue.Queue()
        self._closed = threading.Event()
        self._error: str | None = None
        self._thread = threading.Thread(target=self._receive, daemon=True)
        self._thread.start()

    def _read(self, n: int) -> bytes | None:
        data = b""
        while len(data) < n:
            if self._closed.is_set():
                return None
            try:
                chunk = self._sock.recv(n - len(data))
            except socket.timeout:
                continue
            except OSError:
                return None
            if not chunk:
                return None
            data += chunk
        return data

    def _receive(self) -> None:
        import pyigtl

        while not self._closed.is_set():
            header = self._read(HEADER_BYTES)
            if header is None:
                break
            fields = pyigtl.MessageBase.parse_header(header)
            body = self._read(fields["body_size"])
            if body is None:
                break
            if fields["message_type"] != "TRANSFORM" or fields["device_name"] != self.device:
                continue
            message = pyigtl.TransformMessage()
            message.unpack(fields, body)
            self._queue.put((time.monotonic(), float(fields["timestamp"]), np.asarray(message.matrix, float)))
        if not self._closed.is_set():
            self._error = f"{self.port}: server closed the connection"
        self._queue.put(None)

    def readings(self, count: int | None = None) -> Iterator[TrackerReadings]:
        left = count
        while left is None or left > 0:
            items = [self._queue.get()]
            while True:
                try:
                    items.append(self._queue.get_nowait())
                except queue.Empty:
                    break
            ended = items[-1] is None
            items = [i for i in items if i is not None][:left]
            if items:
                t_host, t_sender, m = (np.array(v) for v in zip(*items))
                yield TrackerReadings(t_host, np.zeros(len(items), dtype=int), m[:, :3, 3] * self._scale,
                                      rot.quat_from_matrix(m[:, :3, :3]), t_sender_s=t_sender, src=self.src,
                                      dst=self.dst)
                if left is not None:
                    left -= len(items)
            if ended:
                if self._error and not self._closed.is_set():
                    raise TrackerError(self._error)
                return

    def meta(self) -> dict[str, str]:
        return {"port": self.port, "device": self.device, "units": "mm" if self._scale == 1e-3 else "m",
                "frames": f"{self.src}2{self.dst}"}

    def health(self) -> dict:
        return {"events": [] if self._error is None else [{"event": "closed", "reason": self._error}], "dropped": {}}

    def close(self) -> None:
        self._closed.set()
        try:
            self._sock.close()
        except OSError:
            pass
        self._thread.join(timeout=1.0)

    def __enter__(self) -> "IgtlStream":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
