"""A recording fed to the live path in real time: the console's ``--replay`` source.

:class:`PacedReplay` reads a v1 recording in time order (the order ``lru replay`` steps it)
and hands each sample to the :class:`~lru_core.live.hub.SampleHub` when it is due: a sample
stamped ``t`` leaves at ``wall_anchor + (t − t_anchor) / speed``. Everything downstream is
the live path unchanged (runner, output stage, telegrams, recorder, console channel), so a
replay exercises what runs on the vessel. It offers the same face as the live sensors: one
:class:`~lru_core.live.sensors.LiveSensor` view per scanner and IMU of the recording's rig,
with its own health, so rates and "down" flags work as live.

Deterministic content: the samples are the recording's, in its order, whatever the pacing,
the machine's speed or a pause (the pacing only decides *when* each one leaves), so the live
runner's IMU-cadence poses equal ``lru replay``'s bit for bit. That order puts a scan at its
first-beam time, before the IMU samples of its sweep (live, it arrives after its last beam),
so its filter update comes with the next IMU steps and no extra after-scan pose is sent. Times keep
increasing for the pipeline and the telegrams: after a loop or a seek the samples continue
``1 / imu rate`` after the last one sent (a time offset is added), and ``on_discontinuity``
is called *before* the first of them so that the session resets the pipeline (the motion
jumps there; a filter must not bridge it).

Controls (any thread): :meth:`play`, :meth:`pause`, :meth:`seek` (seconds from the
recording's start), :meth:`set_speed`; :meth:`state` reports them.
"""

from __future__ import annotations

import dataclasses
import logging
import sqlite3
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any, Literal

from ..recording import RecordingError, RecordingReader
from ..types import ImuSample, LaserScan, SensorSample
from .hub import SampleHub
from .sensors import SensorHealth

log = logging.getLogger(__name__)

Clock = Callable[[], float]
MAX_SPEED = 100.0
"""Fastest replay speed accepted (× real time)."""
_IDLE_WAIT_S = 0.05
"""Longest sleep between control checks, s (pause, seek and stop react within this)."""


def _time_span(path: Path) -> tuple[float, float]:
    """First and last sample time of a recording, s (indexed MIN/MAX, no full scan)."""
    try:
        db = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
        try:
            spans = [db.execute(f"SELECT MIN(t), MAX(t) FROM {table}").fetchone()
                     for table in ("laser_scans", "imu_samples")]
        finally:
            db.close()
    except sqlite3.DatabaseError as err:
        raise RecordingError(f"{path} is corrupt or unreadable: {err}") from None
    starts = [s for s, _ in spans if s is not None]
    ends = [e for _, e in spans if e is not None]
    if not starts:
        raise RecordingError(f"{path} has no sensor samples to replay")
    return float(min(starts)), float(max(ends))


class ReplayedSensor:
    """One sensor of the recording, as the live runner sees a sensor (health, start, stop)."""

    def __init__(self, replay: "PacedReplay", name: str, kind: Literal["scanner", "imu"]) -> None:
        self.name = name
        self.kind = kind
        self._replay = replay
        self.samples = 0

    def start(self) -> None:
        self._replay.start()

    def stop(self) -> None:
        self._replay.stop()

    def health(self) -> SensorHealth:
        r = self._replay
        return SensorHealth(
            name=self.name, kind=self.kind, connected=r.running and not r.ended,
            samples=self.samples, bad_frames=0, lost=0, reconnects=0, clock_jumps=0,
            detail="paused" if r.paused else ("ended" if r.ended else ""),
        )


