"""TCP transport for one SICK LMS5xx: start-up, streaming, reconnect, watchdog, shutdown.

Why a thread and not asyncio: the pipeline that consumes scans is synchronous numpy code, and
the live runner must not have to host an event loop for it. One reader thread per scanner
blocks in ``recv`` (which releases the GIL), so a stalled or unplugged scanner never delays
the other one or the IMU, and the hand-off to the consumer is a plain thread-safe queue (or
an ``on_scan`` callback for the lowest latency). All protocol work is delegated to the pure
functions of :mod:`.protocol` and :mod:`.timestamps`.

Lifecycle (per connection): connect → ``SetAccessMode`` → ``mLMPsetscancfg`` →
``LMPoutputRange`` → ``LMDscandatacfg`` → ``LMCstartmeas`` → poll ``STlms`` until measuring →
``Run`` → ``sEN LMDscandata 1`` → stream. Any failure, a dropped connection or a watchdog trip
(no scan for ``watchdog_periods`` scan periods) closes the socket and reconnects after an
exponentially growing delay. :meth:`SickClient.stop` sends ``sEN LMDscandata 0`` and
``LMCstopmeas`` before closing.
"""

from __future__ import annotations

import logging
import queue
import socket
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass

from ...closing import StoppedOnExit
from ...config.sick import SickScannerConfig
from ...frames import scanner_to_sick_angle_deg
from ...types import LaserScan
from .protocol import (
    CMD_READ_CONTAMINATION,
    CMD_READ_DEVICE_STATE,
    CMD_RUN,
    CMD_START_MEASUREMENT,
    CMD_STOP_MEASUREMENT,
    CONTAMINATION_STATES,
    SCANCFG_STATUS,
    STLMS_MEASURING,
    Command,
    Dialect,
    Frame,
    FrameSplitter,
    ScanParseError,
    SopasErrorAnswer,
    Telegram,
    TelegramError,
    check_answer,
    cmd_scandata_stream,
    cmd_set_access_mode,
    cmd_set_output_range,
    cmd_set_scan_config,
    cmd_set_scandata_config,
    parse_device_state,
    parse_lmdscandata,
    parse_status_answer,
    parse_telegram,
    scan_telegram_to_laserscan,
)
from .timestamps import DeviceClockMapper

log = logging.getLogger(__name__)

LMS5XX_FULL_FIELD_SICK_DEG = (-5.0, 185.0)
"""The LMS5xx mirror sector in SICK telegram angles, used for ``mLMPsetscancfg``."""

_RECV_SIZE = 65536
_POLL_S = 0.02
"""Longest blocking read, s: how quickly the thread notices stop/watchdog/poll timers."""


class StartupError(RuntimeError):
    """The scanner refused or did not answer a start-up step."""


class StreamStalled(RuntimeError):
    """No scan arrived for ``watchdog_periods`` scan periods."""


@dataclass(frozen=True)
class SickHealth:
    """Snapshot of one client's state and counters (all counters since construction)."""

    name: str
    connected: bool
    """TCP connection up and start-up done or in progress."""
    streaming: bool
    """``sEN LMDscandata 1`` acknowledged on the current connection."""
    scans_received: int
    scans_dropped: int
    """Scans discarded because the consumer queue was full."""
    reconnects: int
    """Connections made after the first one."""
    connect_failures: int
    """Connection or start-up attempts that failed."""
    watchdog_trips: int
    """Reconnects caused by a stalled stream."""
    parse_errors: int
    """LMDscandata or answer telegrams that could not be decoded."""
    garbage_bytes: int
    """Stream bytes skipped while resynchronising."""
    bad_frames: int
    """Frames rejected for checksum, length or content."""
    sopas_errors: int
    """``sFA`` answers received."""
    unknown_events: int
    """``sSN`` events other than LMDscandata (skipped)."""
    last_device_status: tuple[int, int] | None
    """Device status bytes of the last scan (``(0, 0)`` ok)."""
    device_state: int | None
    """Last STlms status (7 = measuring)."""
    contamination: int | None
    """Last LCMstate: 0 ok, 1 warning, 2 error, 3 fatal (None = not polled yet)."""
    last_scan_t: float | None
    """First-beam time of the last scan, s (shared clock)."""
    timestamp_resets: int
    """Re-anchorings of the device-clock mapping."""
    last_error: str | None

    @property
    def contamination_name(self) -> str | None:
        return None if self.contamination is None else CONTAMINATION_STATES.get(
            self.contamination, f"unknown({self.contamination})"
        )


