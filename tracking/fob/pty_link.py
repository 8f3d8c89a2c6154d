"""Serve an emulator on a pseudo-terminal, with a stable symlink for the host to open.

The slave side is put in raw mode and kept open by the server, so the master never sees
EIO when the host closes the port, and a host can close and reopen the link at will.
Output is written when due on the emulator's absolute schedule (records keep the
measurement grid even if a write comes late); when nobody reads, the kernel buffer fills
and bytes are dropped like a device talking to an unplugged cable.

:meth:`PtyLink.vanish` is the fault of a USB-serial adapter pulled out and plugged back:
for a while the pseudo-terminal is closed (the host's open port gets EIO) and the
symlink is gone, then a new pseudo-terminal appears at the same symlink path. The
device itself keeps running (its output meanwhile is lost).

:attr:`PtyLink.wake_fd` (optional, the read end of a pipe) lets another thread wake the
serving loop at once, for output that is due when something outside the emulator's clock
happens (the FOB proxy's published poses); the loop drains it and sends what is due.
"""
from __future__ import annotations

import errno
import os
import select
import threading
import time
import tty
from pathlib import Path

from arreg.tracking.fob.emulator import FobEmulator

POLL_S = 0.05


class PtyLink:
    """``with PtyLink(emulator, "/tmp/fob") as link: link.serve(stop_event)``."""

    def __init__(self, emulator: FobEmulator, link_path: str | os.PathLike):
        self.emulator = emulator
        self.link_path = Path(link_path)
        if self.link_path.exists() and not self.link_path.is_symlink():
            raise FileExistsError(f"{self.link_path} exists and is not a symlink")
        self.master_fd = self.slave_fd = -1
        self._make_pty()
        self.t0 = time.monotonic()  # host monotonic time of device time 0
        self.bytes_in = 0
        self.bytes_out = 0
        self.bytes_dropped = 0
        self.vanishings: list[tuple[float, float]] = []  # (start_s, end_s), device time
        self.vanished_count = 0  # times the port actually went away
        self.wake_fd: int | None = None  # readable: output may be due now (see the module doc)

    def _make_pty(self) -> None:
        self.master_fd, self.slave_fd = os.openpty()
        tty.setraw(self.slave_fd)
        os.set_blocking(self.master_fd, False)
        self.slave_name = os.ttyname(self.slave_fd)
        if self.link_path.is_symlink():
            self.link_path.unlink()
        self.link_path.symlink_to(self.slave_name)

    def _drop_pty(self) -> None:
        if self.link_path.is_symlink():
            self.link_path.unlink()
        for fd in (self.master_fd, self.slave_fd):
            if fd >= 0:
                try:
                    os.close(fd)
                except OSError:
                    pass
        self.master_fd = self.slave_fd = -1

    @property
    def present(self) -> bool:
        """Whether the port exists now (False while vanished)."""
        return self.master_fd >= 0

    def vanish(self, at_s: float, duration_s: float) -> None:
        """Remove the port at device time ``at_s`` and bring a new one back ``duration_s`` later."""
        if duration_s <= 0:
            raise ValueError(f"vanish duration must be > 0 s, got {duration_s}")
        self.vanishings.append((at_s, at_s + duration_s))
        self.vanishings.sort()

    def _apply_vanishing(self) -> None:
        now = self.now()
        away = any(a <= now < b for a, b in self.vanishings)
        if away and self.present:
            self._drop_pty()
            self.vanished_count += 1
        elif not away and not self.present:
            self._make_pty()
        self.vanishings = [(a, b) for a, b in self.vanishings if b > now]

    def now(self) -> float:
        """Device time: seconds since the link was created."""
        return time.monotonic() - self.t0

    def serve(self, stop: threading.Event) -> None:
        """Run until ``stop`` is set: pass host bytes in, write due output out."""
        while not stop.is_set():
            t_next = self.emulator.next_output_time()
            wait = POLL_S if t_next is None else min(POLL_S, max(0.0, t_next - self.now()))
            if self.vanishings or not self.present:
                self._apply_vanishing()
            if not self.present:  # unplugged: the device runs on, its output goes nowhere
                stop.wait(0.01)
                self.bytes_dropped += len(self.emulator.output_until(self.now()))
                continue
            fds = [self.master_fd] if self.wake_fd is None else [self.master_fd, self.wake_fd]
            readable, _, _ = select.select(fds, [], [], wait)
            if self.wake_fd is not None and self.wake_fd in readable:
                try:
                    os.read(self.wake_fd, 4096)
                except BlockingIOError:
                    pass
            if self.master_fd in readable:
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
        self._drop_pty()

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
