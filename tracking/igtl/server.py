"""An OpenIGTLink server: every message to every connected client, and no client can stall the sender.

``IgtlServer("127.0.0.1", 18944)`` listens at once (3D Slicer's OpenIGTLinkIF connects to it as
a *client*, host ``localhost``, port 18944); :meth:`IgtlServer.send` hands one packed message
to every client connected at that moment, so a client that connects mid-stream gets the next
one. OpenIGTLink has no authentication: the default host is loopback, and :attr:`loopback`
says when the caller asked for more (the caller warns).

Why not ``pyigtl.OpenIGTLinkServer`` (0.3.4): it serves one client from one shared queue.

Design: ``send()`` writes each client at once, from the caller's thread, with a non-blocking
``send`` (a TRANSFORM is ~106 bytes: the kernel takes it whole unless the client stopped
reading); one selector thread does the rest (accept, read, and the writes that could not be
done at once). A client whose socket buffer is full, or that already has bytes waiting, gets
the message appended to its bounded deque instead, and the thread writes it when the
selector says the socket is writable. So ``send()`` never blocks and costs one syscall per
client, and the message is written when ``send()`` returns, without the wake-up of another
thread (which, under the GIL, measured slower: p50 0.48 ms send -> client against 0.26 ms,
``benchmarks/RESULTS.md``). The thread count is one whatever the clients (a thread per client
would be created and joined on every connect and disconnect). Each client's deque holds at
most ``queue_messages``; when it is full its oldest message is dropped and counted for that
client. A client that never reads fills its kernel socket buffer (``send_buffer_bytes``,
bounded so that a stalled client is not handed minutes of stale poses when it resumes), then
its deque fills and drops, and nobody else waits. A message is written whole or its
remainder is kept for the next write, so a client's stream never has a cut message in it;
``send()`` writes a client itself only when nothing of it is pending or queued, so the order
holds. Client sockets have TCP_NODELAY (one small message per reading must not wait for the
next).

What clients send (Slicer sends ``GET_``/``STT_``/``STATUS`` messages, a stray program
anything) is read and discarded: framed by :class:`~arreg.tracking.igtl.wire.MessageReader`,
so well-formed messages (``ignored_messages``) and garbage (``ignored_bytes``) are counted
apart, and the client keeps its stream either way.
"""
from __future__ import annotations

import collections
import errno
import ipaddress
import logging
import math
import selectors
import socket
import threading
from collections.abc import Sequence

import numpy as np

from arreg.calib.errors import InputError
from arreg.tracking.igtl.url import DEFAULT_HOST, DEFAULT_PORT, DEVICE_NAME_BYTES
from arreg.tracking.igtl.wire import RESYNC_MAX_BODY_BYTES, MessageReader, pack_message

log = logging.getLogger(__name__)

DEFAULT_QUEUE_MESSAGES = 256
#: each client socket's kernel send buffer (Linux doubles it): ~600 TRANSFORMs, 3 s at 200/s.
#: Left to autotuning it grows to 4 MiB, minutes of stale poses queued for a client that stalls
#: before its own queue starts dropping the oldest.
SEND_BUFFER_BYTES = 1 << 16
RECV_BYTES = 1 << 16
WRITE_BATCH = 64  # queued messages joined into one write when a client lags
LISTEN_BACKLOG = 16
CLOSE_JOIN_S = 5.0
IN_USE = "address already in use (another server, e.g. PlusServer or Slicer?)"


