"""The full system without hardware: SICK and IMU emulators on 127.0.0.1, fed in real time.

:class:`EmulatedSensors` starts one :class:`~lru_core.drivers.sick_lms5xx.emulator.SickEmulator`
per scanner of a scenario's rig (ephemeral ports) and an
:class:`~lru_core.drivers.imu_udp.ImuUdpEmulator` that sends ``$LRIMU`` to a given UDP port.
Both are fed by :class:`SimulatedFeed`, which runs the simulator ahead of real time in
chunks (``simulate(..., start_s=, reference_time=)`` continues one run across chunks). The
live path then connects to them exactly as to hardware.

Timing. Scenario time ``ts`` maps to monotonic time ``w0 + (ts − ts0)``, anchored when the
IMU emulator sends its first sample. A scanner emulator asks for its next scan on its own
schedule; the feed hands it the simulated scan whose transmission instant (first beam + scan
duration + the emulator's processing delay) is next, after sleeping until that instant. The
emulator stamps the device µs counters right after, so counters and content agree to well
under a millisecond and the emulator's cadence locks onto the simulated one.

:class:`EmulatedSensorsProcess` runs the same thing in a child process, so that the
simulator's and the emulators' Python work never competes with the live path for the GIL —
as real sensors would not. ``lru run --simulate`` uses it by default.
"""

from __future__ import annotations

import bisect
import logging
import multiprocessing as mp
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..config.sick import SickScannerConfig
from ..types import ImuSample, LaserScan, Rig

log = logging.getLogger(__name__)

Clock = Callable[[], float]
_SEND_SLACK_S = 0.0002
"""Sleeps shorter than this are skipped, s."""
_LATE_TOLERANCE_S = 0.001
"""A scan whose transmission instant passed at most this long ago is still sent, s; an
emulator thread woken later than that skips to the next scan, since sending the old one
would stamp it with the wrong device time."""


@dataclass(frozen=True)
class ScannerSpec:
    """What the live client must request from one emulated scanner."""

    name: str
    scan_rate_hz: float
    resolution_deg: float
    start_angle_deg: float
    stop_angle_deg: float


def scanner_specs(scenario: Any) -> dict[str, ScannerSpec]:
    """Scan settings of every scanner of a :class:`~lru_core.sim.Scenario`."""
    out = {}
    for name in scenario.rig.scanners:
        cfg = scenario.scanners[name].cfg
        out[name] = ScannerSpec(
            name, float(cfg.scan_rate_hz), float(cfg.resolution_deg),
            float(cfg.start_angle_deg), float(cfg.stop_angle_deg),
        )
    return out


def client_config(
    spec: ScannerSpec,
    port: int,
    *,
    base: SickScannerConfig | None = None,
    host: str = "127.0.0.1",
    dialect: str = "binary",
    **overrides: Any,
) -> SickScannerConfig:
    """A client configuration that matches an emulated scanner (validated)."""
    data = (base or SickScannerConfig()).model_dump()
    data.update(
        host=host, port=port, dialect=dialect, scan_rate_hz=spec.scan_rate_hz,
        resolution_deg=spec.resolution_deg, start_angle_deg=spec.start_angle_deg,
        stop_angle_deg=spec.stop_angle_deg, ready_poll_s=min(data["ready_poll_s"], 0.02),
    )
    data.update(overrides)
    return SickScannerConfig.model_validate(data)


def client_configs_for(
    specs: dict[str, ScannerSpec],
    ports: dict[str, int],
    host: str,
    dialect: str,
    base: dict[str, SickScannerConfig] | None = None,
    **overrides: Any,
) -> dict[str, SickScannerConfig]:
    """:func:`client_config` for every scanner, each pointing at its emulator's port."""
    base = base or {}
    return {
        name: client_config(spec, ports[name], base=base.get(name), host=host, dialect=dialect,
                            **overrides)
        for name, spec in specs.items()
    }


class EmulatorError(RuntimeError):
    """The emulated sensors could not start or failed."""


