"""The live path as one object: build it part by part, run it, tear it down in reverse order.

:class:`LiveSession` is what ``lru run`` (through :func:`~lru_core.live.app.run_live`) and the
console's real-time process (``backend.core.realtime``) both run; its :attr:`control`
carries the console's runtime commands (:mod:`.control`) and its :attr:`events` every event
of the run. Entering it builds, in order: the rig (the scenario's with ``simulate``, the
recording's with ``replay``, else ``live.rig_file`` or the default rig), the pipeline
(before any thread starts: fail fast), the warm-up, the recording switch (and the file when
``record`` is given), the IMU source, the emulators when simulating (or the paced replay),
the scanner sources, the telegram sender and the runner. Every part that needs closing is
pushed on an :class:`contextlib.ExitStack` the moment it exists, so a failure half-way
closes exactly what was built, newest first; leaving the ``with`` block does the same after
a run.

The output gate exists only when the session is built with one (the console builds it from
``console.output``); without it (``lru run``) every telegram is valid, as it always was.
"""

from __future__ import annotations

import contextlib
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, TextIO

from ..config import LruConfig, config_to_toml
from ..types import Rig, default_rig
from .control import LiveControl
from .events import EventBus, LiveEvent
from .hub import SampleHub
from .recorder import LiveRecorder, RecorderSwitch
from .runner import LiveReport, LiveRunner
from .sensors import Bno055Sensor, ImuUdpSensor, LiveSensor, SickSensor
from .status import StatusDisplay


