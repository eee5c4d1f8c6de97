"""Write a v1 recording as MCAP with the Foxglove schemas, for Foxglove and Lichtblick.

Topics (log time = the row's time on the recording's clock, in ns):

==================  ==========================  ============================================
topic               schema                      from
==================  ==========================  ============================================
/scan/<scanner>     foxglove.LaserScan          ``laser_scans`` (frame ``<scanner>``; RSSI
                                                as intensities where recorded)
/imu                lru.ImuSample (JSON)        ``imu_samples`` (SI; units in the schema)
/pose               foxglove.PoseInFrame        ``poses`` (frame ``level``)
/tf                 foxglove.FrameTransform     ``level → body`` per pose; ``body → sensor``
                                                from the rig at the start and every second
/status             lru.PoseStatus (JSON)       ``poses``: status, flags, sigma, covariance
/events             lru.Event (JSON)            the optional ``events`` table
/truth              foxglove.PoseInFrame        ``truth`` (simulated recordings)
/landmarks          foxglove.SceneUpdate        ``--detections``: the pipeline re-run
==================  ==========================  ============================================

Why foxglove-sdk: its message classes are the Foxglove well-known schemas themselves,
encoded as protobuf in compiled code (about 10× faster than JSON-encoding a 1141-beam scan in
Python, which alone would cap the export near real time × 12), and its MCAP writer is the
reference one. Readers need nothing of ours: every schema is in the file.

A damaged recording exports what is readable: a bad row is skipped, unreadable pages are
read around (:class:`lru_core.recording.RecordingReader` with ``on_bad_row``), a stream that
still fails ends there, and :class:`ExportSummary` lists what was left out.
"""

from __future__ import annotations

import heapq
import json
import os
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import foxglove
import numpy as np
from foxglove.channels import (
    FrameTransformChannel,
    LaserScanChannel,
    PoseInFrameChannel,
    SceneUpdateChannel,
)
from foxglove.mcap import MCAPCompression, MCAPWriteOptions

from ..recording import RecordedPose, RecordingError, RecordingReader
from ..types import LaserScan, Rig
from . import foxglove_messages as fm

STATIC_TF_PERIOD_S = 1.0
"""The rig's ``body → sensor`` transforms are repeated this often, so that a viewer that
seeks into the middle of the file finds them in its look-back window."""

MAX_LISTED_PROBLEMS = 20

Item = tuple[int, int, str, Any]
"""(log time ns, tie-break order, topic, message) of one message to write."""


@dataclass
class ExportSummary:
    """What an export wrote and what it left out."""

    path: Path
    messages: dict[str, int] = field(default_factory=dict)
    """Messages written per topic."""
    problems: list[str] = field(default_factory=list)
    """What was skipped and why, first :data:`MAX_LISTED_PROBLEMS` in full."""
    notes: list[str] = field(default_factory=list)
    """What a user should know that is not a defect of the file (e.g. nothing detected)."""
    problem_count: int = 0
    """Problems met (bad rows, unreadable row ranges, tables that stopped), listed or not."""
    pose_source: str = "none"
    """Where /pose, /tf and /status came from: "recording", "re-run" or "none"."""
    t_start: float | None = None
    t_end: float | None = None
    """Exported window on the recording's clock, s."""
    wall_time_s: float = 0.0

    @property
    def data_duration_s(self) -> float:
        if self.t_start is None or self.t_end is None:
            return 0.0
        return self.t_end - self.t_start

    @property
    def real_time_factor(self) -> float:
        return self.data_duration_s / self.wall_time_s if self.wall_time_s > 0 else float("inf")

    def note(self, problem: str) -> None:
        self.problem_count += 1
        if len(self.problems) < MAX_LISTED_PROBLEMS:
            self.problems.append(problem)
        elif len(self.problems) == MAX_LISTED_PROBLEMS:
            self.problems.append("(further problems not listed)")