def transform_message(device: str, matrix_mm, t_sender_s: float | None) -> bytes:
    """One TRANSFORM message: ``matrix_mm`` a 4x4 (translation in millimetres, OpenIGTLink's
    convention), header timestamp ``t_sender_s`` (seconds since 1970 UTC; None or NaN: 0, "not
    set"). A device name longer than OpenIGTLink's 20-byte field, or not ASCII, is an
    :class:`InputError`."""
    try:
        size = len(device.encode("ascii"))
    except UnicodeEncodeError:
        raise InputError(device, None, "the device name must be ASCII (OpenIGTLink's char[20] field)") from None
    if size > DEVICE_NAME_BYTES:
        raise InputError(device, None, f"device name is {size} bytes; OpenIGTLink's field holds {DEVICE_NAME_BYTES}")
    m = np.asarray(matrix_mm, dtype=float)
    if m.shape != (4, 4):
        raise ValueError(f"a TRANSFORM needs a 4x4 matrix, got shape {m.shape}")
    # R11 R21 R31 R12 R22 R32 R13 R23 R33 TX TY TZ: the upper 3x4, column by column
    content = m[:3, :4].T.astype(">f4").tobytes()
    stamp = None if t_sender_s is None or math.isnan(t_sender_s) else t_sender_s
    return pack_message("TRANSFORM", device, content, stamp)


def _listen(host: str, port: int) -> socket.socket:
    """A non-blocking listening socket on ``host:port``; InputError naming ``host:port``."""
    where = f"{host}:{port}"
    try:
        family, type_, proto, _, sockaddr = socket.getaddrinfo(host, port, 0, socket.SOCK_STREAM, 0,
                                                               socket.AI_PASSIVE)[0]
    except (socket.gaierror, UnicodeError) as e:
        raise InputError(where, None, f"cannot resolve the host ({getattr(e, 'strerror', None) or e})") from None
    sock = socket.socket(family, type_, proto)
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # a restart binds past TIME_WAIT
        sock.bind(sockaddr)
        sock.listen(LISTEN_BACKLOG)
        sock.setblocking(False)
    except OSError as e:
        sock.close()
        if e.errno == errno.EADDRINUSE:
            raise InputError(where, None, IN_USE) from None
        raise InputError(where, None, f"cannot listen ({(e.strerror or str(e)).lower()})") from None
    return sock


def _is_loopback(bound_host: str) -> bool:
    try:
        return ipaddress.ip_address(bound_host.split("%")[0]).is_loopback
    except ValueError:
        return False


class _Client:
    __slots__ = ("sock", "queue", "pending", "pending_count", "waiting_write", "failed", "reader", "dropped")

    def __init__(self, sock: socket.socket):
        self.sock = sock
        self.queue: collections.deque[bytes] = collections.deque()
        self.pending: memoryview | None = None  # the unwritten rest of the current write
        self.pending_count = 0  # the messages in it
        self.waiting_write = False  # the socket buffer is full: wait for the selector
        self.failed = False  # a write failed: the server thread drops it
        self.reader = MessageReader(max_body_bytes=RESYNC_MAX_BODY_BYTES)  # requests are small
        self.dropped = 0