class LiveSession:
    """The live LRU, built on ``__enter__`` and torn down on ``__exit__`` (module docstring).

    Args:
        config: The validated configuration (telegram targets included).
        record: Record everything to this file from the start (``lru run --record``).
        simulate: Scenario name or path: emulate its sensors on 127.0.0.1.
        replay: A v1 recording fed in real time instead of sensors (see
            :mod:`lru_core.live.replay`), paced by ``replay_speed`` and ``replay_loop``.
        duration_s: With ``simulate``, how much to simulate (None: ``horizon_s``).
        seed: Simulator seed (default ``live.simulate.seed``).
        in_process: Run the emulators in this process instead of a child process.
        status_stream: Where the status line goes (None: no status line).
        keep_latencies: Keep every scan latency in the report (benchmarks, ``lru run``).
        imu_faults: An :class:`~lru_core.drivers.imu_udp.ImuUdpFaults` for the emulated IMU.
        gate: The output gate (:class:`~lru_core.live.gate.OutputGate`), or None: every
            telegram valid, as ``lru run`` always sent them. Its changes become events.
        on_scan: ``on_scan(arrival, scan_result, pose)`` after each scan's step (see
            :class:`~lru_core.live.runner.LiveRunner`).
        on_output: ``on_output(arrival, pose)`` after each pose left.
    """

    def __init__(
        self,
        config: LruConfig,
        *,
        record: str | Path | None = None,
        simulate: str | Path | None = None,
        replay: str | Path | None = None,
        replay_speed: float = 1.0,
        replay_loop: bool = False,
        duration_s: float | None = None,
        seed: int | None = None,
        in_process: bool = False,
        status_stream: TextIO | None = None,
        keep_latencies: bool = True,
        imu_faults: Any = None,
        gate: Any = None,
        on_scan: Callable[..., None] | None = None,
        on_output: Callable[..., None] | None = None,
    ) -> None:
        if simulate is not None and replay is not None:
            raise ValueError("a live session either simulates or replays, not both")
        self.config = config
        self.record = record
        self.simulate = simulate
        self.replay_path = None if replay is None else Path(replay)
        self.replay_speed = replay_speed
        self.replay_loop = replay_loop
        self.duration_s = duration_s
        self.seed = seed
        self.in_process = in_process
        self.status_stream = status_stream
        self.keep_latencies = keep_latencies
        self.imu_faults = imu_faults
        self.gate = gate
        self.on_scan = on_scan
        self.on_output = on_output
        self.rig: Rig | None = None
        self.pipeline: Any = None
        self.recorder = RecorderSwitch()
        """Where every sensor sample goes to be recorded (a recording may start later)."""
        self.hub = SampleHub(config.drivers.live.queue_size)
        self.sensors: list[LiveSensor] = []
        self.emulators: Any = None
        """The emulated sensors when simulating (tests unplug scanners through it)."""
        self.replay: Any = None
        """The :class:`~lru_core.live.replay.PacedReplay` when replaying."""
        self.events = EventBus(self._sample_clock, self._record_event)
        """Every event of the run (gate, recordings, boxes, reference, notes)."""
        self.control: LiveControl | None = None
        """The runtime commands (built with the runner)."""
        self.sender: Any = None
        self.runner: LiveRunner | None = None
        self._stack = contextlib.ExitStack()
        self._stop_requested = False

    @property
    def source(self) -> str:
        """"live", "simulate" or "replay"."""
        if self.simulate is not None:
            return "simulate"
        return "replay" if self.replay_path is not None else "live"

    # -- building --------------------------------------------------------------------------
    def __enter__(self) -> "LiveSession":
        try:
            self._build()
        except BaseException:
            self._stack.close()
            raise
        return self

    def __exit__(self, *exc: object) -> None:
        self._stack.close()

    def _build(self) -> None:
        from ..pipeline import LruPipeline

        config = self.config
        live = config.drivers.live
        previous_switch_interval = sys.getswitchinterval()
        sys.setswitchinterval(live.gil_switch_interval_s)
        self._stack.callback(sys.setswitchinterval, previous_switch_interval)

        if self.simulate is not None:
            from ..sim import load_scenario

            self.rig = load_scenario(self.simulate).rig
        elif self.replay_path is not None:
            from ..recording import RecordingReader

            with RecordingReader(self.replay_path) as reader:
                self.rig = reader.rig
        else:
            self.rig = _hardware_rig(config)
        rig = self.rig
        self.pipeline = LruPipeline(config.pipeline, rig)
        warm_up(config, rig)
        self._stack.callback(self.recorder.close)  # the runner closes it too; idempotent
        if self.record is not None:
            self.recorder.attach(self.new_recorder(self.record))

        if self.replay_path is not None:
            self._build_replay()
        else:
            self._build_sensors(_imu_name(config, rig))

        if config.drivers.telegrams.targets:
            from ..telegrams import TelegramSender

            self.sender = self._stack.enter_context(
                TelegramSender(config.drivers.telegrams, gate=self.gate)
            )
        display = StatusDisplay(self.status_stream) if self.status_stream is not None else None
        self.runner = LiveRunner(
            config, rig, self.hub, self.sensors, sender=self.sender, recorder=self.recorder,
            display=display, keep_latencies=self.keep_latencies, pipeline=self.pipeline,
            gate=self.gate, on_scan=self.on_scan, on_output=self.on_output,
            output_delay_s=0.0 if self.replay_path is not None else None,
            on_fusion_event=self._fusion_event,
        )
        if self.gate is not None:
            self.gate.on_change = self._gate_changed
        self.control = LiveControl(self)

    def _build_sensors(self, imu_name: str | None) -> None:
        config, rig, recorder = self.config, self.rig, self.recorder
        sim = config.drivers.live.simulate
        record_raw = config.drivers.live.record_raw
        # IMU first: with --simulate its bound port is where the emulator sends.
        imu_cfg = config.drivers.imu
        imu_sensor: LiveSensor | None = None
        if imu_name is not None:
            if self.simulate is not None or imu_cfg.source == "udp":
                host, port = (
                    (sim.host, 0) if self.simulate is not None
                    else (imu_cfg.udp_listen_host, imu_cfg.udp_listen_port)
                )
                imu_sensor = ImuUdpSensor(imu_name, self.hub, host=host, port=port,
                                          recorder=recorder, record_raw=record_raw)
                # idempotent: frees the port if the runner never started
                self._stack.callback(imu_sensor.stop)
            else:
                from ..drivers.bno055 import Bno055Settings, SmbusRegisterBus

                imu_sensor = Bno055Sensor(
                    imu_name, self.hub,
                    lambda: SmbusRegisterBus(imu_cfg.i2c_bus, imu_cfg.i2c_address),
                    settings=Bno055Settings.from_config(imu_cfg), rate_hz=imu_cfg.rate_hz,
                    recorder=recorder,
                )
        if imu_sensor is not None:
            # Listening before the emulated (or real) sender starts keeps early datagrams
            # from piling up in the socket buffer with stale arrival times.
            imu_sensor.start()
        sick_cfgs = dict(config.drivers.sick.scanners)
        if self.simulate is not None:
            self.emulators = self._start_emulators(imu_sensor)
            sick_cfgs = self.emulators.client_configs(sick_cfgs)
        for name in _scanner_names(config, rig, list(sick_cfgs)):
            self.sensors.append(SickSensor(name, sick_cfgs[name], self.hub, recorder=recorder,
                                           record_raw=record_raw))
        if imu_sensor is not None:
            self.sensors.append(imu_sensor)

    def _start_emulators(self, imu_sensor: LiveSensor | None) -> Any:
        from .emulated import EmulatedSensors, EmulatedSensorsProcess, SimulatedFeed

        sim = self.config.drivers.live.simulate
        seed = sim.seed if self.seed is None else self.seed
        imu_target = imu_sensor.address if isinstance(imu_sensor, ImuUdpSensor) else None
        duration_s = self.duration_s
        if self.in_process:
            feed = SimulatedFeed(self.simulate, duration_s=duration_s, seed=seed,
                                 chunk_s=sim.chunk_s, lead_s=sim.lead_s, horizon_s=sim.horizon_s,
                                 precompute=duration_s is not None and duration_s <= 120.0)
            emulators: Any = EmulatedSensors(feed, dialect=sim.dialect, host=sim.host,
                                             imu_faults=self.imu_faults)
        else:
            emulators = EmulatedSensorsProcess(
                self.simulate, duration_s=duration_s, seed=seed, chunk_s=sim.chunk_s,
                lead_s=sim.lead_s, horizon_s=sim.horizon_s, dialect=sim.dialect, host=sim.host,
                imu_faults=self.imu_faults,
            )
        self._stack.callback(emulators.stop)
        emulators.start(imu_target)
        return emulators

    def _build_replay(self) -> None:
        from .replay import PacedReplay

        assert self.replay_path is not None
        self.replay = PacedReplay(self.replay_path, self.hub, speed=self.replay_speed,
                                  loop=self.replay_loop, recorder=self.recorder,
                                  on_discontinuity=self._replay_jumped)
        self._stack.callback(self.replay.close)
        self.sensors.extend(self.replay.sensors())

    def _replay_jumped(self, reason: str) -> None:
        # Called by the replay thread before the first sample after a seek or a loop: the
        # runner resets the pipeline before it steps that sample (see LiveRunner.run).
        if self.gate is not None:
            self.gate.force_off(f"reference reset ({reason})")
        if self.runner is not None:
            self.runner.submit(self.runner.reset_pipeline)
        self.events.emit("reference", f"reference reset: replay {reason}", actor="system")

    # -- events ----------------------------------------------------------------------------
    def _sample_clock(self) -> float:
        runner = self.runner
        if runner is not None and runner.last_sample_t is not None:
            return runner.last_sample_t
        return time.monotonic()

    def _record_event(self, event: LiveEvent) -> None:
        self.recorder.event(event.t, event.kind, event.message, actor=event.actor,
                            data=event.data, utc=event.utc)

    def _fusion_event(self, event: Any) -> None:
        """A recovery of the filter: an event (kind ``fusion``, the reason code in its data)."""
        self.events.emit("fusion", event.message, actor="system", data=event.as_dict())

    def _gate_changed(self, enabled: bool, reason: str, actor: str | None) -> None:
        state = "enabled" if enabled else "disabled"
        self.events.emit("gate", f"output {state}: {reason}", actor=actor,
                         data={"enabled": enabled, "reason": reason})

    def new_recorder(self, path: str | Path, *, extra_meta: dict[str, str] | None = None
                     ) -> LiveRecorder:
        """A recorder writing a fresh v1 file with this session's rig and config (any
        thread: creating the file is disk work, keep it off the pipeline thread)."""
        from ..recording import RecordingWriter

        extra = {"source": {"live": "live", "simulate": "live-simulated",
                            "replay": "live-replayed"}[self.source]}
        if self.simulate is not None:
            extra["scenario"] = str(self.simulate)
        if self.replay_path is not None:
            extra["replayed_from"] = str(self.replay_path)
        extra.update(extra_meta or {})
        assert self.rig is not None
        writer = RecordingWriter(path, self.rig, config_toml=config_to_toml(self.config),
                                 extra_meta=extra)
        live = self.config.drivers.live
        return LiveRecorder(writer, queue_size=max(100_000, live.queue_size))

    # -- running ---------------------------------------------------------------------------
    def run(self, duration_s: float | None = None) -> LiveReport:
        """Run the loop in this thread until :meth:`stop` or ``duration_s``."""
        if self.runner is None:
            raise RuntimeError("LiveSession.run needs the session entered (use `with`)")
        if self._stop_requested:  # a SIGTERM during the warm-up: never start the sensors
            return LiveReport()
        return self.runner.run(duration_s)

    def stop(self) -> None:
        """Ask the loop to finish (any thread, signal handlers too). Asked while the session
        is still being built, :meth:`run` returns at once."""
        self._stop_requested = True
        if self.runner is not None:
            self.runner.stop()


