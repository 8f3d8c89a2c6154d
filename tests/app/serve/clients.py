"""3D Slicer's side in tests: pyigtl clients that keep every message they receive.

``pyigtl.OpenIGTLinkClient`` (what a Python script or Slicer's own OpenIGTLinkIF does: connect
as a client, parse each message) keeps only the newest message per device; a test that wants
to see every reading records each message as pyigtl's receiving thread stores it.
"""
from __future__ import annotations

import threading
import time

import numpy as np
import pyigtl


class _Recording(dict):
    """pyigtl's per-device store, also appending every message to ``log`` (with its arrival time)."""

    def __init__(self, log: list, lock: threading.Lock):
        super().__init__()
        self._log, self._lock = log, lock

    def __setitem__(self, device, message):
        with self._lock:
            self._log.append((time.monotonic(), message))
        super().__setitem__(device, message)


class RecordingClient(pyigtl.OpenIGTLinkClient):
    """``RecordingClient(port)``: a pyigtl client of 127.0.0.1:``port``; ``messages(device)``."""

    def __init__(self, port: int):
        self.log: list = []
        self._log_lock = threading.Lock()
        super().__init__(host="127.0.0.1", port=port, start_now=False)
        self.incoming_messages = _Recording(self.log, self._log_lock)
        self.start()

    def wait_connected(self, timeout_s: float = 5.0) -> None:
        deadline = time.monotonic() + timeout_s
        while not self.is_connected():
            if time.monotonic() > deadline:
                raise TimeoutError(f"pyigtl client not connected to 127.0.0.1:{self.port} in {timeout_s} s")
            time.sleep(0.01)

    def messages(self, device: str) -> list:
        with self._log_lock:
            return [m for _, m in self.log if m.device_name == device]

    def count(self, device: str) -> int:
        return len(self.messages(device))

    def wait_for(self, device: str, count: int, timeout_s: float = 5.0) -> None:
        deadline = time.monotonic() + timeout_s
        while self.count(device) < count:
            if time.monotonic() > deadline:
                raise TimeoutError(f"{self.count(device)} of {count} {device} messages in {timeout_s} s")
            time.sleep(0.01)

    def close(self) -> None:
        self.stop()


def stamps(messages) -> np.ndarray:
    return np.array([m.timestamp for m in messages])


def matrices(messages) -> np.ndarray:
    """(N, 4, 4) float64 of the float32 matrices received (translation in mm)."""
    return np.array([np.asarray(m.matrix, dtype=np.float64) for m in messages])