class SimulatedFeed:
    """A scenario simulated ahead of real time in a background thread, chunk by chunk.

    ``duration_s`` None runs for ``horizon_s``. With ``precompute`` the whole duration is
    simulated before :meth:`start` returns (no background work while the run streams).
    Consecutive windows of :func:`~lru_core.sim.simulate` with one ``reference_time``
    continue one run (motion, platform and noise).
    """

    def __init__(
        self,
        scenario: Any,
        *,
        duration_s: float | None = None,
        seed: int = 0,
        chunk_s: float = 2.0,
        lead_s: float = 4.0,
        horizon_s: float = 3600.0,
        precompute: bool = False,
    ) -> None:
        from ..sim import load_scenario

        self.scenario = load_scenario(scenario) if isinstance(scenario, (str, Path)) else scenario
        self.seed = seed
        self.rig: Rig = self.scenario.rig
        self.specs = scanner_specs(self.scenario)
        periods = [1.0 / s.scan_rate_hz for s in self.specs.values()] or [0.01]
        # Whole scan periods per chunk, so every chunk continues every scanner's grid.
        lcm_period = max(periods)
        self.chunk_s = max(lcm_period, round(chunk_s / lcm_period) * lcm_period)
        self.lead_s = lead_s
        self.t0 = float(self.scenario.start_time_s)
        self.duration_s = float(duration_s if duration_s is not None else horizon_s)
        self.t_end = self.t0 + self.duration_s
        self.precompute = precompute
        self._cond = threading.Condition()
        self._scans: dict[str, list[LaserScan]] = {name: [] for name in self.specs}
        self._scan_t: dict[str, list[float]] = {name: [] for name in self.specs}
        self._imu: list[ImuSample] = []
        self._generated_to = self.t0
        self._consumed_to = self.t0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.error: BaseException | None = None
        self.chunks = 0

    # -- generation ----------------------------------------------------------------------
    def _generate_one(self) -> bool:
        from ..sim import simulate

        start = self._generated_to
        if start >= self.t_end - 1e-9:
            return False
        length = min(self.chunk_s, self.t_end - start)
        run = simulate(
            self.scenario, length, self.seed, start_s=start, reference_time=self.t0
        )
        with self._cond:
            for scan in run.scans:
                self._scans[scan.scanner].append(scan)
                self._scan_t[scan.scanner].append(scan.t)
            self._imu.extend(run.imu)
            self._generated_to = start + length
            self.chunks += 1
            self._cond.notify_all()
        return True

    def _run(self) -> None:
        try:
            while not self._stop.is_set():
                with self._cond:
                    while (
                        not self._stop.is_set()
                        and self._generated_to - self._consumed_to > self.lead_s
                    ):
                        self._cond.wait(0.2)
                if self._stop.is_set() or not self._generate_one():
                    break
        except BaseException as err:  # surfaced to consumers, never silently lost
            self.error = err
            log.exception("simulated feed failed")
        finally:
            with self._cond:
                self._cond.notify_all()

    def start(self) -> "SimulatedFeed":
        if self.precompute:
            while self._generate_one():
                pass
        else:
            # The first chunk synchronously so the emulators can start streaming at once.
            self._generate_one()
            self._thread = threading.Thread(target=self._run, name="sim-feed", daemon=True)
            self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        with self._cond:
            self._cond.notify_all()
        if self._thread is not None:
            self._thread.join(5.0)

    # -- consumption ---------------------------------------------------------------------
    def _wait_generated(self, ts: float) -> None:
        with self._cond:
            self._consumed_to = max(self._consumed_to, ts)
            self._cond.notify_all()
            while (
                self._generated_to <= ts < self.t_end
                and not self._stop.is_set()
                and self.error is None
                and (self._thread is not None and self._thread.is_alive())
            ):
                self._cond.wait(0.1)

    def imu_samples(self) -> Iterator[ImuSample]:
        """Every IMU sample in time order, waiting for generation when needed."""
        i = 0
        while not self._stop.is_set():
            with self._cond:
                available = i < len(self._imu)
                sample = self._imu[i] if available else None
            if sample is not None:
                i += 1
                with self._cond:
                    self._consumed_to = max(self._consumed_to, sample.t)
                    if i > 4096:  # forget what was sent
                        del self._imu[:i]
                        i = 0
                yield sample
                continue
            if self._generated_to >= self.t_end - 1e-9 or self.error is not None:
                return
            self._wait_generated(self._generated_to)

    def scan_after(self, scanner: str, ts: float) -> LaserScan | None:
        """The first scan of ``scanner`` with first-beam time ≥ ``ts`` (None past the end)."""
        while True:
            with self._cond:
                self._consumed_to = max(self._consumed_to, ts)
                times = self._scan_t[scanner]
                k = bisect.bisect_left(times, ts)
                if k < len(times):
                    scan = self._scans[scanner][k]
                    if k > 256:  # forget scans long past
                        drop = k - 128
                        del times[:drop]
                        del self._scans[scanner][:drop]
                    return scan
                done = self._generated_to >= self.t_end - 1e-9
            if done or self._stop.is_set() or self.error is not None:
                return None
            self._wait_generated(self._generated_to)


