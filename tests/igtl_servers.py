"""A loopback OpenIGTLink sender for tests: any bytes, well-formed or not, to the connected clients.

``LoopbackSender()`` listens on 127.0.0.1 (a free port unless given one) and accepts clients
on a daemon thread; ``send_transform``/``send_position`` write well-formed messages (pyigtl
packs TRANSFORM; POSITION is packed here, because pyigtl 0.3.4's ``PositionMessage`` is not
OpenIGTLink's 28-byte body), ``send`` writes raw bytes (garbage), ``drop_clients`` closes
every connection as a crashing server would, ``stop``/``start`` close and reopen the
listening socket on the same port. Use it as a context manager: everything is closed at the
end, and nothing listens beyond loopback.
"""
from __future__ import annotations

import contextlib
import socket
import struct
import threading
import time

import numpy as np
import pyigtl

from arreg.tracking.igtl.wire import pack_message


def transform_bytes(device: str, matrix, t_sender_s: float | None = None) -> bytes:
    """A TRANSFORM message of a 4x4 ``matrix`` (translation in the sender's units), packed by pyigtl."""
    message = pyigtl.TransformMessage(np.asarray(matrix, dtype=float), device_name=device,
                                      timestamp=0.0 if t_sender_s is None else t_sender_s)
    return message.pack()


def position_bytes(device: str, xyz, quat_xyzw, t_sender_s: float | None = None) -> bytes:
    """A POSITION message: ``X Y Z OX OY OZ W`` float32 (scalar last, as on the wire)."""
    return pack_message("POSITION", device, struct.pack(">7f", *xyz, *quat_xyzw), t_sender_s)


class LoopbackSender:
    def __init__(self, port: int = 0):
        self.port = port
        self.clients: list[socket.socket] = []
        self._lock = threading.Lock()
        self._listener: socket.socket | None = None
        self.start()

    def start(self) -> None:
        """Listen (again) on 127.0.0.1:``port``."""
        listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        listener.bind(("127.0.0.1", self.port))
        listener.listen(4)
        self.port = listener.getsockname()[1]
        self._listener = listener
        threading.Thread(target=self._accept, args=(listener,), daemon=True).start()

    def _accept(self, listener: socket.socket) -> None:
        while True:
            try:
                client, _ = listener.accept()
            except OSError:
                return  # the listener was closed
            client.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            with self._lock:
                self.clients.append(client)

    def wait_for_client(self, timeout_s: float = 5.0, count: int = 1) -> None:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            with self._lock:
                if len(self.clients) >= count:
                    return
            time.sleep(0.005)
        raise TimeoutError(f"no client connected to 127.0.0.1:{self.port} within {timeout_s} s")

    def send(self, data: bytes) -> None:
        """``data`` to every connected client (one that went away is forgotten)."""
        with self._lock:
            for client in list(self.clients):
                try:
                    client.sendall(data)
                except OSError:
                    self.clients.remove(client)

    def send_transform(self, device: str, matrix, t_sender_s: float | None = None) -> None:
        self.send(transform_bytes(device, matrix, t_sender_s))

    def send_position(self, device: str, xyz, quat_xyzw, t_sender_s: float | None = None) -> None:
        self.send(position_bytes(device, xyz, quat_xyzw, t_sender_s))

    def drop_clients(self) -> None:
        with self._lock:
            for client in self.clients:
                client.close()
            self.clients.clear()

    def stop(self) -> None:
        """Close the listener and every client: the server went away."""
        if self._listener is not None:
            try:
                self._listener.shutdown(socket.SHUT_RDWR)  # wakes the accept thread (close alone does not)
            except OSError:
                pass
            self._listener.close()
            self._listener = None
        self.drop_clients()

    def __enter__(self) -> "LoopbackSender":
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    @property
    def url_base(self) -> str:
        return f"igtl://127.0.0.1:{self.port}"


@contextlib.contextmanager
def streaming(device: str, matrix, period_s: float = 0.01):
    """A :class:`LoopbackSender` sending ``matrix`` as ``device`` every ``period_s`` (stamped
    with ``time.time()``) once a client connects, until the ``with`` block ends; yields the sender."""
    with LoopbackSender() as sender:
        stop = threading.Event()

        def stream():
            try:
                sender.wait_for_client()
            except TimeoutError:
                return
            while not stop.is_set():
                sender.send_transform(device, matrix, t_sender_s=time.time())
                time.sleep(period_s)

        thread = threading.Thread(target=stream, daemon=True)
        thread.start()
        try:
            yield sender
        finally:
            stop.set()
            thread.join(2)
