"""Public request and response models of the REST contract v1 (``/api/v1``).

External software is built on these: add fields, never rename them. Units are SI plus
degrees; frames follow :mod:`lru_core.frames`, as in the JSON telegram. Request models forbid
unknown fields, so a typo is a 422 that names it.
"""

from __future__ import annotations

import math
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, StrictBool, field_validator, model_validator

from lru_core.config.preprocess import MAX_BOXES, ScanBox

RECORDING_ID_PATTERN = r"^[0-9]{8}T[0-9]{6}Z(-[0-9]{1,3})?$"
"""Recording ids are made by the server (UTC start time); nothing else names a file."""


class _Request(BaseModel):
    model_config = ConfigDict(extra="forbid")


class _Response(BaseModel):
    model_config = ConfigDict(extra="allow")  # the real-time side may add fields


class Health(BaseModel):
    status: Literal["alive"] = "alive"
    link: str = Field(description="Link to the real-time process: STARTING, ATTACHED or LOST.")


class Ready(BaseModel):
    ready: bool
    status: str | None = Field(description="The pose status (OK, DEGRADED, ...), if known.")
    reasons: list[str] = Field(description="Why it is not ready; empty when ready.")


class SensorStatus(_Response):
    rate_hz: float | None = None
    latency_p50_ms: float | None = None
    latency_p99_ms: float | None = None
    down: bool = False


class PointCounts(_Response):
    kept: int = Field(description="Points inside the boxes in the last scan.")
    dropped: int = Field(description="Points outside the boxes (or in an exclude box).")


class StreamStats(BaseModel):
    clients: int
    frames_sent: int
    frames_dropped: int = Field(description="Frames a slow client skipped (latest-only slot).")
    latency_p50_ms: float | None = Field(description="Sensor arrival → frame sent, recent.")
    latency_p99_ms: float | None = None
    web_latency_p50_ms: float | None = Field(
        None, description="Telegram sent by the real-time process → frame sent: the web "
        "path's share of the latency, recent.")
    web_latency_p99_ms: float | None = None


class ProcessPriority(_Response):
    requested: int | None = Field(None, description="Niceness asked for (null: none).")
    applied: bool = Field(False, description="Whether it was granted.")
    nice: int | None = Field(None, description="The niceness in force.")
    fifo: int | None = Field(None, description="The SCHED_FIFO priority in force (null: the "
                             "normal policy; console.realtime_fifo_priority).")
    detail: str = ""


class Priority(BaseModel):
    realtime: ProcessPriority | None = Field(
        None, description="The real-time process's (console.realtime_nice; negative needs "
        "root or CAP_SYS_NICE).")
    web: ProcessPriority | None = Field(
        None, description="Set only when the real-time process's was refused: the web "
        "process lowered its own instead (console.web_nice_fallback).")


class Status(_Response):
    status: str | None = Field(None, description="Pose status of the last output.")
    sensors: dict[str, SensorStatus] = Field(default_factory=dict)
    contamination: Any = Field(None, description="Window contamination per scanner.")
    reconnects: Any = Field(None, description="Sensor reconnections since start.")
    bad_frames: Any = Field(None, description="Malformed sensor telegrams since start.")
    imu_dropped: Any = Field(None, description="IMU samples lost since start.")
    output_enabled: bool = Field(False, description="The output gate.")
    recording: str | None = Field(None, description="Id of the active recording, or null.")
    source: str | None = Field(None, description="live, simulate or replay.")
    points: dict[str, PointCounts] = Field(default_factory=dict)
    link: str = Field(description="STARTING, ATTACHED or LOST (the real-time process).")
    rt_pid: int | None = None
    restarts: int = Field(0, description=(
        "Real-time processes the supervisor started to replace one that ended (whether it "
        "started that one or re-attached to it), since this web process started."))
    stream: StreamStats | None = None
    priority: Priority | None = None