class EmulatedSensors:
    """SICK emulators (one per scanner) and an IMU emulator on 127.0.0.1, fed by a feed."""

    def __init__(
        self,
        feed: SimulatedFeed,
        *,
        dialect: str = "binary",
        host: str = "127.0.0.1",
        imu_faults: Any = None,
        sender_clock_offset_s: float = 1000.0,
        clock: Clock = time.monotonic,
    ) -> None:
        """``imu_faults`` is an :class:`~lru_core.drivers.imu_udp.ImuUdpFaults`;
        ``sender_clock_offset_s`` puts the emulated Pi's clock elsewhere than ours."""
        self.feed = feed
        self.rig = feed.rig
        self.specs = feed.specs
        self.dialect = dialect
        self.host = host
        self.imu_faults = imu_faults
        self.sender_clock_offset_s = sender_clock_offset_s
        self._clock = clock
        self._anchor: float | None = None
        self._anchored = threading.Event()
        self._sick: dict[str, Any] = {}
        self._ports: dict[str, int] = {}
        self._imu_emulator: Any = None
        self._lock = threading.Lock()
        self._timers: list[threading.Timer] = []
        self._stopped = False

    # -- time mapping --------------------------------------------------------------------
    def wall_of(self, ts: float) -> float:
        """Monotonic time at which scenario time ``ts`` happens, s."""
        assert self._anchor is not None
        return self._anchor + ts

    def sim_of(self, wall: float) -> float:
        assert self._anchor is not None
        return wall - self._anchor

    def _imu_iter(self) -> Iterator[ImuSample]:
        for i, sample in enumerate(self.feed.imu_samples()):
            if i == 0:
                # ImuUdpEmulator sends sample k at (clock at first sample + 5 ms) + (t_k − t_0).
                self._anchor = self._clock() + 0.005 - sample.t
                self._anchored.set()
            yield sample

    def _scan_source(self, name: str, emulator_ref: list[Any]) -> Callable[[int], LaserScan | None]:
        spec = self.specs[name]
        period = 1.0 / spec.scan_rate_hz
        last_t = [float("-inf")]

        def next_scan(_index: int) -> LaserScan | None:
            if not self._anchored.wait(5.0):
                return None
            emulator = emulator_ref[0]
            delay_s = emulator.processing_delay_us * 1e-6 if emulator is not None else 0.019
            now_ts = self.sim_of(self._clock())
            probe = self.feed.scan_after(name, now_ts - 0.5 * period - delay_s - period)
            while probe is not None:
                send_ts = probe.t + probe.duration + delay_s
                if send_ts >= now_ts - _LATE_TOLERANCE_S and probe.t > last_t[0]:
                    break
                probe = self.feed.scan_after(name, probe.t + 0.5 * period)
            if probe is None:
                return None
            wait = self.wall_of(probe.t + probe.duration + delay_s) - self._clock()
            if wait > _SEND_SLACK_S:
                time.sleep(wait)
            last_t[0] = probe.t
            return probe

        return next_scan

    # -- lifecycle -----------------------------------------------------------------------
    def start(self, imu_target: tuple[str, int] | None) -> dict[str, int]:
        """Start feed and emulators; IMU datagrams go to ``imu_target`` (None: no IMU).
        Returns the TCP port of each scanner's emulator."""
        from ..drivers.imu_udp import ImuUdpEmulator

        self.feed.start()
        if imu_target is not None and self.rig.imus:
            self._imu_emulator = ImuUdpEmulator(
                self._imu_iter(), imu_target[0], imu_target[1], faults=self.imu_faults,
                sender_clock_offset_s=self.sender_clock_offset_s, clock=self._clock,
            ).start()
            if not self._anchored.wait(10.0):
                raise EmulatorError("IMU emulator did not start")
        else:
            self._anchor = self._clock() + 0.005 - self.feed.t0
            self._anchored.set()
        for name in self.specs:
            self._start_sick(name, port=0)
        return dict(self._ports)

    def _start_sick(self, name: str, port: int) -> None:
        from ..drivers.sick_lms5xx.emulator import SickEmulator

        ref: list[Any] = [None]
        emulator = SickEmulator(self._scan_source(name, ref), host=self.host, port=port,
                                clock=self._clock,
                                first_beam_on_clock=lambda scan: self.wall_of(scan.t))
        ref[0] = emulator
        emulator.start()
        with self._lock:
            self._sick[name] = emulator
            self._ports[name] = emulator.port

    @property
    def scanner_ports(self) -> dict[str, int]:
        with self._lock:
            return dict(self._ports)

    def client_configs(
        self, base: dict[str, SickScannerConfig] | None = None, **overrides: Any
    ) -> dict[str, SickScannerConfig]:
        """A client configuration per scanner that points at its emulator."""
        return client_configs_for(
            self.specs, self.scanner_ports, self.host, self.dialect, base, **overrides
        )

    def emulator(self, name: str) -> Any:
        with self._lock:
            return self._sick[name]

    # -- faults --------------------------------------------------------------------------
    def unplug(self, name: str, seconds: float) -> None:
        """Scanner ``name`` vanishes: connections drop and none are accepted for
        ``seconds``; then it comes back on the same port (like a cable pulled and replugged)."""
        with self._lock:
            emulator = self._sick.pop(name)
            port = self._ports[name]
        emulator.stop()

        def replug() -> None:
            if not self._stopped:
                self._start_sick(name, port)

        timer = threading.Timer(seconds, replug)
        timer.daemon = True
        timer.start()
        self._timers.append(timer)

    def inject_garbage(self, name: str, data: bytes) -> None:
        """Send ``data`` on the scanner's connection before its next telegram."""
        self.emulator(name).inject_garbage(data)

    def stop(self) -> None:
        self._stopped = True
        for timer in self._timers:
            timer.cancel()
        self.feed.stop()
        if self._imu_emulator is not None:
            self._imu_emulator.stop()
        with self._lock:
            emulators = list(self._sick.values())
        for e in emulators:
            e.stop()


