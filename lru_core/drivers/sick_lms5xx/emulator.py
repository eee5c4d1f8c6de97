"""A SICK LMS5xx on 127.0.0.1: answers the SOPAS start-up sequence and streams LMDscandata.

For tests and ``lru run --simulate``: a real TCP server in background threads (one accept
thread, one thread per connection) that speaks CoLa-A and CoLa-B — each answer in the dialect
of its request — and streams ``sSN LMDscandata`` at the scan rate from any scan source (an
iterable of :class:`LaserScan`, e.g. the simulator or a recording, or a callable
``index → LaserScan``).

Behaviour modelled on the real LMS511: login levels (parameter writes and ``LMCstartmeas``
need level ≥ 3, else ``sFA``), ``STlms`` moving from idle (3) to measuring (7)
``ready_delay_s`` after ``LMCstartmeas``, ``Run`` logging out, the first scan of a measurement
carrying device status ``01 00``, ``sFA`` for unknown names, device µs counters that run from a
configurable start (so tests can cross the 2³² wrap), and answers with the trailing spaces the
real device sends (``sWA LMPoutputRange ``).

Faults for tests: :meth:`SickEmulator.drop_connections`, :meth:`SickEmulator.stall`,
:meth:`SickEmulator.inject_garbage`, and ``segment_size`` to split every telegram into small
TCP writes.
"""

from __future__ import annotations

import logging
import socket
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field

from ...closing import StoppedOnExit
from ...types import LaserScan
from .protocol import (
    STLMS_MEASURING,
    Dialect,
    Frame,
    FrameSplitter,
    Telegram,
    TelegramError,
    build_lmdscandata,
    encode_error,
    encode_telegram,
    parse_telegram,
)

log = logging.getLogger(__name__)

ScanSource = Iterable[object] | Callable[[int], LaserScan]
"""Scans for the emulator: any iterable (non-scan samples are skipped) or ``index → scan``."""

_ERR_ACCESS_METHOD = 1
_ERR_UNKNOWN_METHOD = 2
_ERR_UNKNOWN_VARIABLE = 3
_ERR_WRITE_ACCESS = 10
_ERR_UNKNOWN_COMMAND = 12
_ERR_UNKNOWN_EVENT = 15
_KNOWN_PASSWORDS = {2: 0xB21ACE26, 3: 0xF4724744, 4: 0x81BE23AA}


@dataclass
class RequestRecord:
    """One request the emulator received."""

    t: float
    """Emulator clock at receipt, s."""
    dialect: Dialect
    command: str
    """``"<type> <name>"``, e.g. ``"sMN LMCstartmeas"``."""
    body: bytes = field(repr=False, default=b"")


