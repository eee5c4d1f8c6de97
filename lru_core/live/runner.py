"""The live loop: hub → pipeline step → motion telegrams → recording → status line.

The loop runs in the calling thread (the *pipeline thread*) and stays lean: sensor threads
decode, the recorder thread writes SQLite, and the only work here per sample is the pipeline
step, one ``sendto`` per telegram target and a few counters. Samples are processed in
arrival order, each as soon as it arrives:

* an IMU sample predicts the filter and, when the pipeline says the output is due
  (``emit``), the pose leaves as telegrams — IMU samples drive the output cadence; the
  :class:`~lru_core.live.output.OutputStage` releases these on a steady grid
  ``live.output_delay_s`` after arrival, which removes the IMU's timing jitter;
* a scan updates the filter and (``live.emit_after_scan``) the updated pose leaves at once,
  so the laser correction reaches the gangway without waiting for the next IMU sample. The
  time from the scan telegram's arrival on the socket to that ``sendto`` is the latency
  shown as p50/p99.

The status in telegrams and the display is the pose status, downgraded from OK to DEGRADED
while any configured sensor is down (disconnected, or silent for ``live.sensor_stale_s``):
the output may still be fine, but the redundancy the operator relies on is gone.

Runtime commands (the console's: output gate, boxes, reference reset; see
:mod:`.control`) reach the loop through :meth:`LiveRunner.submit`: a function queued from
any thread and run on the pipeline thread between two samples, with a
:class:`~concurrent.futures.Future` for its result. Submitting never blocks and the loop
never waits for a command; disk work (opening a recording) stays in the caller's thread.
"""

from __future__ import annotations

import dataclasses
import logging
import queue
import threading
import time
from collections.abc import Callable, Sequence
from concurrent.futures import Future
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from ..config import LruConfig
from ..types import ImuSample, LaserScan, Pose, PoseStatus, Rig
from .hub import Arrival, SampleHub
from .output import OutputStage
from .recorder import LiveRecorder, RecorderCounts
from .sensors import LiveSensor, SensorHealth
from .status import LatencyStats, RateMeter, StatusDisplay, StatusSnapshot

if TYPE_CHECKING:
    from ..pipeline import PipelineOutput

log = logging.getLogger(__name__)

_HEALTH_PERIOD_S = 0.1
"""How often sensor health (which takes the drivers' locks) is polled, s."""


@dataclass
class LiveReport:
    """What a live run did (returned by :meth:`LiveRunner.run`)."""

    duration_s: float = 0.0
    """Wall-clock seconds the loop ran."""
    scans: dict[str, int] = field(default_factory=dict)
    """Scans processed per scanner."""
    imu_samples: int = 0
    outputs_sent: int = 0
    """Poses handed to the telegram sender (IMU cadence and after scans)."""
    scan_latency_s: list[float] = field(default_factory=list)
    """Scan arrival → telegram sent, s, per scan that produced a sent pose (if kept)."""
    step_errors: int = 0
    """Samples whose pipeline step raised (logged, skipped)."""
    status_counts: dict[str, int] = field(default_factory=dict)
    """Sent poses per live status."""
    sensors: list[SensorHealth] = field(default_factory=list)
    hub_discarded: int = 0
    """Samples thrown away because the pipeline fell behind."""
    recorder: RecorderCounts | None = None
    last_pose: Pose | None = None
    telegram_errors: int = 0


def _cadence_period(config: LruConfig) -> float:
    """Nominal period of the poses the pipeline emits, s (the output stage refines it; the
    telegram sender's own ``rate_hz`` thins them further by pose time)."""
    rate = config.pipeline.output.rate_hz
    return 1.0 / (rate if rate else config.drivers.imu.rate_hz)