# -- the same in a child process ----------------------------------------------------------------


_CHILD_SWITCH_INTERVAL_S = 0.0002
"""The emulators' process hands the interpreter over quickly, so that the IMU sender thread
keeps its 10 ms cadence while scanner threads encode telegrams, as real sensors would, s."""


def _child_main(conn: Any, kwargs: dict[str, Any]) -> None:
    import signal
    import sys

    # Ctrl-C goes to the whole process group; the parent stops us after its own clean
    # shutdown (the SICK clients still talk to their scanners then).
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    sys.setswitchinterval(_CHILD_SWITCH_INTERVAL_S)
    imu_target = kwargs.pop("imu_target")
    faults = kwargs.pop("imu_faults", None)
    feed = SimulatedFeed(kwargs.pop("scenario"), **kwargs.pop("feed"))
    sensors = EmulatedSensors(feed, imu_faults=faults, **kwargs)
    try:
        ports = sensors.start(imu_target)
        conn.send(("ready", ports))
        while True:
            if not conn.poll(0.5):
                continue
            msg = conn.recv()
            if msg[0] == "stop":
                break
            if msg[0] == "unplug":
                sensors.unplug(msg[1], msg[2])
            elif msg[0] == "garbage":
                sensors.inject_garbage(msg[1], msg[2])
            conn.send(("ok",))
    except (EOFError, OSError, KeyboardInterrupt):
        pass
    except BaseException as err:
        try:
            conn.send(("error", f"{type(err).__name__}: {err}"))
        except OSError:
            pass
    finally:
        sensors.stop()