def export_mcap(
    recording: str | Path,
    out: str | Path,
    *,
    t_from: float | None = None,
    t_to: float | None = None,
    detections: bool = False,
    config: Any = None,
    compression: str = "lz4",
) -> ExportSummary:
    """Export ``recording`` to the MCAP file ``out`` (replaced if it exists).

    Args:
        recording: A v1 recording (.sqlite).
        out: The MCAP file to write; written beside it first and renamed when complete.
        t_from: Start of the window, s after the recording's first sensor sample.
        t_to: End of the window, s after the recording's first sensor sample.
        detections: Re-run the pipeline over the recording and add /landmarks (and /pose,
            /tf, /status from the re-run when the recording has no poses).
        config: The :class:`lru_core.config.LruConfig` for the re-run (defaults if None).
        compression: "lz4", "zstd" or "none" for the MCAP chunks.

    Raises:
        RecordingError: The file is not a readable recording at all (nothing to export), or
            the window is empty by construction (``t_to < t_from``).
        OSError: ``out`` cannot be written (the message names it).
    """
    started = time.perf_counter()
    out = Path(out)
    summary = ExportSummary(path=out)
    with RecordingReader(recording) as reader:
        try:
            span = reader.time_span()
        except RecordingError as err:
            span = None  # the window and the rig's transforms need it; the rows do not
            summary.note(f"time span unreadable, no window and no rig transforms: {err}")
        if span is not None:
            t0 = span[0]
            summary.t_start = span[0] if t_from is None else t0 + t_from
            summary.t_end = span[1] if t_to is None else min(span[1], t0 + t_to)
        if t_from is not None and t_to is not None and t_to < t_from:
            raise RecordingError(f"--to ({t_to} s) is before --from ({t_from} s)")
        window = (
            (summary.t_start, summary.t_end) if (t_from, t_to) != (None, None) else (None, None)
        )

        rerun: _Rerun | None = None
        if detections:
            rerun = _rerun_pipeline(recording, config, summary)
            if not rerun.scenes:
                summary.notes.append(
                    "--detections: the pipeline re-run detected no landmarks (it levels scans "
                    "with the IMU, so a recording without IMU samples gives none)"
                )

        streams = _streams(reader, summary, window, rerun)
        partial = out.with_name(out.name + ".partial")
        try:
            _write(partial, streams, reader, summary, compression, recording)
            os.replace(partial, out)
        except OSError as err:
            partial.unlink(missing_ok=True)
            raise OSError(f"cannot write {out}: {err.strerror or err}") from None
        except BaseException:
            partial.unlink(missing_ok=True)
            raise
    summary.wall_time_s = time.perf_counter() - started
    return summary


# -- streams -------------------------------------------------------------------------------
@dataclass
class _Rerun:
    poses: list[RecordedPose] = field(default_factory=list)
    scenes: list[tuple[float, str, tuple, Any, tuple[float, float, float], float]] = field(
        default_factory=list
    )
    """Per scan: (t, scanner, landmark views, rpy used, plane normal in L, scan rate)."""


def _rerun_pipeline(recording: str | Path, config: Any, summary: ExportSummary) -> _Rerun:
    """Run the pipeline over the recording as ``lru replay`` does, keeping each scan's
    detected landmarks and the emitted poses."""
    # Here, not at the top: the pipeline loads the numba kernels (seconds), which an export
    # without --detections never needs.
    from ..config import LruConfig
    from ..runner.replay import replay
    from ..sources import RecordingSource

    cfg = config if config is not None else LruConfig()
    rerun = _Rerun()
    normals = {"xy": (0.0, 0.0, 1.0), "xz": (0.0, 1.0, 0.0)}

    def collect(sample: Any, output: Any) -> None:
        if output.pose is not None and output.emit:
            p = output.pose
            rerun.poses.append(
                RecordedPose(
                    t=p.t,
                    position=p.position,
                    rpy=p.rpy,
                    velocity=p.velocity,
                    status=p.status.value,
                    covariance=p.covariance,
                    extra=_axis_flags(p),
                )
            )
        res = output.scan_result
        if isinstance(sample, LaserScan) and res is not None:
            rerun.scenes.append(
                (
                    res.t,
                    res.scanner,
                    res.landmarks,
                    res.rpy_used,
                    normals[res.projection],
                    sample.scan_rate_hz,
                )
            )

    try:
        replay(RecordingSource(Path(recording)), cfg.pipeline, on_output=collect)
    except RecordingError as err:
        summary.note(f"landmarks: the pipeline re-run stopped early: {err}")
    return rerun


def _axis_flags(pose: Any) -> dict[str, Any]:
    """Per-axis status and whether each axis was measured, as the JSON telegram's ``axes``
    object, for a pipeline that reports them (``Pose.axes()``); empty otherwise."""
    axes = getattr(pose, "axes", None)
    if not callable(axes):
        return {}
    return {
        "axes": {
            name: {"status": getattr(status, "value", status), "measured": bool(measured)}
            for name, (status, measured) in axes().items()
        }
    }