class _Connection:
    """One socket plus its frame splitter; every read goes through here."""

    def __init__(self, sock: socket.socket, client: "SickClient") -> None:
        self.sock = sock
        self.client = client
        self.splitter = FrameSplitter()
        self.pending: list[tuple[float, Frame]] = []

    def send(self, command: Command) -> None:
        self.client._note_request(command)
        self.sock.sendall(command.encode(self.client.dialect))

    def read_frames(self, timeout: float) -> list[tuple[float, Frame]]:
        """Frames available within ``timeout`` s, each with its receive time."""
        if self.pending:
            out, self.pending = self.pending, []
            return out
        self.sock.settimeout(max(timeout, 1e-4))
        try:
            data = self.sock.recv(_RECV_SIZE)
        except socket.timeout:
            return []
        t = self.client._clock()
        if not data:
            raise ConnectionError("scanner closed the connection")
        frames = self.splitter.feed(data)
        self.client._account_splitter(self.splitter)
        for f in frames:
            self.client._emit_raw(t, f.raw)
        return [(t, f) for f in frames]

    def request(self, command: Command, timeout: float) -> Telegram:
        """Send ``command`` and wait for its answer; other telegrams are handled meanwhile."""
        self.send(command)
        deadline = time.monotonic() + timeout
        while True:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise StartupError(f"no answer to {command} within {timeout:.1f} s")
            frames = self.read_frames(min(remaining, _POLL_S * 5))
            for i, (t, frame) in enumerate(frames):
                tel = self.client._decode(frame)
                if tel is None:
                    continue
                if tel.command_type == "sFA" or (
                    tel.command_type == command.answer_type and tel.name == command.name
                ):
                    self.pending = frames[i + 1 :] + self.pending
                    if tel.command_type == "sFA":
                        self.client._count("sopas_errors")
                    return check_answer(tel, command)
                self.client._handle_async(t, frame, tel)


