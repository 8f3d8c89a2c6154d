"""Serve an emulator on a pseudo-terminal, with a stable symlink for the host to open.

The slave side is put in raw mode and kept open by the server, so the master never sees
EIO when the host closes the port, and a host can close and reopen the link at will.
Output is written when due on the emulator's absolute schedule (records keep the
measurement grid even if a write comes late); when nobody reads, the kernel buffer fills
and bytes are dropped like a device talking to an unplugged cable.
"""
from __future__ import annotations

import errno
import os
import select
import threading
import time
import tty
from pathlib import Path

from tracking.fob.emulator import FobEmulator

POLL_S = 0.05


class PtyLink:
    """``with PtyLink(emulator, "/tmp/fob") as link: link.serve(stop_event)``."""

    def __init__(self, emulator: FobEmulator, link_path: str | os.PathLike):
        self.emulator = emulator
        self.link_path = Path(link_path)
        self.master_fd, self.slave_fd = os.openpty()
        tty.setraw(self.slave_fd)
        os.set_blocking(self.master_fd, False)
        self.slave_name = os.ttyname(self.slave_fd)
        if self.link_path.is_symlink() or self.link_path.exists():
            if not self.link_path.is_symlink():
                raise FileExistsError(f"{self.link_path} exists and is not a symlink")
            self.link_path.unlink()
        self.link_path.symlink_to(self.slave_name)
        self._t0 = time.monotonic()
        self.bytes_in = 0
        self.bytes_out = 0
        self.bytes_dropped = 0

    def now(self) -> float:
        """Device time: seconds since the link was created."""
        return time.monotonic() - self._t0

    def serve(self, stop: threading.Event) -> None:
        """Run until ``stop`` is set: pass host bytes in, write due output out."""
        while not stop.is_set():
            t_next = self.emulator.next_output_time()
            wait = POLL_S if t_next is None else min(POLL_S, max(0.0, t_next - self.now()))
            readable, _, _ = select.select([self.master_fd], [], [], wait)
            if readable:
                try:
                    data = os.read(self.master_fd, 4096)
                except OSError as exc:
                    if exc.errno not in (errno.EIO, errno.EAGAIN):
                        raise
                    data = b""
                if data:
                    self.bytes_in += len(data)
                    self.emulator.receive(data, self.now())
            out = self.emulator.output_until(self.now())
            if out:
                self._write(out)

    def _write(self, data: bytes) -> None:
        try:
            n = os.write(self.master_fd, data)
        except OSError as exc:
            if exc.errno not in (errno.EAGAIN, errno.EIO):
                raise
            n = 0
        self.bytes_out += n
        self.bytes_dropped += len(data) - n

    def close(self) -> None:
        if self.link_path.is_symlink():
            self.link_path.unlink()
        for fd in (self.master_fd, self.slave_fd):
            try:
                os.close(fd)
            except OSError:
                pass

    def __enter__(self) -> "PtyLink":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class PtyServer:
    """A :class:`PtyLink` served from a background thread (tests, embedding)."""

    def __init__(self, emulator: FobEmulator, link_path: str | os.PathLike):
        self.link = PtyLink(emulator, link_path)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self.link.serve, args=(self._stop,), daemon=True)

    def __enter__(self) -> PtyLink:
        self._thread.start()
        return self.link

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        self.link.close()