class Pose(_Response):
    """The latest output, as the JSON telegram's ``lru.state`` v1 object."""

    type: Literal["lru.state"] = "lru.state"
    version: int = 1
    seq: int
    t: float | None
    status: str
    x: float | None
    y: float | None
    z: float | None
    roll_deg: float | None
    pitch_deg: float | None
    yaw_deg: float | None
    vx: float | None
    vy: float | None
    vz: float | None
    wx_deg_s: float | None
    wy_deg_s: float | None
    wz_deg_s: float | None
    covariance: list[list[float | None]]
    output_enabled: bool | None = None


class BoxesOut(BaseModel):
    scanners: dict[str, list[ScanBox]] = Field(description="The box list in force per scanner.")


class BoxesIn(_Request):
    scanner: str = Field(min_length=1, max_length=64, description="Scanner name of the rig.")
    boxes: list[ScanBox] = Field(
        min_length=1, max_length=MAX_BOXES,
        description=f"Include and exclude boxes, at most {MAX_BOXES}, at least one include.",
    )

    @field_validator("boxes")
    @classmethod
    def _one_include(cls, boxes: list[ScanBox]) -> list[ScanBox]:
        if not any(b.kind == "include" for b in boxes):
            raise ValueError("needs at least one include box (without one every point is dropped)")
        return boxes


class OutputIn(_Request):
    enabled: StrictBool


class OutputOut(BaseModel):
    output_enabled: bool


class RecordingIn(_Request):
    name: str | None = Field(None, max_length=80, description="Operator's name for it.")
    note: str | None = Field(None, max_length=2000)

    @field_validator("name", "note")
    @classmethod
    def _printable(cls, value: str | None) -> str | None:
        if value is not None and not value.replace("\n", " ").isprintable():
            raise ValueError("must be printable text")
        return value.strip() or None if value is not None else None


class Recording(BaseModel):
    id: str
    name: str | None
    note: str | None
    start_utc: str
    duration_s: float | None
    size_bytes: int | None = Field(description="File size (WAL included); null if missing.")
    scanners: list[str]
    status: Literal["recording", "complete", "interrupted"]


class Recordings(BaseModel):
    recordings: list[Recording]
    active: str | None
    free_gb: float = Field(description="Free space in console.recordings_dir, GB.")
    min_free_gb: float


class ReplayIn(_Request):
    action: Literal["play", "pause", "seek"]
    t: float | None = Field(None, ge=0.0, description="Seek target on the recording's clock, s.")
    speed: float | None = Field(None, gt=0.0, le=100.0, description="Replay speed factor.")

    @field_validator("t", "speed")
    @classmethod
    def _finite(cls, value: float | None) -> float | None:
        if value is not None and not math.isfinite(value):
            raise ValueError("must be finite")
        return value

    @model_validator(mode="after")
    def _seek_needs_t(self) -> "ReplayIn":
        if self.action == "seek" and self.t is None:
            raise ValueError("t: seek needs a time t")
        return self


class Event(BaseModel):
    id: int
    utc: str
    kind: str
    actor: str | None
    message: str
    data: Any = None
    level: Literal["info", "warning", "alarm"] = Field(
        "info", description="alarm: every output gate change, the real-time link lost, a "
        "recording stopped by low disk space or cut off; warning: a refused gate switch, a "
        "failed login, a filter recovery, a reference reset; else info.")


class Events(BaseModel):
    events: list[Event]
    last_id: int | None = Field(description="Pass as ?since= to get only newer events.")


class NoteIn(_Request):
    message: str = Field(min_length=1, max_length=2000)
    data: dict[str, Any] | None = None


class LoginIn(_Request):
    token: str = Field(min_length=1, max_length=200)


class Me(BaseModel):
    name: str | None = Field(description="Token name, or null when anonymous.")
    role: Literal["viewer", "operator", "control"] | None
    via: Literal["token", "cookie", "anonymous"]
    expires_utc: str | None = None
    anonymous_read: bool = Field(description="Whether reads need no login here.")


class Scene(BaseModel):
    viser_port: int | None = Field(description="Port of the 3-D view (viser), null if off.")


class CommandResult(_Response):
    ok: bool = True
