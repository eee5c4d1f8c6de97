"""The local channel between the real-time process and the console: length-prefixed frames
on a Unix socket.

Frame layout (all integers big-endian)::

    u32 payload length | u32 header length | header (UTF-8 JSON) | array bytes...

The header is ``{"kind": str, "body": ..., "arrays": [[dtype, shape, nbytes], ...]}``; any
numpy array in ``body`` travels as raw bytes after the header and stands in the JSON as
``{"__array__": index}``, so a scene frame's point clouds cost no JSON. Frames over
:data:`MAX_FRAME_BYTES` or with a bad header are refused (:class:`ChannelError`); the
connection that sent them is closed, the process keeps running.

Kinds, real-time process → console: ``hello`` (once per connection), ``output``, ``status``,
``scene``, ``event``, ``ack``; console → real-time process: ``command``
(``{"id", "name", "args"}``), answered by one ``ack`` (``{"id", "ok", "result" | "error"}``).

:class:`ChannelServer` (the real-time side) never blocks its caller: :meth:`broadcast`
puts an encoded frame on each client's bounded queue, and each client has its own sender
thread. A client that reads slowly loses its oldest frames (counted), a dead one is
dropped; neither delays the others or the caller.
"""

from __future__ import annotations

import asyncio
import collections
import json
import logging
import os
import socket
import struct
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

log = logging.getLogger(__name__)

PROTOCOL_VERSION = 1
MAX_FRAME_BYTES = 64 * 1024 * 1024
"""Largest frame accepted, bytes (a scene frame of two 1141-beam scans is ~40 kB)."""
RECV_BYTES = 256 * 1024
"""Bytes the event-loop reader takes per wake-up (several outputs, or most of a scene)."""
CLIENT_QUEUE_FRAMES = 512
"""Frames waiting per client before the oldest are dropped (~5 s of outputs)."""
_LEN = struct.Struct(">I")


class ChannelError(Exception):
    """A frame that cannot be decoded, or a channel that cannot be used."""


# -- framing ------------------------------------------------------------------------------------