class SickClient(StoppedOnExit):
    """Client for one LMS5xx: a background thread that yields :class:`LaserScan` objects.

    ``for scan in client: ...`` or ``client.get(timeout)`` consume scans; ``on_scan(scan)`` is
    called in the reader thread for each scan as well; ``on_raw(t, data)`` receives every
    complete telegram as it arrived (for recordings). Scan ``t`` is the first-beam time on the
    ``clock`` (default ``time.monotonic``), jitter removed via the device µs counter.
    ``queue_size=0`` disables the queue (consume through ``on_scan`` only).
    """

    def __init__(
        self,
        host: str,
        port: int,
        config: SickScannerConfig,
        name: str,
        *,
        on_raw: Callable[[float, bytes], None] | None = None,
        on_scan: Callable[[LaserScan], None] | None = None,
        queue_size: int = 64,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.host = host
        self.port = port
        self.config = config
        self.name = name
        self.dialect = Dialect(config.dialect)
        self._on_raw = on_raw
        self._on_scan = on_scan
        self._clock = clock
        self._use_queue = queue_size > 0
        self._queue: queue.Queue[LaserScan] = queue.Queue(maxsize=max(queue_size, 1))
        self.last_receive_t: float | None = None
        """Clock time at which the last scan's telegram was complete, s (for latency)."""
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._lock = threading.Lock()
        self._mapper = DeviceClockMapper(window_s=config.timestamp_window_s)
        self._requests: list[str] = []
        self._counts = dict.fromkeys(
            (
                "scans_received", "scans_dropped", "reconnects", "connect_failures",
                "watchdog_trips", "parse_errors", "sopas_errors", "unknown_events",
            ),
            0,
        )
        self._garbage_base = self._bad_base = 0
        self._garbage = self._bad = 0
        self._connected = False
        self._streaming = False
        self._sessions = 0
        self._last_status: tuple[int, int] | None = None
        self._device_state: int | None = None
        self._contamination: int | None = None
        self._last_scan_t: float | None = None
        self._last_scan_wall = 0.0
        self._last_error: str | None = None

    @classmethod
    def from_config(
        cls, config: SickScannerConfig, name: str, *, host: str | None = None,
        port: int | None = None, **kwargs: object,
    ) -> "SickClient":
        """Client for a configured scanner; ``host``/``port`` override (e.g. an emulator)."""
        host = host or config.host
        port = port or config.port
        return cls(host, port, config, name, **kwargs)  # type: ignore[arg-type]

    # -- public API ----------------------------------------------------------------------
    def start(self) -> "SickClient":
        """Start the reader thread (connects in the background; returns at once)."""
        if self._thread is not None:
            raise RuntimeError("SickClient already started")
        self._thread = threading.Thread(target=self._run, name=f"sick-{self.name}", daemon=True)
        self._thread.start()
        return self

    def stop(self, timeout: float = 5.0) -> None:
        """Stop streaming and measuring on the device, close the socket, join the thread."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout)

    def get(self, timeout: float | None = None) -> LaserScan | None:
        """Next scan, or None if none arrives within ``timeout`` s."""
        try:
            return self._queue.get(timeout=timeout)
        except queue.Empty:
            return None

    def __iter__(self) -> Iterator[LaserScan]:
        """Scans until :meth:`stop` is called."""
        while not self._stop.is_set():
            scan = self.get(timeout=0.1)
            if scan is not None:
                yield scan

    def health(self) -> SickHealth:
        """A consistent snapshot of state and counters."""
        with self._lock:
            c = dict(self._counts)
            return SickHealth(
                name=self.name,
                connected=self._connected,
                streaming=self._streaming,
                scans_received=c["scans_received"],
                scans_dropped=c["scans_dropped"],
                reconnects=c["reconnects"],
                connect_failures=c["connect_failures"],
                watchdog_trips=c["watchdog_trips"],
                parse_errors=c["parse_errors"],
                garbage_bytes=self._garbage_base + self._garbage,
                bad_frames=self._bad_base + self._bad,
                sopas_errors=c["sopas_errors"],
                unknown_events=c["unknown_events"],
                last_device_status=self._last_status,
                device_state=self._device_state,
                contamination=self._contamination,
                last_scan_t=self._last_scan_t,
                timestamp_resets=self._mapper.resets,
                last_error=self._last_error,
            )

    @property
    def requests_sent(self) -> list[str]:
        """``"<type> <name>"`` of every request sent, in order (diagnostics and tests)."""
        with self._lock:
            return list(self._requests)

    # -- reader thread -------------------------------------------------------------------
    def _run(self) -> None:
        cfg = self.config
        delay = cfg.reconnect_backoff_min_s
        while not self._stop.is_set():
            conn: _Connection | None = None
            scans_before = self._counts["scans_received"]
            try:
                sock = socket.create_connection((self.host, self.port), cfg.connect_timeout_s)
                sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
                conn = _Connection(sock, self)
                with self._lock:
                    if self._sessions > 0:
                        self._counts["reconnects"] += 1
                    self._sessions += 1
                    self._connected = True
                self._mapper.reset()
                self._startup(conn)
                self._stream(conn)
            except (OSError, StartupError, StreamStalled, TelegramError) as err:
                self._set_error(f"{type(err).__name__}: {err}")
                no_scans = self._counts["scans_received"] == scans_before
                if no_scans and not isinstance(err, StreamStalled):
                    self._count("connect_failures")
                log.warning("SICK %s (%s:%d): %s", self.name, self.host, self.port, err)
            except Exception as err:  # a bug or a failing callback must not kill the reader
                self._set_error(f"{type(err).__name__}: {err}")
                log.exception("SICK %s: unexpected error; reconnecting", self.name)
            finally:
                if conn is not None:
                    if self._stop.is_set():
                        self._shutdown(conn)
                    self._close(conn)
            if self._stop.is_set():
                break
            if self._counts["scans_received"] > scans_before:
                delay = cfg.reconnect_backoff_min_s
            self._stop.wait(delay)
            delay = min(delay * 2.0, cfg.reconnect_backoff_max_s)

    def _startup(self, conn: _Connection) -> None:
        cfg = self.config
        timeout = cfg.answer_timeout_s
        start_sick = float(scanner_to_sick_angle_deg(cfg.start_angle_deg))
        stop_sick = float(scanner_to_sick_angle_deg(cfg.stop_angle_deg))

        login = conn.request(cmd_set_access_mode(cfg.access_level, cfg.access_password), timeout)
        if parse_status_answer(login) != 1:
            raise StartupError("SetAccessMode refused (wrong level or password)")
        if cfg.configure_scan:
            scan_cfg = cmd_set_scan_config(
                cfg.scan_rate_hz, cfg.resolution_deg, *LMS5XX_FULL_FIELD_SICK_DEG
            )
            ans = conn.request(scan_cfg, timeout)
            status = parse_status_answer(ans)
            if status != 0:
                raise StartupError(
                    f"mLMPsetscancfg refused: {SCANCFG_STATUS.get(status, status)}"
                )
        conn.request(cmd_set_output_range(cfg.resolution_deg, start_sick, stop_sick), timeout)
        conn.request(cmd_set_scandata_config(rssi=True, timestamp=True), timeout)
        ans = conn.request(CMD_START_MEASUREMENT, timeout)
        if parse_status_answer(ans) != 0:
            raise StartupError("LMCstartmeas not allowed")
        deadline = time.monotonic() + cfg.ready_timeout_s
        while True:
            state = parse_device_state(conn.request(CMD_READ_DEVICE_STATE, timeout))
            with self._lock:
                self._device_state = state
            if state == STLMS_MEASURING:
                break
            if time.monotonic() > deadline or self._stop.is_set():
                raise StartupError(f"STlms stayed at {state}, never reached {STLMS_MEASURING}")
            self._stop.wait(cfg.ready_poll_s)
        ans = conn.request(CMD_RUN, timeout)
        if parse_status_answer(ans) != 1:
            raise StartupError("Run refused")
        ans = conn.request(cmd_scandata_stream(True), timeout)
        if parse_status_answer(ans) != 1:
            raise StartupError("sEN LMDscandata 1 refused")
        with self._lock:
            self._streaming = True
        log.info("SICK %s streaming from %s:%d", self.name, self.host, self.port)

    def _stream(self, conn: _Connection) -> None:
        """Read scans until stop; raise on disconnect or watchdog."""
        cfg = self.config
        watchdog_s = cfg.watchdog_periods * cfg.scan_period_s
        self._last_scan_wall = time.monotonic()
        next_poll = time.monotonic() if cfg.contamination_poll_s > 0 else float("inf")
        while not self._stop.is_set():
            now = time.monotonic()
            if now >= next_poll:
                conn.send(CMD_READ_CONTAMINATION)
                next_poll = now + cfg.contamination_poll_s
            if now - self._last_scan_wall > watchdog_s:
                self._count("watchdog_trips")
                raise StreamStalled(f"watchdog: no scan for {now - self._last_scan_wall:.2f} s")
            for t, frame in conn.read_frames(_POLL_S):
                tel = self._decode(frame)
                if tel is not None:
                    self._handle_async(t, frame, tel)

    def _shutdown(self, conn: _Connection) -> None:
        """Best effort: stop the stream and the measurement before closing."""
        timeout = min(self.config.answer_timeout_s, 1.0)
        for command in (
            cmd_scandata_stream(False),
            cmd_set_access_mode(self.config.access_level, self.config.access_password),
            CMD_STOP_MEASUREMENT,
        ):
            try:
                conn.request(command, timeout)
            except (OSError, ConnectionError, StartupError, TelegramError) as err:
                log.info("SICK %s: shutdown step %s: %s", self.name, command, err)
                if isinstance(err, (OSError, ConnectionError)):
                    return

    def _close(self, conn: _Connection) -> None:
        try:
            conn.sock.close()
        except OSError:
            pass
        with self._lock:
            self._connected = False
            self._streaming = False
            # Fold this connection's splitter counts into the totals.
            self._garbage_base += conn.splitter.garbage_bytes
            self._bad_base += (
                conn.splitter.bad_checksums + conn.splitter.bad_lengths + conn.splitter.bad_ascii
            )
            self._garbage = self._bad = 0

    # -- telegram handling ---------------------------------------------------------------
    def _decode(self, frame: Frame) -> Telegram | None:
        try:
            return parse_telegram(frame)
        except TelegramError as err:
            self._count("parse_errors")
            self._set_error(f"bad telegram: {err}")
            return None

    def _handle_async(self, t: float, frame: Frame, tel: Telegram) -> None:
        """Telegrams that are not the answer being waited for: scans, events, poll answers."""
        if tel.name == "LMDscandata" and tel.command_type in ("sSN", "sRA"):
            self._handle_scan(t, frame)
        elif tel.command_type == "sSN":
            self._count("unknown_events")
        elif tel.command_type == "sRA" and tel.name == "LCMstate":
            try:
                level = parse_status_answer(tel)
            except TelegramError:
                self._count("parse_errors")
                return
            with self._lock:
                self._contamination = level
        elif tel.command_type == "sRA" and tel.name == "STlms":
            try:
                state = parse_device_state(tel)
            except TelegramError:
                self._count("parse_errors")
                return
            with self._lock:
                self._device_state = state
        elif tel.command_type == "sFA":
            self._count("sopas_errors")
            self._set_error(str(SopasErrorAnswer(tel.error_code or 0)))

    def _handle_scan(self, receive_t: float, frame: Frame) -> None:
        try:
            tel = parse_lmdscandata(frame)
            mapped = self._mapper.update(
                receive_t, tel.time_since_startup_us, tel.time_of_transmission_us
            )
            scan = scan_telegram_to_laserscan(tel, mapped.t, self.name)
        except ScanParseError as err:
            self._count("parse_errors")
            self._set_error(f"bad scan telegram: {err}")
            return
        self._last_scan_wall = time.monotonic()
        self.last_receive_t = receive_t
        with self._lock:
            self._counts["scans_received"] += 1
            self._last_status = tel.device_status
            self._last_scan_t = scan.t
        if self._on_scan is not None:
            self._on_scan(scan)
        if not self._use_queue:
            return
        try:
            self._queue.put_nowait(scan)
        except queue.Full:
            try:
                self._queue.get_nowait()  # drop the oldest: the consumer wants fresh scans
            except queue.Empty:
                pass
            self._queue.put_nowait(scan)
            self._count("scans_dropped")

    # -- bookkeeping ---------------------------------------------------------------------
    def _emit_raw(self, t: float, data: bytes) -> None:
        if self._on_raw is not None:
            self._on_raw(t, data)

    def _note_request(self, command: Command) -> None:
        with self._lock:
            self._requests.append(str(command))

    def _account_splitter(self, splitter: FrameSplitter) -> None:
        with self._lock:
            self._garbage = splitter.garbage_bytes
            self._bad = splitter.bad_checksums + splitter.bad_lengths + splitter.bad_ascii

    def _count(self, key: str) -> None:
        with self._lock:
            self._counts[key] += 1

    def _set_error(self, text: str) -> None:
        with self._lock:
            self._last_error = text