class PacedReplay:
    """Feeds a recording to a hub in real time (see the module docstring).

    Args:
        path: The v1 recording.
        hub: Where the samples go (the live runner's).
        speed: × real time, 0 < speed ≤ :data:`MAX_SPEED`.
        loop: Start again at the end (else the sensors end and go stale).
        recorder: Anything with ``scan()``/``imu()`` (the session's recorder switch), so a
            recording made during a replay holds what was fed.
        on_discontinuity: ``fn(reason)`` before the first sample after a loop or a seek.
        paused: Start paused.
        clock: Monotonic clock, s.
    """

    def __init__(
        self,
        path: str | Path,
        hub: SampleHub,
        *,
        speed: float = 1.0,
        loop: bool = False,
        recorder: Any = None,
        on_discontinuity: Callable[[str], None] | None = None,
        paused: bool = False,
        clock: Clock = time.monotonic,
    ) -> None:
        self.path = Path(path)
        with RecordingReader(self.path) as reader:  # validates the file up front
            self.rig = reader.rig
        self.t_first, self.t_last = _time_span(self.path)
        self.duration_s = self.t_last - self.t_first
        self._check_speed(speed)
        self.hub = hub
        self.loop = loop
        self.recorder = recorder
        self.on_discontinuity = on_discontinuity
        self._clock = clock
        self._step_s = 0.01
        """Gap between the last sample before a loop or seek and the first after, s."""
        self._views = {name: ReplayedSensor(self, name, "scanner") for name in self.rig.scanners}
        self._views.update({name: ReplayedSensor(self, name, "imu") for name in self.rig.imus})
        self._cond = threading.Condition()
        self._speed = float(speed)
        self._paused = paused
        self._seek_to: float | None = None
        self._stop = False
        self._thread: threading.Thread | None = None
        self._position = self.t_first
        """Recording time of the last sample sent (or of the seek target), s."""
        self._anchor: tuple[float, float] | None = None
        """(wall time, recording time) the pacing counts from; None: anchor at the next."""
        self.offset_s = 0.0
        """Added to every sample time (grows at each loop or seek), s."""
        self.loops = 0
        self.sent = 0
        self.ended = False
        self.error: BaseException | None = None

    @staticmethod
    def _check_speed(speed: float) -> None:
        if not 0.0 < speed <= MAX_SPEED:
            raise ValueError(f"replay speed must be in (0, {MAX_SPEED:g}], got {speed}")

    def sensors(self) -> list[ReplayedSensor]:
        """One live-sensor view per scanner and IMU of the recording's rig."""
        return list(self._views.values())

    # -- controls (any thread) ---------------------------------------------------------------
    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    @property
    def paused(self) -> bool:
        return self._paused

    def play(self) -> None:
        with self._cond:
            if self._paused:
                self._paused = False
                self._anchor = None  # continue from where it paused, not from the old anchor
            self._cond.notify_all()

    def pause(self) -> None:
        with self._cond:
            self._paused = True
            self._cond.notify_all()

    def seek(self, t: float) -> None:
        """Continue from ``t`` s after the recording's first sample (clamped to its span)."""
        if t != t:  # nan
            raise ValueError("seek time must be a number")
        with self._cond:
            self._seek_to = self.t_first + min(max(0.0, float(t)), self.duration_s)
            self._position = self._seek_to
            self.ended = False
            self._cond.notify_all()

    def set_speed(self, speed: float) -> None:
        self._check_speed(speed)
        with self._cond:
            self._speed = float(speed)
            self._anchor = None
            self._cond.notify_all()

    def state(self) -> dict[str, Any]:
        """``t`` (s from the start), ``duration_s``, ``speed``, ``paused``, ``loop``,
        ``loops``, ``ended``."""
        with self._cond:
            return {
                "t": round(self._position - self.t_first, 6),
                "duration_s": self.duration_s,
                "speed": self._speed,
                "paused": self._paused,
                "loop": self.loop,
                "loops": self.loops,
                "ended": self.ended,
            }

    # -- lifecycle ---------------------------------------------------------------------------
    def start(self) -> None:
        with self._cond:
            if self._thread is not None:
                return
            self._thread = threading.Thread(target=self._run, name="paced-replay", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        with self._cond:
            self._stop = True
            self._cond.notify_all()
        thread = self._thread
        if thread is not None and thread is not threading.current_thread():
            thread.join(5.0)

    close = stop

    # -- the feeding thread ------------------------------------------------------------------
    def _samples_from(self, t_start: float | None) -> Iterator[SensorSample]:
        reader = RecordingReader(self.path)
        try:
            for sample in reader.iter_samples():
                if t_start is None or sample.t >= t_start:
                    yield sample
        finally:
            reader.close()

    def _run(self) -> None:
        try:
            self._feed()
        except BaseException as err:  # surfaced in state and health, never silently lost
            self.error = err
            log.exception("replay of %s failed", self.path)
        finally:
            self.ended = True

    def _feed(self) -> None:
        samples = self._samples_from(None)
        held: SensorSample | None = None
        """The next sample to send; kept across a pause, dropped by a seek."""
        last_fed_t: float | None = None
        pending_jump: str | None = None
        while True:
            with self._cond:
                if self._stop:
                    return
                if self._seek_to is not None:
                    samples.close()
                    samples = self._samples_from(self._seek_to)
                    self._seek_to = None
                    self._anchor = None
                    held = None
                    pending_jump = "seek"
                if self._paused:
                    self._cond.wait(_IDLE_WAIT_S)
                    continue
            if held is None:
                held = next(samples, None)
                if held is None:
                    if self.loop:
                        samples = self._samples_from(None)
                        with self._cond:
                            self.loops += 1
                            self._anchor = None
                        pending_jump = "loop"
                    else:
                        self.ended = True
                        with self._cond:
                            while not self._stop and self._seek_to is None:
                                self._cond.wait(_IDLE_WAIT_S)
                    continue
                if pending_jump is not None and last_fed_t is not None:
                    # Times keep increasing: continue one IMU step after the last sample sent.
                    self.offset_s = last_fed_t + self._step_s - held.t
            if not self._wait_until_due(held.t):
                continue  # stopped, paused or sought while waiting: look again
            if pending_jump is not None:
                if self.on_discontinuity is not None:
                    self.on_discontinuity(pending_jump)
                pending_jump = None
            fed = held if self.offset_s == 0.0 else dataclasses.replace(
                held, t=held.t + self.offset_s)
            self._put(fed)
            last_fed_t = fed.t
            with self._cond:
                self._position = held.t
            held = None

    def _wait_until_due(self, t: float) -> bool:
        """Sleep until recording time ``t`` is due; False if a control changed meanwhile
        (then the sample is looked at again, since a seek replaces it)."""
        with self._cond:
            if self._anchor is None:
                self._anchor = (self._clock(), t)
            while True:
                if self._stop or self._paused or self._seek_to is not None:
                    return self._seek_to is None and not self._stop and not self._paused
                wall0, t0 = self._anchor
                wait = wall0 + (t - t0) / self._speed - self._clock()
                if wait <= 0:
                    return True
                self._cond.wait(min(wait, _IDLE_WAIT_S))
                if self._anchor is None:  # speed changed: re-anchor at this sample
                    self._anchor = (self._clock(), t)

    def _put(self, sample: SensorSample) -> None:
        self.hub.put(sample, self._clock())
        self.sent += 1
        if isinstance(sample, LaserScan):
            view = self._views.get(sample.scanner)
            if self.recorder is not None:
                self.recorder.scan(sample)
        else:
            assert isinstance(sample, ImuSample)
            view = self._views.get(sample.imu)
            if self.recorder is not None:
                self.recorder.imu(sample)
        if view is not None:
            view.samples += 1