class EmulatedSensorsProcess:
    """:class:`EmulatedSensors` in a child process (same control API, no shared GIL)."""

    def __init__(
        self,
        scenario: str | Path,
        *,
        duration_s: float | None = None,
        seed: int = 0,
        chunk_s: float = 2.0,
        lead_s: float = 4.0,
        horizon_s: float = 3600.0,
        dialect: str = "binary",
        host: str = "127.0.0.1",
        imu_faults: Any = None,
    ) -> None:
        from ..sim import load_scenario

        self.scenario_ref = str(scenario)
        scen = load_scenario(scenario)
        self.rig: Rig = scen.rig
        self.specs = scanner_specs(scen)
        self.host = host
        self.dialect = dialect
        self._kwargs = {
            "scenario": self.scenario_ref,
            "feed": {
                "duration_s": duration_s, "seed": seed, "chunk_s": chunk_s, "lead_s": lead_s,
                "horizon_s": horizon_s,
                "precompute": duration_s is not None and duration_s <= 120.0,
            },
            "dialect": dialect,
            "host": host,
            "imu_faults": imu_faults,
        }
        self._proc: Any = None
        self._conn: Any = None
        self._ports: dict[str, int] = {}

    def start(self, imu_target: tuple[str, int] | None, timeout: float = 120.0) -> dict[str, int]:
        ctx = mp.get_context("spawn")
        parent, child = ctx.Pipe()
        self._kwargs["imu_target"] = imu_target
        self._proc = ctx.Process(target=_child_main, args=(child, self._kwargs),
                                 name="lru-emulators", daemon=True)
        self._proc.start()
        child.close()
        self._conn = parent
        try:
            if not parent.poll(timeout):
                raise EmulatorError(f"emulators did not start within {timeout:.0f} s")
            msg = parent.recv()
        except (EOFError, OSError):
            msg = ("error", f"the emulator process exited (code {self._proc.exitcode})")
        except EmulatorError:
            self.stop()
            raise
        if msg[0] != "ready":
            self.stop()
            raise EmulatorError(f"emulators failed: {msg[1]}")
        self._ports = dict(msg[1])
        return dict(self._ports)

    @property
    def scanner_ports(self) -> dict[str, int]:
        return dict(self._ports)

    def client_configs(
        self, base: dict[str, SickScannerConfig] | None = None, **overrides: Any
    ) -> dict[str, SickScannerConfig]:
        """A client configuration per scanner that points at its emulator."""
        return client_configs_for(
            self.specs, self.scanner_ports, self.host, self.dialect, base, **overrides
        )

    def _command(self, *msg: Any) -> None:
        self._conn.send(msg)
        if self._conn.poll(10.0):
            reply = self._conn.recv()
            if reply[0] == "error":
                raise EmulatorError(f"emulators failed: {reply[1]}")

    def unplug(self, name: str, seconds: float) -> None:
        self._command("unplug", name, seconds)

    def inject_garbage(self, name: str, data: bytes) -> None:
        self._command("garbage", name, bytes(data))

    def stop(self) -> None:
        if self._proc is None:
            return
        if self._conn is not None:
            try:
                self._conn.send(("stop",))
            except OSError:
                pass
        self._proc.join(10.0)
        if self._proc.is_alive():
            self._proc.terminate()
            self._proc.join(2.0)
        self._proc = None