class _TopicStreams:
    """One time-ordered message iterator per source table of a recording, inside a window."""

    def __init__(
        self, reader: RecordingReader, summary: ExportSummary,
        window: tuple[float | None, float | None],
    ) -> None:
        self.reader = reader
        self.summary = summary
        self.t_min, self.t_max = window

    def bad_row(self, err: RecordingError) -> None:
        self.summary.note(f"skipped: {err}")

    def inside(self, t: float) -> bool:
        return (self.t_min is None or t >= self.t_min) and (self.t_max is None or t <= self.t_max)

    def scans(self) -> Iterator[Item]:
        for scan in self.reader.iter_scans(self.bad_row, self.t_min, self.t_max):
            ns = fm.to_ns(scan.t)
            yield ns, 3, f"/scan/{scan.scanner}", fm.laser_scan(scan, ns)

    def imu(self) -> Iterator[Item]:
        for sample in self.reader.iter_imu(self.bad_row, self.t_min, self.t_max):
            ns = fm.to_ns(sample.t)
            yield ns, 2, "/imu", fm.imu_json(sample, ns)

    def poses(self, rows: Iterable[RecordedPose]) -> Iterator[Item]:
        for batch in _batched(rows, 256):  # quaternions a batch at a time, in numpy
            positions = np.array([p.position for p in batch]).tolist()
            quaternions = fm.rpy_to_quaternions([p.rpy for p in batch]).tolist()
            for pose, position, quaternion in zip(batch, positions, quaternions):
                ns = fm.to_ns(pose.t)
                transform, pose_message = fm.pose_messages_q(ns, position, quaternion)
                yield ns, 1, "/tf", transform
                yield ns, 1, "/pose", pose_message
                yield ns, 1, "/status", fm.status_json(pose, ns)

    def truth(self) -> Iterator[Item]:
        track = self.reader.truth(self.bad_row)
        if track is None:
            return
        keep = np.ones(track.t.shape, dtype=bool)
        if self.t_min is not None:
            keep &= track.t >= self.t_min
        if self.t_max is not None:
            keep &= track.t <= self.t_max
        times = np.round(track.t[keep] * 1e9).astype(np.int64).tolist()
        positions = track.position[keep].tolist()
        quaternions = fm.rpy_to_quaternions(track.rpy[keep]).tolist()
        for ns, position, quaternion in zip(times, positions, quaternions):
            yield ns, 4, "/truth", fm.pose_messages_q(ns, position, quaternion)[1]

    def events(self) -> Iterator[Item]:
        for event in self.reader.events(self.bad_row, self.t_min, self.t_max):
            ns = fm.to_ns(event.t)
            yield ns, 5, "/events", fm.event_json(event, ns)

    def static_tf(self) -> Iterator[Item]:
        summary = self.summary
        if summary.t_start is None or summary.t_end is None:
            return
        sensors = {**self.reader.rig.scanners, **self.reader.rig.imus}
        k = 0
        while True:
            t = summary.t_start + k * STATIC_TF_PERIOD_S
            if t > summary.t_end and k > 0:
                return
            ns = fm.to_ns(t)
            for name, mount in sensors.items():
                yield ns, 0, "/tf", fm.body_to_sensor(ns, name, mount)
            k += 1

    def landmarks(self, scenes: list) -> Iterator[Item]:
        for t, scanner, views, rpy_used, normal, rate in scenes:
            if self.inside(t):
                ns = fm.to_ns(t)
                lifetime = 2.0 / rate
                update = fm.landmarks_update(ns, scanner, views, rpy_used, normal, lifetime)
                yield ns, 6, "/landmarks", update


def _streams(
    reader: RecordingReader,
    summary: ExportSummary,
    window: tuple[float | None, float | None],
    rerun: _Rerun | None,
) -> list[Iterator[Item]]:
    topics = _TopicStreams(reader, summary, window)
    try:
        has_poses = reader.count("poses") > 0
    except RecordingError:
        has_poses = "poses" in reader.tables  # damaged: read what there is
    out = [
        _guard("laser_scans", topics.scans(), summary),
        _guard("imu_samples", topics.imu(), summary),
        _guard("truth", topics.truth(), summary),
        _guard("events", topics.events(), summary),
        _guard("rig", topics.static_tf(), summary),
    ]
    if has_poses:
        summary.pose_source = "recording"
        rows = reader.iter_poses(topics.bad_row, topics.t_min, topics.t_max)
        out.append(_guard("poses", topics.poses(rows), summary))
    elif rerun is not None and rerun.poses:
        summary.pose_source = "re-run"
        rows = (p for p in rerun.poses if topics.inside(p.t))
        out.append(_guard("poses", topics.poses(rows), summary))
    if rerun is not None:
        out.append(_guard("landmarks", topics.landmarks(rerun.scenes), summary))
    return out


