"""Record everything the live path sees, from a background thread.

Sensor threads and the pipeline thread only append to a queue (microseconds); one recorder
thread does the SQLite work, so a slow disk or a commit never delays a scan or a telegram.
:class:`lru_core.recording.RecordingWriter` commits at least every second (WAL), so the file
stays valid if the process is killed.
"""

from __future__ import annotations

import logging
import queue
import threading
from dataclasses import dataclass

from ..recording import RecordingError, RecordingWriter
from ..types import ImuSample, LaserScan, Pose

log = logging.getLogger(__name__)

_STOP = object()


@dataclass(frozen=True)
class RecorderCounts:
    """What the recorder wrote or lost."""

    scans: int
    imu_samples: int
    raw_telegrams: int
    poses: int
    dropped: int
    """Items discarded because the queue was full (the disk could not keep up)."""
    errors: int
    """Items the writer refused (e.g. disk full); the live path keeps running."""
    events: int = 0
    """Rows written to the ``events`` table."""


class LiveRecorder:
    """Queue in front of a :class:`RecordingWriter`; every method is thread-safe and cheap."""

    def __init__(self, writer: RecordingWriter, queue_size: int = 100_000) -> None:
        self.writer = writer
        self._queue: queue.Queue[object] = queue.Queue(maxsize=queue_size)
        self._n = dict.fromkeys(("scans", "imu_samples", "raw_telegrams", "poses", "dropped",
                                 "errors", "events"), 0)
        self._thread = threading.Thread(target=self._run, name="live-recorder", daemon=True)
        self._thread.start()
        self._closed = False

    def scan(self, scan: LaserScan) -> None:
        self._put(("scan", scan))

    def imu(self, sample: ImuSample) -> None:
        self._put(("imu", sample))

    def raw(self, t: float, source: str, data: bytes) -> None:
        """One raw telegram or datagram as received at ``t`` (s) from ``source``."""
        self._put(("raw", t, source, data))

    def pose(self, pose: Pose) -> None:
        self._put(("pose", pose))

    def event(self, t: float, kind: str, message: str, *, actor: str | None = None,
              data: object = None, utc: str | None = None) -> None:
        """An operator or system event for the ``events`` table (see
        :meth:`~lru_core.recording.RecordingWriter.add_event`)."""
        self._put(("event", t, kind, message, actor, data, utc))

    def counts(self) -> RecorderCounts:
        return RecorderCounts(**self._n)

    @property
    def path(self):  # noqa: ANN201 - a Path
        return self.writer.path

    @property
    def closed(self) -> bool:
        return self._closed

    def close(self, timeout: float = 10.0) -> None:
        """Write what is queued, then close the file."""
        if self._closed:
            return
        self._closed = True
        self._queue.put(_STOP)
        self._thread.join(timeout)
        self.writer.close()

    def _put(self, item: tuple) -> None:
        if self._closed:
            return
        try:
            self._queue.put_nowait(item)
        except queue.Full:
            self._n["dropped"] += 1

    def _run(self) -> None:
        w = self.writer
        n = self._n
        while True:
            item = self._queue.get()
            if item is _STOP:
                return
            kind = item[0]  # type: ignore[index]
            try:
                if kind == "scan":
                    w.write_scan(item[1])  # type: ignore[index]
                    n["scans"] += 1
                elif kind == "imu":
                    w.write_imu(item[1])  # type: ignore[index]
                    n["imu_samples"] += 1
                elif kind == "raw":
                    _, t, source, data = item  # type: ignore[misc]
                    w.write_raw(t, source, data)
                    n["raw_telegrams"] += 1
                elif kind == "event":
                    _, t, ekind, message, actor, data, utc = item  # type: ignore[misc]
                    w.add_event(t, ekind, message, actor=actor, data=data, utc=utc)
                    n["events"] += 1
                else:
                    w.write_pose(item[1])  # type: ignore[index]
                    n["poses"] += 1
            except (RecordingError, ValueError, OSError) as err:
                n["errors"] += 1
                if n["errors"] == 1:
                    log.error("recording %s: %s (further errors only counted)", w.path, err)
            except Exception:  # sqlite3 errors and the like must not end the recording thread
                n["errors"] += 1
                if n["errors"] == 1:
                    log.exception("recording %s failed to write an item", w.path)


class RecorderSwitch:
    """The live path's recording point: forwards to the attached :class:`LiveRecorder`, if any.

    Sensors and the runner always hold the switch, so a recording can start and stop while
    the LRU runs (the console) without rewiring anything; with nothing attached each call is
    one attribute read. :meth:`attach` and :meth:`detach` are thread-safe; detaching returns
    the recorder unclosed, so the caller closes it (which waits for the queue to drain) in
    its own thread, never the pipeline thread.
    """

    def __init__(self) -> None:
        self._active: LiveRecorder | None = None
        self._lock = threading.Lock()
        self._last: LiveRecorder | None = None

    @property
    def active(self) -> LiveRecorder | None:
        """The recorder being written, or None."""
        return self._active

    def attach(self, recorder: LiveRecorder) -> None:
        with self._lock:
            if self._active is not None:
                raise RecordingError(f"already recording to {self._active.path}")
            self._active = self._last = recorder

    def detach(self) -> LiveRecorder | None:
        """Stop forwarding; returns the recorder that was attached (not closed)."""
        with self._lock:
            recorder, self._active = self._active, None
        return recorder

    # -- the recorder interface the sensors and the runner use -------------------------------
    def scan(self, scan: LaserScan) -> None:
        r = self._active
        if r is not None:
            r.scan(scan)

    def imu(self, sample: ImuSample) -> None:
        r = self._active
        if r is not None:
            r.imu(sample)

    def raw(self, t: float, source: str, data: bytes) -> None:
        r = self._active
        if r is not None:
            r.raw(t, source, data)

    def pose(self, pose: Pose) -> None:
        r = self._active
        if r is not None:
            r.pose(pose)

    def event(self, t: float, kind: str, message: str, **kwargs: object) -> None:
        r = self._active
        if r is not None:
            r.event(t, kind, message, **kwargs)  # type: ignore[arg-type]

    def counts(self) -> RecorderCounts | None:
        """Counts of the attached recorder, else of the last one (None if there never was one)."""
        r = self._active or self._last
        return None if r is None else r.counts()

    def close(self) -> None:
        """Detach and close the attached recorder (end of the run)."""
        recorder = self.detach()
        if recorder is not None:
            recorder.close()