class SickEmulator(StoppedOnExit):
    """Emulated LMS5xx server. ``start()`` binds an ephemeral port (see :attr:`port`)."""

    def __init__(
        self,
        scans: ScanSource,
        *,
        host: str = "127.0.0.1",
        port: int = 0,
        scan_rate_hz: float | None = None,
        loop: bool = True,
        serial_number: int = 18110550,
        ready_delay_s: float = 0.05,
        device_clock_start_us: int = 1_387_959_194,
        processing_delay_us: int = 19_000,
        segment_size: int | None = None,
        scanner: str | None = None,
        clock: Callable[[], float] = time.monotonic,
        first_beam_on_clock: Callable[[LaserScan], float] | None = None,
    ) -> None:
        """``scan_rate_hz`` overrides the rate (default: set by ``mLMPsetscancfg``, else the
        scans' own); ``loop`` restarts a finite iterable (a list or recording) at its end;
        ``scanner`` keeps only that scanner's scans of a mixed source (IMU samples and other
        sample types are always skipped).

        ``first_beam_on_clock`` gives a scan's first-beam instant on ``clock``, for a source
        tied to that clock (the simulated live feed). The device counters then follow the
        scan itself, as a real scanner's do, so a send that comes late (a starved thread)
        reaches the client as delay. Without it they follow the emulator's send schedule, as
        fits a recording looped at the scan rate."""
        self._source = scans
        self.first_beam_on_clock = first_beam_on_clock
        self.scanner = scanner
        self._iter: Iterator[LaserScan] | None = None
        self.host = host
        self._requested_port = port
        self.scan_rate_override = scan_rate_hz
        self.loop = loop
        self.serial_number = serial_number
        self.ready_delay_s = ready_delay_s
        self.device_clock_start_us = device_clock_start_us
        self.processing_delay_us = processing_delay_us
        self.segment_size = segment_size
        self._clock = clock
        self._t0 = clock()
        self._lock = threading.Lock()
        self._server: socket.socket | None = None
        self._threads: list[threading.Thread] = []
        self._conns: list[socket.socket] = []
        self._stop = threading.Event()
        self._stalled = threading.Event()
        self._garbage: list[bytes] = []
        self.requests: list[RequestRecord] = []
        """Every request received, in order."""
        self.connections = 0
        """Connections accepted so far."""
        self.scans_sent = 0
        """LMDscandata telegrams sent so far (all connections)."""
        self.contamination = 0
        """LCMstate answer: 0 ok, 1 warning, 2 error, 3 fatal."""
        self.device_status: tuple[int, int] = (0, 0)
        """Status bytes of scans after the first one of a measurement."""
        self.cola_setting = 1
        """Last ``sWN EIHstCola`` value (0 CoLa-A, 1 CoLa-B); answers follow the request."""
        self._configured_rate: float | None = None
        self._measuring_since: float | None = None
        self._first_scan_pending = True
        self._scan_index = 0

    # -- lifecycle -----------------------------------------------------------------------
    def start(self) -> "SickEmulator":
        srv = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        srv.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        srv.bind((self.host, self._requested_port))
        srv.listen(4)
        srv.settimeout(0.05)
        self._server = srv
        t = threading.Thread(target=self._accept_loop, name="sick-emulator-accept", daemon=True)
        t.start()
        self._threads.append(t)
        return self

    def stop(self) -> None:
        self._stop.set()
        self.drop_connections()
        if self._server is not None:
            self._server.close()
        for t in self._threads:
            t.join(2.0)

    @property
    def port(self) -> int:
        """The bound TCP port."""
        if self._server is None:
            raise RuntimeError("emulator not started")
        return int(self._server.getsockname()[1])

    # -- fault injection -----------------------------------------------------------------
    def drop_connections(self) -> None:
        """Close every client connection at once (like an unplugged cable, but with FIN)."""
        with self._lock:
            conns, self._conns = self._conns, []
        for c in conns:
            try:
                c.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass
            c.close()

    def stall(self, stalled: bool = True) -> None:
        """Stop (or resume) sending scans while keeping connections open and answering."""
        if stalled:
            self._stalled.set()
        else:
            self._stalled.clear()

    def inject_garbage(self, data: bytes) -> None:
        """Send ``data`` on every connection before the next telegram."""
        with self._lock:
            self._garbage.append(bytes(data))

    def request_names(self) -> list[str]:
        """``"<type> <name>"`` of every request so far."""
        with self._lock:
            return [r.command for r in self.requests]

    # -- internals -----------------------------------------------------------------------
    def _device_us(self, at: float | None = None) -> int:
        t = self._clock() if at is None else at
        return (self.device_clock_start_us + int((t - self._t0) * 1e6)) % (1 << 32)

    def _scan_rate(self, scan: LaserScan | None = None) -> float:
        if self.scan_rate_override is not None:
            return self.scan_rate_override
        if self._configured_rate is not None:
            return self._configured_rate
        return scan.scan_rate_hz if scan is not None else 25.0

    @classmethod
    def from_recording(cls, path: str, scanner: str, **kwargs: object) -> "SickEmulator":
        """An emulator that loops over one scanner's scans of a v1 recording."""
        from ...recording import RecordingReader

        scans = [
            s for s in RecordingReader(path).iter_samples()
            if isinstance(s, LaserScan) and s.scanner == scanner
        ]
        if not scans:
            raise ValueError(f"recording {path} has no scans from {scanner!r}")
        return cls(scans, **kwargs)  # type: ignore[arg-type]

    def _next_scan(self) -> LaserScan | None:
        for _ in range(100_000):
            sample = self._next_sample()
            if sample is None:
                return None
            if isinstance(sample, LaserScan) and self.scanner in (None, sample.scanner):
                return sample
        return None

    def _next_sample(self) -> object | None:
        src = self._source
        if callable(src):
            scan = src(self._scan_index)
        else:
            if self._iter is None:
                self._iter = iter(src)
            try:
                scan = next(self._iter)
            except StopIteration:
                restartable = iter(src) is not src  # a list or recording, not a generator
                if not (self.loop and restartable):
                    return None
                self._iter = iter(src)
                try:
                    scan = next(self._iter)
                except StopIteration:
                    return None
        self._scan_index += 1
        return scan

    def _accept_loop(self) -> None:
        assert self._server is not None
        while not self._stop.is_set():
            try:
                conn, _ = self._server.accept()
            except socket.timeout:
                continue
            except OSError:
                break
            conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            with self._lock:
                self._conns.append(conn)
                self.connections += 1
            t = threading.Thread(
                target=self._serve, args=(conn,), name="sick-emulator-conn", daemon=True
            )
            t.start()
            self._threads.append(t)

    def _send(self, conn: socket.socket, data: bytes) -> None:
        with self._lock:
            garbage, self._garbage = self._garbage, []
        data = b"".join(garbage) + data
        if self.segment_size:
            for i in range(0, len(data), self.segment_size):
                conn.sendall(data[i : i + self.segment_size])
                time.sleep(0)  # give the peer a chance to read a short segment
        else:
            conn.sendall(data)

    def _serve(self, conn: socket.socket) -> None:
        splitter = FrameSplitter()
        session = _Session()
        next_scan_t = self._clock()
        try:
            while not self._stop.is_set():
                timeout = 0.05
                if session.streaming and not self._stalled.is_set():
                    timeout = max(0.0, min(timeout, next_scan_t - self._clock()))
                conn.settimeout(timeout if timeout > 0 else 1e-4)
                try:
                    data = conn.recv(65536)
                    if not data:
                        break
                    for frame in splitter.feed(data):
                        self._handle(conn, session, frame)
                except socket.timeout:
                    pass
                if not session.streaming or self._stalled.is_set():
                    next_scan_t = self._clock()  # the schedule starts when streaming does
                elif self._clock() >= next_scan_t:
                    # The device stamps scans on its own schedule; a late send (a busy host)
                    # only adds delay, like a network would.
                    period = self._stream_one(conn, session, next_scan_t)
                    if period is None:
                        session.streaming = False
                    else:
                        next_scan_t += period
                        if next_scan_t < self._clock() - 0.5:
                            next_scan_t = self._clock()  # far behind (stalled): skip ahead
        except OSError:
            pass
        finally:
            with self._lock:
                if conn in self._conns:
                    self._conns.remove(conn)
            try:
                conn.close()
            except OSError:
                pass

    def _stream_one(
        self, conn: socket.socket, session: "_Session", scheduled_t: float
    ) -> float | None:
        scan = self._next_scan()
        if scan is None:
            return None
        rate = self._scan_rate(scan)
        duration_us = int(scan.duration * 1e6 * scan.scan_rate_hz / rate)
        if self.first_beam_on_clock is not None:
            start_us = self._device_us(self.first_beam_on_clock(scan))
            tx_us = (start_us + duration_us + self.processing_delay_us) % (1 << 32)
        else:
            tx_us = self._device_us(scheduled_t)
            start_us = tx_us - duration_us - self.processing_delay_us
        status = (1, 0) if self._first_scan_pending else self.device_status
        self._first_scan_pending = False
        if abs(scan.scan_rate_hz - rate) > 1e-9:
            scan = LaserScan(scan.t, scan.scanner, scan.start_angle_rad, scan.step_rad, rate,
                             scan.ranges, scan.rssi)
        data = build_lmdscandata(
            scan,
            telegram_counter=self.scans_sent + 1,
            scan_counter=self.scans_sent + 1,
            time_since_startup_us=start_us,
            time_of_transmission_us=tx_us,
            dialect=session.stream_dialect,
            serial_number=self.serial_number,
            device_status=status,
        )
        self._send(conn, data)
        with self._lock:
            self.scans_sent += 1
        return 1.0 / rate

    def _handle(self, conn: socket.socket, session: "_Session", frame: Frame) -> None:
        d = frame.dialect
        try:
            tel = parse_telegram(frame)
        except TelegramError:
            self._send(conn, encode_error(_ERR_UNKNOWN_COMMAND, d))
            return
        with self._lock:
            record = RequestRecord(self._clock(), d, f"{tel.command_type} {tel.name}", tel.body)
            self.requests.append(record)
        try:
            answer = self._answer(session, tel)
        except TelegramError:
            answer = encode_error(5, d)  # INVALID_DATA
        self._send(conn, answer)

    def _answer(self, s: "_Session", tel: Telegram) -> bytes:
        d = tel.dialect
        ctype, name = tel.command_type, tel.name

        def ok(answer_type: str, params: tuple = (), trailing: bool = False) -> bytes:
            return encode_telegram(answer_type, name, params, d, trailing_space=trailing)

        if ctype == "sMN":
            if name == "SetAccessMode":
                level, password = tel.values(["i8", "u32"])
                s.level = int(level) if _KNOWN_PASSWORDS.get(int(level)) == password else 0
                return ok("sAN", (("u8", int(s.level > 0)),))
            if name == "mLMPsetscancfg":
                if s.level < 3:
                    return encode_error(_ERR_ACCESS_METHOD, d)
                freq, sectors, res, start, stop = tel.values(["u32", "i16", "u32", "i32", "i32"])
                status = 0 if int(freq) in (2500, 3500, 5000, 7500, 10000) else 1
                if status == 0:
                    self._configured_rate = int(freq) / 100.0
                return ok("sAN", (("u8", status), ("u32", freq), ("i16", sectors), ("u32", res),
                                  ("i32", start), ("i32", stop)))
            if name == "LMCstartmeas":
                if s.level < 3:
                    return encode_error(_ERR_ACCESS_METHOD, d)
                if self._measuring_since is None:
                    self._measuring_since = self._clock()
                    self._first_scan_pending = True
                return ok("sAN", (("u8", 0),))
            if name == "LMCstopmeas":
                self._measuring_since = None
                s.streaming = False
                return ok("sAN", (("u8", 0),))
            if name == "Run":
                s.level = 0
                return ok("sAN", (("u8", 1),))
            if name == "mEEwriteall":
                return ok("sAN", (("u8", 1),))
            return encode_error(_ERR_UNKNOWN_METHOD, d)
        if ctype == "sRN":
            if name == "STlms":
                return ok("sRA", (("u16", self._device_state()), ("u8", 0), ("s16", "00:00:00"),
                                  ("s16", "01.01.1970"), ("u16", 0), ("u16", 0), ("u16", 0)))
            if name == "LCMstate":
                return ok("sRA", (("u8", self.contamination),))
            if name == "LMPscancfg":
                rate = self._scan_rate()
                return ok("sRA", (("u32", int(rate * 100)), ("i16", 1), ("u32", 1667),
                                  ("i32", -50000), ("i32", 1850000)))
            if name == "LocationName":
                return ok("sRA", (("s16", f"SN {self.serial_number}"),))
            if name == "LMPoutputRange" and s.output_range is not None:
                return ok("sRA", s.output_range)
            return encode_error(_ERR_UNKNOWN_VARIABLE, d)
        if ctype == "sWN":
            if name == "EIHstCola":
                (value,) = tel.values(["u8"])
                self.cola_setting = int(value)
                return ok("sWA", trailing=True)
            if name in ("LMPoutputRange", "LMDscandatacfg"):
                if s.level < 3:
                    return encode_error(_ERR_WRITE_ACCESS, d)
                if name == "LMPoutputRange":
                    vals = tel.values(["u16", "u32", "i32", "i32"])
                    s.output_range = tuple(zip(("u16", "u32", "i32", "i32"), vals))
                return ok("sWA", trailing=True)
            return encode_error(_ERR_UNKNOWN_VARIABLE, d)
        if ctype == "sEN":
            if name == "LMDscandata":
                (value,) = tel.values(["u8"])
                on = int(value) == 1
                s.streaming = on and self._measuring_since is not None
                s.stream_dialect = d
                return ok("sEA", (("u8", int(on)),))
            return encode_error(_ERR_UNKNOWN_EVENT, d)
        return encode_error(_ERR_UNKNOWN_COMMAND, d)

    def _device_state(self) -> int:
        if self._measuring_since is None:
            return 3  # idle
        if self._clock() - self._measuring_since < self.ready_delay_s:
            return 5  # in preparation
        return STLMS_MEASURING


@dataclass
class _Session:
    """Per-connection state: login level, stream on/off and its dialect."""

    level: int = 0
    streaming: bool = False
    stream_dialect: Dialect = Dialect.BINARY
    output_range: tuple | None = None