def _batched(rows: Iterable[Any], size: int) -> Iterator[list[Any]]:
    """Lists of up to ``size`` rows; rows read before an error are still handed on."""
    batch: list[Any] = []
    try:
        for row in rows:
            batch.append(row)
            if len(batch) == size:
                yield batch
                batch = []
    except RecordingError:
        if batch:
            yield batch
        raise
    if batch:
        yield batch


def _guard(table: str, items: Iterator[Item], summary: ExportSummary) -> Iterator[Item]:
    """End a stream, not the export, when its table stops being readable."""
    last: int | None = None
    try:
        for item in items:
            last = item[0]
            yield item
    except RecordingError as err:
        after = "" if last is None else f" after t = {last / 1e9:.3f} s"
        summary.note(f"{table}: stopped reading{after}: {err}")


# -- writing -------------------------------------------------------------------------------
_TYPED_CHANNELS: dict[str, Callable[..., Any]] = {
    "/pose": PoseInFrameChannel,
    "/truth": PoseInFrameChannel,
    "/tf": FrameTransformChannel,
    "/landmarks": SceneUpdateChannel,
}
_JSON_SCHEMAS = {
    "/imu": (fm.IMU_SCHEMA_NAME, fm.IMU_SCHEMA),
    "/status": (fm.STATUS_SCHEMA_NAME, fm.STATUS_SCHEMA),
    "/events": (fm.EVENT_SCHEMA_NAME, fm.EVENT_SCHEMA),
}
_COMPRESSION = {"lz4": MCAPCompression.Lz4, "zstd": MCAPCompression.Zstd, "none": None}


def _write(
    path: Path,
    streams: list[Iterator[Item]],
    reader: RecordingReader,
    summary: ExportSummary,
    compression: str,
    recording: str | Path,
) -> None:
    if compression not in _COMPRESSION:
        raise ValueError(
            f"compression must be one of {', '.join(_COMPRESSION)}, got {compression!r}"
        )
    context = foxglove.Context()
    options = MCAPWriteOptions(compression=_COMPRESSION[compression], profile="")
    writer = foxglove.open_mcap(path, allow_overwrite=True, context=context, writer_options=options)
    channels: dict[str, Any] = {}
    counts = summary.messages

    def channel(topic: str) -> Any:
        if topic in _JSON_SCHEMAS:
            name, schema = _JSON_SCHEMAS[topic]
            return foxglove.Channel(
                topic,
                schema=foxglove.Schema(
                    name=name, encoding="jsonschema", data=json.dumps(schema).encode()
                ),
                message_encoding="json",
                context=context,
            )
        factory = LaserScanChannel if topic.startswith("/scan/") else _TYPED_CHANNELS[topic]
        return factory(topic, context=context)

    with writer:
        writer.write_metadata("lru-recording", _metadata(reader, recording, summary))
        for ns, _, topic, message in heapq.merge(*streams, key=lambda item: item[:2]):
            if ns < 0:
                summary.note(f"skipped: a {topic} message at t = {ns / 1e9:.6f} s (before zero)")
                continue
            ch = channels.get(topic)
            if ch is None:
                ch = channels[topic] = channel(topic)
                counts[topic] = 0
            if isinstance(message, dict):
                ch.log(fm.encode_json(message), log_time=ns)
            else:
                ch.log(message, log_time=ns)
            counts[topic] += 1


def _metadata(reader: RecordingReader, recording: str | Path, summary: ExportSummary) -> dict:
    rig: Rig = reader.rig
    meta = {
        "source": str(recording),
        "format": f"{reader.meta.get('format')} v{reader.meta.get('version')}",
        "clock": "log times are the recording's clock (monotonic s) in ns",
        "rig": rig.to_json(),
    }
    for key in ("created_utc", "scenario", "name", "note"):
        if key in reader.meta:
            meta[key] = str(reader.meta[key])
    if summary.t_start is not None:
        meta["window_s"] = f"{summary.t_start:.9f} {summary.t_end:.9f}"
    return meta