class LiveRunner:
    """Runs the pipeline on live samples until stopped (see the module docstring)."""

    def __init__(
        self,
        config: LruConfig,
        rig: Rig,
        hub: SampleHub,
        sensors: Sequence[LiveSensor],
        *,
        sender: object | None = None,
        recorder: LiveRecorder | None = None,
        display: StatusDisplay | None = None,
        on_output: Callable[[Arrival, Pose], None] | None = None,
        keep_latencies: bool = False,
        pipeline: object | None = None,
        clock: Callable[[], float] = time.monotonic,
        gate: object | None = None,
        on_scan: Callable[[Arrival, object, Pose | None], None] | None = None,
        output_delay_s: float | None = None,
        on_fusion_event: Callable[[object], None] | None = None,
    ) -> None:
        """``sender`` is a :class:`~lru_core.telegrams.TelegramSender` (anything with
        ``send(pose)``); ``on_output(arrival, pose)`` is called after each pose left (from
        the output thread for IMU-cadence poses, see :mod:`.output`);
        ``pipeline`` defaults to a fresh :class:`~lru_core.pipeline.LruPipeline`;
        ``gate`` (an :class:`~lru_core.live.gate.OutputGate`) sees the live status of every
        output and of every health tick; ``on_scan(arrival, scan_result, pose)`` is called
        on the pipeline thread after each scan's step and output (the console's scene; keep
        it quick); ``output_delay_s`` overrides ``live.output_delay_s`` (a paced replay
        has no IMU jitter to remove); ``on_fusion_event(event)`` gets each recovery of the
        filter (:class:`~lru_core.fusion.consistency.FusionEvent`) on the pipeline thread."""
        from ..pipeline import LruPipeline

        self.config = config
        self.live = config.drivers.live
        self.rig = rig
        self.hub = hub
        self.sensors = list(sensors)
        self.sender = sender
        self.recorder = recorder
        self.display = display
        self.on_output = on_output
        self._clock = clock
        self.pipeline = pipeline if pipeline is not None else LruPipeline(config.pipeline, rig)
        self.gate = gate
        self.on_scan = on_scan
        self.on_fusion_event = on_fusion_event
        self._commands: queue.SimpleQueue[tuple[Callable[[], object], Future]] = (
            queue.SimpleQueue()
        )
        self.last_sample_t: float | None = None
        """Time of the last sample the pipeline stepped, s (the run's sample clock)."""
        self.samples_stepped = 0
        """Samples handed to the pipeline so far."""
        self._stop = threading.Event()
        self._scan_rates = {s.name: RateMeter() for s in self.sensors if s.kind == "scanner"}
        self._imu_rate = RateMeter()
        self.latency = LatencyStats(self.live.latency_window, keep_all=keep_latencies)
        self._last_seen: dict[str, float] = {}
        self._down: tuple[str, ...] = ()
        self._health: list[SensorHealth] = []
        self._report = LiveReport(scans={name: 0 for name in self._scan_rates})
        self._t_start = 0.0
        self.output = OutputStage(
            sender, period_s=_cadence_period(config),
            delay_s=self.live.output_delay_s if output_delay_s is None else output_delay_s,
            on_sent=self._on_sent, thread_nice=self.live.output_thread_nice, clock=clock,
        )

    # -- control -------------------------------------------------------------------------
    def stop(self) -> None:
        """Ask the loop to finish (thread- and signal-handler-safe)."""
        self._stop.set()

    @property
    def stopping(self) -> bool:
        return self._stop.is_set()

    def submit(self, fn: Callable[[], object]) -> Future:
        """Run ``fn()`` on the pipeline thread between two samples (any thread; never
        blocks). The future holds its result or exception; it is cancelled if the loop
        ends first."""
        future: Future = Future()
        self._commands.put((fn, future))
        if self._stop.is_set():
            self._drain_commands(cancel=True)
        return future

    def _drain_commands(self, cancel: bool = False) -> None:
        while True:
            try:
                fn, future = self._commands.get_nowait()
            except queue.Empty:
                return
            if cancel:
                future.cancel()
                continue
            if not future.set_running_or_notify_cancel():
                continue
            try:
                future.set_result(fn())
            except BaseException as err:  # noqa: BLE001 - handed to the submitter
                future.set_exception(err)

    def reset_pipeline(self) -> None:
        """A fresh pipeline (pipeline thread only, e.g. through :meth:`submit`): the filter
        levels again and the next usable scan sets a new reference instant. Boxes set at
        run time are carried over."""
        from ..pipeline import LruPipeline

        old = self.pipeline
        fresh = LruPipeline(self.config.pipeline, self.rig)
        for name in self.rig.scanners:
            fresh.set_boxes(name, old.boxes(name))  # type: ignore[attr-defined]
        self.pipeline = fresh
        self._report.last_pose = None
        if self.gate is not None:  # no OK left over from the old reference
            self.gate.observe(self.live_status(), self._clock())  # type: ignore[attr-defined]

    # -- the loop ------------------------------------------------------------------------
    def run(self, duration_s: float | None = None) -> LiveReport:
        """Start the sensors, process samples until :meth:`stop` or ``duration_s``, then stop
        the sensors (SICK: ``sEN LMDscandata 0``, ``LMCstopmeas``) and close the recording."""
        clock = self._clock
        period = self.live.status_period_s
        self._t_start = clock()
        end = self._t_start + duration_s if duration_s is not None else float("inf")
        next_status = self._t_start + period if period > 0 else float("inf")
        next_health = self._t_start
        self.output.start()
        for sensor in self.sensors:
            sensor.start()
        try:
            while not self._stop.is_set():
                now = clock()
                if now >= end:
                    break
                if now >= next_health:
                    self._refresh_health(now)
                    next_health = now + _HEALTH_PERIOD_S
                if now >= next_status:
                    self._show_status(now)
                    next_status = max(next_status + period, now + 0.5 * period)
                wait = min(next_health, next_status, end) - now
                item = self.hub.get(timeout=max(wait, 1e-3))
                # Commands after the get: one submitted before a sample was put (a replay's
                # seek resetting the pipeline) runs before that sample.
                self._drain_commands()
                if item is not None:
                    self._handle(item)
        finally:
            self._shutdown()
            self._drain_commands(cancel=True)
        return self._report

    def _handle(self, item: Arrival) -> None:
        sample = item.sample
        is_scan = isinstance(sample, LaserScan)
        if is_scan:
            name = sample.scanner
            meter = self._scan_rates.get(name)
            if meter is not None:
                meter.tick(item.arrival_t)
            self._report.scans[name] = self._report.scans.get(name, 0) + 1
        else:
            assert isinstance(sample, ImuSample)
            name = sample.imu
            self._imu_rate.tick(item.arrival_t)
            self._report.imu_samples += 1
        self._last_seen[name] = item.arrival_t
        self.last_sample_t = sample.t
        self.samples_stepped += 1
        try:
            out = self.pipeline.step(sample)
        except Exception:  # a pipeline bug on one sample must not stop the LRU
            self._report.step_errors += 1
            if self._report.step_errors <= 3:
                log.exception("pipeline step failed on a %s sample", type(sample).__name__)
            return
        self._send(item, out)
        if self.on_fusion_event is not None:
            for event in out.events:  # a filter's recovery, or a scan's map rebuild
                self.on_fusion_event(event)
        if is_scan and self.on_scan is not None:
            self.on_scan(item, out.scan_result, out.pose)

    def _send(self, item: Arrival, out: PipelineOutput) -> None:
        is_scan = isinstance(item.sample, LaserScan)
        pose = out.pose
        if pose is None:
            return
        if is_scan:
            if not (self.live.emit_after_scan and out.update is not None):
                return
        elif not out.emit:
            return
        if self._down and pose.status == PoseStatus.OK:
            pose = dataclasses.replace(pose, status=PoseStatus.DEGRADED)
        if self.gate is not None:
            self.gate.observe(pose.status.value, item.arrival_t)  # type: ignore[attr-defined]
        if is_scan:
            sent_t = self.output.immediate(pose, item)
            self.latency.add(sent_t - item.arrival_t)
        else:
            self.output.cadence(pose, item.arrival_t, item)
        r = self._report
        r.outputs_sent += 1
        r.last_pose = pose
        key = pose.status.value
        r.status_counts[key] = r.status_counts.get(key, 0) + 1
        if self.recorder is not None and self.live.record_poses:
            self.recorder.pose(pose)

    def _on_sent(self, pose: Pose, tag: object, _sent_t: float) -> None:
        if self.on_output is not None:
            self.on_output(tag, pose)  # type: ignore[arg-type]

    # -- health and status ---------------------------------------------------------------
    def _refresh_health(self, now: float) -> None:
        stale = self.live.sensor_stale_s
        health = [s.health() for s in self.sensors]
        down = []
        for h in health:
            seen = self._last_seen.get(h.name, self._t_start)
            if not h.connected or now - seen > stale:
                down.append(h.name)
        self._health = health
        self._down = tuple(down)
        if self.gate is not None:
            self.gate.observe(self.live_status(), now)  # type: ignore[attr-defined]

    def live_status(self) -> str:
        """The pose status, DEGRADED while a sensor is down, INITIALISING before any pose."""
        pose = self._report.last_pose
        status = pose.status.value if pose is not None else PoseStatus.INITIALISING.value
        if self._down and status == PoseStatus.OK.value:
            status = PoseStatus.DEGRADED.value
        return status

    def snapshot(self, now: float | None = None) -> StatusSnapshot:
        now = self._clock() if now is None else now
        pose = self._report.last_pose
        status = self.live_status()
        health = self._health
        return StatusSnapshot(
            elapsed_s=now - self._t_start,
            status=status,
            scan_rates_hz={n: m.rate_hz(now) for n, m in self._scan_rates.items()},
            imu_rate_hz=self._imu_rate.rate_hz(now),
            latency_p50_ms=self.latency.percentile_ms(50),
            latency_p99_ms=self.latency.percentile_ms(99),
            pose=pose,
            bad_frames=sum(h.bad_frames for h in health),
            reconnects=sum(h.reconnects for h in health if h.kind == "scanner"),
            imu_dropped=sum(h.lost for h in health if h.kind == "imu"),
            down=self._down,
        )

    def _show_status(self, now: float) -> None:
        if self.display is not None:
            self.display.show(self.snapshot(now))

    def _shutdown(self) -> None:
        self.output.stop()
        now = self._clock()
        self._show_status(now)  # the last state while everything was still running
        # Stop all sensors at once: each SICK client runs its own stop sequence.
        stoppers = [threading.Thread(target=s.stop, daemon=True) for s in self.sensors]
        for t in stoppers:
            t.start()
        for t in stoppers:
            t.join(10.0)
        self._refresh_health(self._clock())
        if self.display is not None:
            self.display.finish()
        r = self._report
        r.duration_s = now - self._t_start
        r.sensors = list(self._health)
        r.hub_discarded = self.hub.discarded
        if self.latency.all is not None:
            r.scan_latency_s = list(self.latency.all)
        stats = getattr(self.sender, "stats", None)
        if stats is not None:
            r.telegram_errors = int(getattr(stats, "errors", 0))
        if self.recorder is not None:
            self.recorder.close()
            r.recorder = self.recorder.counts()