class IgtlServer:
    """Listen on ``host:port`` (0: any free port) and send every message to every client.

    Parameters
    ----------
    host : the address to listen on (default loopback; ``0.0.0.0`` is every interface).
    port : TCP port (default 18944, OpenIGTLink's); 0 picks a free one, see :attr:`port`.
    queue_messages : the messages a client may lag behind before its oldest are dropped.
    send_buffer_bytes : each client socket's SO_SNDBUF (None: the system's autotuning).

    The port in use is an :class:`InputError` naming ``host:port``. Use it as a context
    manager, or call :meth:`close`.
    """

    def __init__(self, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT,
                 queue_messages: int = DEFAULT_QUEUE_MESSAGES, send_buffer_bytes: int | None = SEND_BUFFER_BYTES):
        if queue_messages < 1:
            raise ValueError(f"queue_messages must be at least 1, got {queue_messages}")
        self.host = host
        self.queue_messages = int(queue_messages)
        self.send_buffer_bytes = send_buffer_bytes
        self._listener = _listen(host, port)
        bound = self._listener.getsockname()
        self.port: int = int(bound[1])
        self.address: str = f"[{host}]:{self.port}" if ":" in host else f"{host}:{self.port}"
        self.loopback: bool = _is_loopback(bound[0])
        self._lock = threading.Lock()
        self._changed = threading.Condition(self._lock)  # a client came or went
        self._clients: list[_Client] = []
        self._closed = False
        self._wake_due = False
        self._wake_r, self._wake_w = socket.socketpair()
        self._wake_r.setblocking(False)
        self._wake_w.setblocking(False)
        self._counts = dict(connections=0, disconnections=0, sent=0, deferred=0, ignored_messages=0)
        self._gone = dict(dropped=0, ignored_bytes=0)  # what clients that left had counted
        self._thread = threading.Thread(target=self._run, name=f"igtl server {self.address}", daemon=True)
        self._thread.start()

    # --- the caller's side ---------------------------------------------------------------

    def send(self, data: bytes) -> None:
        """``data`` (one packed message) to every connected client; never blocks. After
        :meth:`close` it does nothing. See :meth:`send_all`."""
        self.send_all((data,))

    def send_all(self, messages: Sequence[bytes]) -> None:
        """Each of ``messages`` (packed messages, in order) to every connected client; never
        blocks. After :meth:`close` it does nothing.

        A client with nothing queued is written here, at once, all messages in one non-blocking
        send (one system call and one wake-up of the client per reading, not per message); one
        whose socket buffer is full, or that already has messages waiting, gets them queued for
        the server thread (its oldest dropped, one message at a time, when the queue is full)."""
        with self._lock:
            if self._closed or not self._clients:
                return
            data = messages[0] if len(messages) == 1 else b"".join(messages)
            wake = False
            for client in self._clients:
                if client.failed:
                    continue
                if client.pending is None and not client.queue:
                    try:
                        written = client.sock.send(data)
                    except BlockingIOError:
                        written = 0
                    except OSError:  # it went away: the server thread drops it
                        client.failed = wake = True
                        continue
                    if written == len(data):
                        self._counts["sent"] += len(messages)
                        continue
                    client.pending, client.pending_count = memoryview(data)[written:], len(messages)
                    self._counts["deferred"] += len(messages)
                    wake = True
                    continue
                q = client.queue
                for message in messages:
                    if len(q) >= self.queue_messages:
                        q.popleft()
                        client.dropped += 1
                    q.append(message)
                self._counts["deferred"] += len(messages)
                wake = wake or not client.waiting_write
            if wake and not self._wake_due:
                self._wake_due = True
                self._wake()

    def stats(self) -> dict:
        """Clients now, connections and disconnections ever, messages written (``sent``, one per
        client), ``deferred`` (queued for the server thread instead of written in ``send()``),
        dropped (all clients), what clients sent: well-formed messages and garbage bytes."""
        with self._lock:
            return {"clients": len(self._clients), **self._counts,
                    "dropped": self._gone["dropped"] + sum(c.dropped for c in self._clients),
                    "ignored_bytes": self._gone["ignored_bytes"] + sum(c.reader.garbage_bytes for c in self._clients)}

    def wait_for_clients(self, count: int = 1, timeout_s: float | None = None) -> bool:
        """Wait until at least ``count`` clients are connected; False on timeout or close."""
        with self._changed:
            return self._changed.wait_for(lambda: self._closed or len(self._clients) >= count, timeout_s) \
                and not self._closed

    def close(self) -> None:
        """Close every client and the listener (idempotent)."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
            self._changed.notify_all()
            self._wake()
        if self._thread is not threading.current_thread():
            self._thread.join(timeout=CLOSE_JOIN_S)

    def __enter__(self) -> "IgtlServer":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _wake(self) -> None:
        try:
            self._wake_w.send(b"\0")
        except (BlockingIOError, OSError):  # full: the thread is due to wake anyway; closed: it is gone
            pass

    # --- the selector thread -------------------------------------------------------------

    def _run(self) -> None:
        sel = selectors.DefaultSelector()
        sel.register(self._listener, selectors.EVENT_READ, None)
        sel.register(self._wake_r, selectors.EVENT_READ, self._wake_r)
        try:
            while not self._closed:
                for key, events in sel.select():
                    data = key.data
                    if data is None:
                        self._accept(sel)
                    elif data is self._wake_r:
                        self._drain_wake()
                    else:
                        if events & selectors.EVENT_READ and not self._read(sel, data):
                            continue
                        if events & selectors.EVENT_WRITE:
                            with self._lock:
                                data.waiting_write = False
                            sel.modify(data.sock, selectors.EVENT_READ, data)
                if self._closed:
                    break
                for client in list(self._clients):
                    if client.failed:
                        self._drop(sel, client)
                    elif (client.queue or client.pending is not None) and not client.waiting_write:
                        self._flush(sel, client)
        except Exception:  # never expected; say so rather than die silently
            log.exception("OpenIGTLink server %s failed", self.address)
        finally:
            with self._lock:
                self._closed = True
                clients, self._clients = self._clients, []
                self._changed.notify_all()
            for client in clients:
                client.sock.close()
            sel.close()
            for sock in (self._listener, self._wake_r, self._wake_w):
                sock.close()

    def _drain_wake(self) -> None:
        try:
            while self._wake_r.recv(4096):
                pass
        except BlockingIOError:
            pass
        with self._lock:
            self._wake_due = False

    def _accept(self, sel: selectors.BaseSelector) -> None:
        while True:
            try:
                sock, _ = self._listener.accept()
            except BlockingIOError:
                return
            except OSError as e:  # e.g. out of file descriptors: refuse this one, keep serving
                log.warning("OpenIGTLink server %s: accept failed: %s", self.address, e)
                return
            sock.setblocking(False)
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            if self.send_buffer_bytes is not None:
                sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, self.send_buffer_bytes)
            client = _Client(sock)
            sel.register(sock, selectors.EVENT_READ, client)
            with self._lock:
                self._clients.append(client)
                self._counts["connections"] += 1
                self._changed.notify_all()

    def _read(self, sel: selectors.BaseSelector, client: _Client) -> bool:
        """Read and discard what the client sent; False when it hung up (and was dropped)."""
        try:
            data = client.sock.recv(RECV_BYTES)
        except BlockingIOError:
            return True
        except OSError:
            data = b""
        if not data:
            self._drop(sel, client)
            return False
        messages = client.reader.feed(data)
        if messages:
            with self._lock:
                self._counts["ignored_messages"] += len(messages)
        return True

    def _flush(self, sel: selectors.BaseSelector, client: _Client) -> None:
        """Write the client's queue until it is empty or its socket buffer is full. ``pending``
        is set and cleared under the lock: ``send()`` writes a client itself only when nothing
        is pending or queued, so the stream's order holds."""
        while True:
            with self._lock:
                if client.pending is None:
                    n = min(len(client.queue), WRITE_BATCH)
                    if n == 0:
                        return
                    chunk = [client.queue.popleft() for _ in range(n)]
                    client.pending = memoryview(chunk[0] if n == 1 else b"".join(chunk))
                    client.pending_count = n
                pending = client.pending
            try:
                written = client.sock.send(pending)
            except BlockingIOError:
                written = 0
            except OSError:  # the client went away; its read side says so too
                self._drop(sel, client)
                return
            with self._lock:
                if written == len(pending):
                    client.pending = None
                    self._counts["sent"] += client.pending_count
                    continue
                client.pending = pending[written:]
                client.waiting_write = True
            sel.modify(client.sock, selectors.EVENT_READ | selectors.EVENT_WRITE, client)
            return

    def _drop(self, sel: selectors.BaseSelector, client: _Client) -> None:
        sel.unregister(client.sock)
        with self._lock:  # then send() no longer sees it
            self._clients.remove(client)
            self._counts["disconnections"] += 1
            self._gone["dropped"] += client.dropped
            self._gone["ignored_bytes"] += client.reader.garbage_bytes
            self._changed.notify_all()
        client.sock.close()