def _strip_arrays(value: Any, arrays: list[np.ndarray]) -> Any:
    if isinstance(value, np.ndarray):
        arrays.append(np.ascontiguousarray(value))
        return {"__array__": len(arrays) - 1}
    if isinstance(value, dict):
        return {k: _strip_arrays(v, arrays) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_strip_arrays(v, arrays) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def _restore_arrays(value: Any, arrays: list[np.ndarray]) -> Any:
    if isinstance(value, dict):
        if len(value) == 1 and "__array__" in value:
            index = value["__array__"]
            if not isinstance(index, int) or not 0 <= index < len(arrays):
                raise ChannelError(f"frame refers to array {index!r} it does not carry")
            return arrays[index]
        return {k: _restore_arrays(v, arrays) for k, v in value.items()}
    if isinstance(value, list):
        return [_restore_arrays(v, arrays) for v in value]
    return value


def encode_frame(kind: str, body: Any = None) -> bytes:
    """One frame (see the module docstring); ``body`` is JSON-able plus numpy arrays."""
    arrays: list[np.ndarray] = []
    stripped = _strip_arrays(body, arrays)
    header = json.dumps(
        {"kind": kind, "body": stripped,
         "arrays": [[a.dtype.str, list(a.shape), a.nbytes] for a in arrays]},
        separators=(",", ":"), allow_nan=True,
    ).encode()
    payload_len = _LEN.size + len(header) + sum(a.nbytes for a in arrays)
    if payload_len > MAX_FRAME_BYTES:
        raise ChannelError(f"{kind} frame of {payload_len} bytes is over {MAX_FRAME_BYTES}")
    return b"".join([_LEN.pack(payload_len), _LEN.pack(len(header)), header,
                     *(a.tobytes() for a in arrays)])


def decode_payload(payload: bytes) -> tuple[str, Any]:
    """``(kind, body)`` of one frame's payload (after its length prefix)."""
    try:
        (header_len,) = _LEN.unpack_from(payload, 0)
        end = _LEN.size + header_len
        if end > len(payload):
            raise ChannelError("frame header runs past the frame")
        header = json.loads(payload[_LEN.size:end])
        kind = header["kind"]
        if not isinstance(kind, str):
            raise ChannelError("frame kind is not a string")
        arrays: list[np.ndarray] = []
        offset = end
        for dtype, shape, nbytes in header.get("arrays", []):
            if offset + nbytes > len(payload):
                raise ChannelError("frame arrays run past the frame")
            dt = np.dtype(dtype)
            if dt.hasobject:
                raise ChannelError("object arrays are not accepted")
            arr = np.frombuffer(payload, dtype=dt, count=nbytes // max(dt.itemsize, 1),
                                offset=offset).reshape(shape)
            arrays.append(arr)
            offset += nbytes
        return kind, _restore_arrays(header.get("body"), arrays)
    except ChannelError:
        raise
    except (struct.error, ValueError, KeyError, TypeError) as err:
        raise ChannelError(f"bad frame: {err}") from None


def recv_frame(sock: socket.socket) -> tuple[str, Any] | None:
    """The next frame from a blocking socket; None when the peer closed the connection."""
    prefix = _recv_exactly(sock, _LEN.size)
    if prefix is None:
        return None
    (length,) = _LEN.unpack(prefix)
    if not _LEN.size <= length <= MAX_FRAME_BYTES:
        raise ChannelError(f"frame length {length} is out of bounds")
    payload = _recv_exactly(sock, length)
    if payload is None:
        return None
    return decode_payload(payload)


def take_frames(buffer: bytearray) -> list[bytes]:
    """The payloads of the complete frames at the start of ``buffer``, removed from it; a
    frame still arriving stays. Raises :class:`ChannelError` for a length out of bounds."""
    payloads: list[bytes] = []
    start = 0
    while len(buffer) - start >= _LEN.size:
        (length,) = _LEN.unpack_from(buffer, start)
        if not _LEN.size <= length <= MAX_FRAME_BYTES:
            raise ChannelError(f"frame length {length} is out of bounds")
        end = start + _LEN.size + length
        if end > len(buffer):
            break
        payloads.append(bytes(buffer[start + _LEN.size:end]))
        start = end
    del buffer[:start]
    return payloads


def _recv_exactly(sock: socket.socket, n: int) -> bytes | None:
    buf = bytearray(n)
    view = memoryview(buf)
    got = 0
    while got < n:
        k = sock.recv_into(view[got:], n - got)
        if k == 0:
            return None
        got += k
    return bytes(buf)


# -- the real-time side -------------------------------------------------------------------------


class _Client:
    """One connected console: a bounded queue of encoded frames and a sender thread."""

    def __init__(self, server: "ChannelServer", sock: socket.socket, number: int) -> None:
        self.server = server
        self.sock = sock
        self.number = number
        self.dropped = 0
        self.sent = 0
        self._queue: collections.deque[bytes] = collections.deque()
        self._cond = threading.Condition()
        self._closed = False
        self._sender = threading.Thread(target=self._send_loop, name=f"channel-send-{number}",
                                        daemon=True)
        self._reader = threading.Thread(target=self._read_loop, name=f"channel-read-{number}",
                                        daemon=True)

    def start(self) -> None:
        self._sender.start()
        self._reader.start()

    def put(self, frame: bytes) -> None:
        with self._cond:
            if self._closed:
                return
            if len(self._queue) >= CLIENT_QUEUE_FRAMES:
                self._queue.popleft()
                self.dropped += 1
            self._queue.append(frame)
            self._cond.notify()

    def close(self) -> None:
        with self._cond:
            if self._closed:
                return
            self._closed = True
            self._cond.notify_all()
        try:
            self.sock.shutdown(socket.SHUT_RDWR)
        except OSError:
            pass
        self.sock.close()
        self.server._forget(self)

    def _send_loop(self) -> None:
        try:
            while True:
                with self._cond:
                    while not self._queue and not self._closed:
                        self._cond.wait()
                    if self._closed:
                        return
                    frames = list(self._queue)
                    self._queue.clear()
                self.sock.sendall(b"".join(frames))
                self.sent += len(frames)
        except OSError:
            pass
        finally:
            self.close()

    def _read_loop(self) -> None:
        try:
            while True:
                frame = recv_frame(self.sock)
                if frame is None:
                    return
                self.server._received(self, *frame)
        except (OSError, ChannelError) as err:
            if not self._closed:
                log.warning("channel client %d: %s; closing it", self.number, err)
        finally:
            self.close()


class ChannelServer:
    """Serves the channel on a Unix socket (mode 0600) to any number of consoles.

    Args:
        path: The socket file (an existing one is replaced: the caller holds the lock that
            says no other server is alive).
        on_command: ``fn(reply, body)`` for each ``command`` frame, on that client's reader
            thread; ``reply(kind, body)`` sends to that client only.
        hello: ``fn() -> dict``, the body of the ``hello`` frame each new client gets first.
    """

    def __init__(
        self,
        path: str | Path,
        *,
        on_command: Callable[[Callable[[str, Any], None], Any], None],
        hello: Callable[[], dict[str, Any]],
    ) -> None:
        self.path = Path(path)
        self.on_command = on_command
        self.hello = hello
        self._clients: list[_Client] = []
        self._lock = threading.Lock()
        self._count = 0
        self._closed = False
        self.path.unlink(missing_ok=True)
        self._sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        old_umask = os.umask(0o177)  # the socket file is born 0600: only this user connects
        try:
            self._sock.bind(str(self.path))
        finally:
            os.umask(old_umask)
        os.chmod(self.path, 0o600)
        self._sock.listen(16)
        self._thread = threading.Thread(target=self._accept_loop, name="channel-accept",
                                        daemon=True)
        self._thread.start()

    @property
    def clients(self) -> int:
        with self._lock:
            return len(self._clients)

    def broadcast(self, frame: bytes) -> None:
        """Queue an encoded frame for every client (never blocks)."""
        with self._lock:
            clients = list(self._clients)
        for client in clients:
            client.put(frame)

    def dropped(self) -> int:
        with self._lock:
            return sum(c.dropped for c in self._clients)

    def close(self) -> None:
        self._closed = True
        try:
            self._sock.close()
        finally:
            with self._lock:
                clients = list(self._clients)
            for c in clients:
                c.close()
            self.path.unlink(missing_ok=True)

    def _accept_loop(self) -> None:
        while not self._closed:
            try:
                sock, _ = self._sock.accept()
            except OSError:
                return
            with self._lock:
                self._count += 1
                client = _Client(self, sock, self._count)
                self._clients.append(client)
            try:
                client.put(encode_frame("hello", self.hello()))
            except Exception:  # noqa: BLE001 - a hello that fails must not stop accepting
                log.exception("channel hello failed")
            client.start()

    def _received(self, client: _Client, kind: str, body: Any) -> None:
        if kind != "command":
            log.warning("channel client %d sent a %r frame; ignored", client.number, kind)
            return

        def reply(reply_kind: str, reply_body: Any) -> None:
            client.put(encode_frame(reply_kind, reply_body))

        self.on_command(reply, body)

    def _forget(self, client: _Client) -> None:
        with self._lock:
            if client in self._clients:
                self._clients.remove(client)


# -- the console side ---------------------------------------------------------------------------


def running_loop() -> asyncio.AbstractEventLoop | None:
    """The event loop running on this thread, if any."""
    try:
        return asyncio.get_running_loop()
    except RuntimeError:
        return None


class ChannelClient:
    """A connection to the real-time process: every frame goes to ``on_frame(kind, body)``;
    ``on_close()`` is called once when the connection ends (the peer died or closed it),
    within the time the kernel takes to close a dead process's sockets.

    Args:
        path: The real-time process's socket.
        on_frame: Called for each frame: on a reader thread of its own, or with ``loop`` on
            that event loop's thread.
        on_close: Called once when the connection has ended (the same thread).
        connect_timeout_s: How long connecting may take.
        loop: Read on this running event loop instead of a thread. The console reads the
            outputs on the loop that sends the stream: one thread wakes per output and
            takes the GIL once, where a reader thread handing over to the loop made two,
            each queued behind whatever else holds the GIL. ``on_frame`` must not block.
    """

    def __init__(
        self,
        path: str | Path,
        *,
        on_frame: Callable[[str, Any], None],
        on_close: Callable[[], None],
        connect_timeout_s: float = 1.0,
        loop: asyncio.AbstractEventLoop | None = None,
    ) -> None:
        self.path = Path(path)
        self.on_frame = on_frame
        self.on_close = on_close
        self._sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        self._sock.settimeout(connect_timeout_s)
        try:
            self._sock.connect(str(self.path))
        except OSError:
            self._sock.close()
            raise
        self._sock.settimeout(None)  # blocking sends; the loop reads with MSG_DONTWAIT
        self._send_lock = threading.Lock()
        self._closed = False
        self._loop = loop
        self._ended = threading.Event()
        self._buffer = bytearray()
        self._thread: threading.Thread | None = None
        if loop is None:
            self._thread = threading.Thread(target=self._read_loop, name="channel-client",
                                            daemon=True)
            self._thread.start()
        else:
            self._fd = self._sock.fileno()
            loop.call_soon_threadsafe(loop.add_reader, self._fd, self._on_readable)

    def send(self, kind: str, body: Any) -> None:
        frame = encode_frame(kind, body)
        with self._send_lock:
            self._sock.sendall(frame)

    def close(self) -> None:
        self._closed = True
        try:
            self._sock.shutdown(socket.SHUT_RDWR)
        except OSError:
            pass
        if self._loop is None:
            self._sock.close()
            if self._thread is not threading.current_thread():
                self._thread.join(2.0)
            return
        # The loop sees the end of the stream, stops reading and closes the socket; only
        # its thread touches the registration. A loop that no longer runs cannot.
        if not self._on_loop_thread() and not self._ended.wait(2.0):
            try:
                self._loop.call_soon_threadsafe(self._loop.remove_reader, self._fd)
            except RuntimeError:  # the loop is closed
                pass
            self._sock.close()

    # -- reading on a thread -------------------------------------------------------------------
    def _read_loop(self) -> None:
        try:
            while True:
                frame = recv_frame(self._sock)
                if frame is None:
                    return
                self._deliver(*frame)
        except (OSError, ChannelError) as err:
            if not self._closed:
                log.warning("channel: %s", err)
        finally:
            self.on_close()

    # -- reading on the event loop ---------------------------------------------------------------
    def _on_loop_thread(self) -> bool:
        return running_loop() is self._loop

    def _on_readable(self) -> None:
        try:
            data = self._sock.recv(RECV_BYTES, socket.MSG_DONTWAIT)
        except (BlockingIOError, InterruptedError):
            return
        except OSError as err:
            self._end(err)
            return
        if not data:
            self._end(None)
            return
        self._buffer += data
        try:
            payloads = take_frames(self._buffer)
            for payload in payloads:
                self._deliver(*decode_payload(payload))
        except ChannelError as err:
            self._end(err)

    def _end(self, err: Exception | None) -> None:
        if self._ended.is_set():
            return
        self._loop.remove_reader(self._fd)  # type: ignore[union-attr]
        self._sock.close()
        if err is not None and not self._closed:
            log.warning("channel: %s", err)
        self._ended.set()
        self.on_close()

    def _deliver(self, kind: str, body: Any) -> None:
        try:
            self.on_frame(kind, body)
        except Exception:  # noqa: BLE001 - a listener bug must not cut the link
            log.exception("channel frame handler failed on %s", kind)