class LiveSetupError(RuntimeError):
    """The live run could not be set up (bad target, unknown scanner, missing rig file)."""


def _hardware_rig(config: LruConfig) -> Rig:
    path = config.drivers.live.rig_file
    if path is None:
        return default_rig()
    try:
        return Rig.from_json(Path(path).read_text(encoding="utf-8"))
    except (OSError, ValueError) as err:
        raise LiveSetupError(f"cannot read rig file {path}: {err}") from None


def _scanner_names(config: LruConfig, rig: Rig, available: Sequence[str]) -> list[str]:
    wanted = list(config.drivers.live.scanners) or [n for n in rig.scanners if n in available]
    for name in wanted:
        if name not in rig.scanners:
            raise LiveSetupError(f"drivers.live.scanners: {name!r} is not a scanner of the rig "
                                 f"({', '.join(rig.scanners)})")
        if name not in available:
            raise LiveSetupError(f"drivers.live.scanners: {name!r} has no drivers.sick entry")
    return wanted


def _imu_name(config: LruConfig, rig: Rig) -> str | None:
    if not rig.imus:
        return None
    wanted = config.pipeline.fusion.imu_name or config.drivers.imu.name
    return wanted if wanted in rig.imus else next(iter(rig.imus))


def warm_up(config: LruConfig, rig: Rig) -> None:
    """JIT compilation and first-call costs before the sensors start, not on the first real
    scans (which would otherwise queue for ~0.2 s)."""
    from ..pipeline import warm_up_pipeline

    warm_up_pipeline(config.pipeline, rig)
