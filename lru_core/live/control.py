"""Runtime commands of a live session: the output gate, recordings, events, boxes, the
reference and the replay.

:class:`LiveControl` is what the console's real-time process calls for each command it
receives. Each method is called from a command thread (never the pipeline thread), returns
a JSON-able result and raises :class:`CommandRefused` with a message for the operator. The
rule for the real-time path: anything that touches the pipeline runs on the pipeline thread
between two samples (:meth:`~lru_core.live.runner.LiveRunner.submit`), and anything slow
(opening or closing a recording file) runs in the calling thread, so that a command never
delays a sample or a telegram.
"""

from __future__ import annotations

import threading
from collections.abc import Sequence
from concurrent.futures import TimeoutError as FutureTimeout
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..recording import RecordingError
from .gate import GateRefused

if TYPE_CHECKING:
    from .session import LiveSession

_PIPELINE_TIMEOUT_S = 2.0
"""How long a command waits for the pipeline thread to run its part, s."""


class CommandRefused(Exception):
    """A command that was not carried out; the message says why."""


class LiveControl:
    """The commands of one running :class:`~lru_core.live.session.LiveSession`."""

    def __init__(self, session: "LiveSession") -> None:
        self.session = session
        self._recording_lock = threading.Lock()
        self.recording_info: dict[str, Any] | None = None
        """``{path, name, note, started_utc}`` of the recording being written, or None."""

    @property
    def _runner(self) -> Any:
        runner = self.session.runner
        if runner is None:
            raise CommandRefused("the live session is not running")
        return runner

    def _on_pipeline(self, fn: Any) -> Any:
        future = self._runner.submit(fn)
        try:
            return future.result(_PIPELINE_TIMEOUT_S)
        except FutureTimeout:
            raise CommandRefused("the pipeline did not take the command in time") from None

    # -- the output gate ---------------------------------------------------------------------
    def set_output(self, enabled: bool, *, actor: str | None = None) -> dict[str, Any]:
        gate = self.session.gate
        if gate is None:
            raise CommandRefused("this run has no output gate: every telegram is valid")
        try:
            changed = gate.request(bool(enabled), actor=actor)
        except GateRefused as err:
            raise CommandRefused(str(err)) from None
        return {"enabled": gate.enabled, "changed": changed}

    # -- recordings ----------------------------------------------------------------------------
    def start_recording(self, path: str | Path, *, name: str | None = None,
                        note: str | None = None, actor: str | None = None) -> dict[str, Any]:
        """Start writing a new v1 file (rig, config, the boxes in force as an event)."""
        path = Path(path)
        with self._recording_lock:
            if self.session.recorder.active is not None:
                raise CommandRefused(
                    f"already recording to {self.session.recorder.active.path}; stop it first")
            if path.exists():
                raise CommandRefused(f"{path.name} exists already")
            meta = {k: v for k, v in (("name", name), ("note", note)) if v}
            try:
                recorder = self.session.new_recorder(path, extra_meta=meta)
            except (RecordingError, OSError) as err:
                raise CommandRefused(f"cannot start the recording: {err}") from None
            self.session.recorder.attach(recorder)
            from .events import utc_now

            self.recording_info = {"path": str(path), "name": name, "note": note,
                                   "started_utc": utc_now()}
        self.session.events.emit("recording", f"recording started: {path.name}", actor=actor,
                                 data={"path": str(path), "name": name, "note": note})
        boxes = self.boxes()
        if boxes:
            self.session.events.emit("boxes", "boxes in force at the start of the recording",
                                     actor="system", data={"boxes": boxes})
        return {"path": str(path)}

    def stop_recording(self, *, actor: str | None = None, reason: str = "requested"
                       ) -> dict[str, Any]:
        with self._recording_lock:
            active = self.session.recorder.active
            if active is None:
                raise CommandRefused("no recording is running")
            # The event goes into the file it is about, before the file closes.
            self.session.events.emit("recording", f"recording stopped ({reason}): "
                                     f"{active.path.name}", actor=actor,
                                     data={"path": str(active.path), "reason": reason})
            recorder = self.session.recorder.detach()
            self.recording_info = None
        assert recorder is not None
        recorder.close()  # waits for its queue to drain: this thread, not the pipeline's
        counts = recorder.counts()
        return {"path": str(recorder.path), "scans": counts.scans,
                "imu_samples": counts.imu_samples, "dropped": counts.dropped,
                "errors": counts.errors}

    # -- events --------------------------------------------------------------------------------
    def add_event(self, kind: str, message: str, *, actor: str | None = None,
                  data: dict[str, Any] | None = None) -> dict[str, Any]:
        if not kind or not isinstance(kind, str) or not isinstance(message, str):
            raise CommandRefused("an event needs a kind and a message")
        event = self.session.events.emit(kind, message, actor=actor, data=data)
        return {"t": event.t, "utc": event.utc,
                "recorded": self.session.recorder.active is not None}

    # -- boxes ---------------------------------------------------------------------------------
    def boxes(self) -> dict[str, list[dict[str, Any]]]:
        """The boxes in force per scanner as ScanBox dicts ({} before the pipeline has them)."""
        pipeline = self.session.runner.pipeline if self.session.runner else self.session.pipeline
        boxes_of = getattr(pipeline, "boxes", None)
        if not callable(boxes_of):
            return {}
        return {name: [b.model_dump(mode="json") for b in boxes_of(name)]
                for name in self.session.rig.scanners}

    def set_boxes(self, scanner: str, boxes: Sequence[Any], *, actor: str | None = None
                  ) -> dict[str, Any]:
        """Validate here (this thread), apply on the pipeline thread (atomically at that
        scanner's next scan)."""
        try:
            from ..config.preprocess import ScanBox  # type: ignore[attr-defined]
        except ImportError:
            raise CommandRefused("this LRU's pipeline has no settable boxes") from None
        rig = self.session.rig
        if scanner not in rig.scanners:
            raise CommandRefused(f"{scanner!r} is not a scanner of the rig "
                                 f"({', '.join(rig.scanners)})")
        try:
            parsed = [b if isinstance(b, ScanBox) else ScanBox.model_validate(b) for b in boxes]
        except ValueError as err:
            raise CommandRefused(f"invalid boxes for {scanner}: {err}") from None

        def apply() -> None:
            self._runner.pipeline.set_boxes(scanner, parsed)

        try:
            self._on_pipeline(apply)
        except (ValueError, TypeError) as err:
            raise CommandRefused(f"invalid boxes for {scanner}: {err}") from None
        dumped = [b.model_dump(mode="json") for b in parsed]
        self.session.events.emit("boxes", f"{len(dumped)} box(es) set for {scanner}",
                                 actor=actor, data={"scanner": scanner, "boxes": dumped})
        return {"scanner": scanner, "boxes": dumped}

    # -- the reference -------------------------------------------------------------------------
    def reset_reference(self, *, actor: str | None = None) -> dict[str, Any]:
        """A fresh pipeline: the filter levels again and the next scan is the new reference.
        The output gate goes off first (its own event)."""
        if self.session.gate is not None:
            self.session.gate.force_off("reference reset", actor=actor)
        self._on_pipeline(self._runner.reset_pipeline)
        self.session.events.emit("reference", "reference reset: the next usable scan sets "
                                 "a new reference", actor=actor)
        return {"reset": True}

    # -- replay --------------------------------------------------------------------------------
    def replay(self, action: str, *, t: float | None = None, speed: float | None = None,
               actor: str | None = None) -> dict[str, Any]:
        replay = self.session.replay
        if replay is None:
            raise CommandRefused("replay control needs the replay source (--replay)")
        try:
            if speed is not None:
                replay.set_speed(float(speed))
            if action == "play":
                replay.play()
            elif action == "pause":
                replay.pause()
            elif action == "seek":
                if t is None:
                    raise CommandRefused("seek needs t (s from the recording's start)")
                replay.seek(float(t))
            else:
                raise CommandRefused(f"replay action {action!r} is not play, pause or seek")
        except ValueError as err:
            raise CommandRefused(str(err)) from None
        state = replay.state()
        self.session.events.emit("replay", f"replay {action}", actor=actor, data=state)
        return state
