"""LandingService: the landing assist per output, in the console process.

Fed by the session's ``output`` listener, which runs on the channel reader thread and must
not block: it only drops the newest output into a latest-only slot and wakes the worker.
The worker runs :meth:`LandingAssist.update` on it (so under load it skips to the newest
output; the assist's pose history is kept at 10 Hz anyway), keeps the latest solution for
``GET /api/v1/landing``, and at :data:`PUBLISH_HZ` hands it to the ``landing`` stream channel
and draws the gangway in the 3-D view. When no output comes (link lost, real-time process
hung) it re-assesses the last one every :data:`IDLE_S` with that instant event named, so the
verdict never stays calm on old data.

The landing point: the operator's requested point (L, m) is kept in the console state store
(``landing_point``), snapped to the nearest landmark of the current map when asked, re-snapped
whenever the map moves, and each change is an event (stored, on the ``events`` channel and in
the active recording).
"""

from __future__ import annotations

import logging
import math
import threading
import time
from typing import Any

import numpy as np

from lru_core.assist import GangwayReport, LandingAssist, snap_to_landmark
from lru_core.assist.gangway import JOINTS
from lru_core.config.assist import AssistConfig
from lru_core.telegrams.json_state import pose_from_json_state

log = logging.getLogger(__name__)

PUBLISH_HZ = 10.0
"""Rate of the ``landing`` stream channel and of the gangway in the 3-D view, Hz."""
IDLE_S = 0.5
"""With no output for this long the last one is re-assessed with the event named, s."""
STALE_S = 1.0
"""An output older than this (on the arrival clock) is an instant event, s."""
RESNAP_PERIOD_S = 1.0
STATE_COLOURS = {"green": (60, 210, 90), "amber": (240, 170, 30), "red": (230, 50, 50)}


class LandingService:
    def __init__(self, ctx: Any, config: AssistConfig | None = None) -> None:
        self.ctx = ctx
        self.config = config or ctx.settings.config.assist
        self.assist = LandingAssist(self.config)
        self._lock = threading.Lock()  # the assist and the point, between worker and routes
        self._wake = threading.Event()
        self._slot: dict | None = None
        self._last_output: dict | None = None
        self._last_arrival = -math.inf
        self._map: tuple[np.ndarray, np.ndarray] | None = None
        self._latest: dict[str, Any] | None = None
        self._point: dict[str, Any] | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._unsubscribe: Any = None
        self._next_publish = 0.0
        self._next_resnap = 0.0
        self._gangway_mode: str | None = None
        self.updates = 0

    # --- lifecycle ------------------------------------------------------------------------
    def start(self) -> None:
        stored = self.ctx.store.landing_point()
        if isinstance(stored, dict) and stored.get("point") is not None:
            try:
                self._apply_point(stored)
                self._show_marker(list(stored["point"]))
            except (TypeError, ValueError, KeyError) as err:
                log.warning("stored landing point ignored: %s", err)
        if self.ctx.session is not None:
            self._unsubscribe = self.ctx.session.add_listener(self.listener)
        self._thread = threading.Thread(target=self._run, name="landing-assist", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        self._wake.set()
        if self._unsubscribe is not None:
            try:
                self._unsubscribe()
            except Exception:  # the session may be gone already
                pass
        if self._thread is not None:
            self._thread.join(2.0)

    # --- feeding (channel reader thread: no waiting) ---------------------------------------
    def listener(self, kind: str, payload: Any) -> None:
        if kind == "output" and isinstance(payload, dict):
            self._slot = payload
            self._wake.set()
        elif kind == "scene":
            lines = getattr(payload, "map_lines_l", None)
            arcs = getattr(payload, "map_arcs_l", None)
            if lines is not None and arcs is not None:
                self._map = (np.asarray(lines, float), np.asarray(arcs, float))

    # --- the worker ---------------------------------------------------------------------------
    def _run(self) -> None:
        while not self._stop.is_set():
            woke = self._wake.wait(IDLE_S)
            self._wake.clear()
            if self._stop.is_set():
                return
            payload, self._slot = self._slot, None
            try:
                if payload is not None:
                    self._last_output = payload
                    self._last_arrival = time.monotonic()
                    self._step(payload, ())
                elif self._last_output is not None and not woke:
                    age = time.monotonic() - self._last_arrival
                    event = () if age < STALE_S else (f"no pose output for {age:.1f} s",)
                    self._step(self._last_output, event)
                self._maybe_resnap()
            except Exception:
                log.exception("landing assist step failed")

    def _link(self) -> str | None:
        session = self.ctx.session
        return None if session is None else str(session.link)

    def _step(self, payload: dict, instant: tuple[str, ...]) -> None:
        _, pose = pose_from_json_state(payload)
        gate = payload.get("output_enabled")
        with self._lock:
            solution = self.assist.update(
                pose, output_enabled=None if gate is None else bool(gate), link=self._link(),
                instant=instant,
            )
            body = solution.to_json()
            body["point"] = None if self._point is None else dict(self._point)
            body["gangway_model"] = {
                "pivot_b": [float(v) for v in self.assist.model.pivot_b],
                "slew_axis_b": [float(v) for v in self.assist.model.slew_axis_b],
            }
            self._latest = body
            self.updates += 1
        now = time.monotonic()
        if now >= self._next_publish:
            self._next_publish = now + 1.0 / PUBLISH_HZ
            self._publish(body)

    def _publish(self, body: dict) -> None:
        hub = self.ctx.hub
        if hub is not None:
            hub.on_channel("landing", body)
        scene = self.ctx.scene
        gangway = getattr(scene, "gangway", None)
        if gangway is None:
            return
        joints = {j["name"]: j for j in body["joints"]}
        if not joints or joints["telescope"]["value"] is None:
            gangway.update(None)
            return
        gangway.update(
            {
                "base_b": body["gangway_model"]["pivot_b"],
                "slew_deg": joints["slew"]["value"],
                "luff_deg": joints["luff"]["value"],
                "telescope_m": joints["telescope"]["value"],
                "ok": body["state"] == "green",
                "state": body["state"],
            }
        )

    # --- the landing point ---------------------------------------------------------------
    def _snapped(self, requested: np.ndarray, snap: bool) -> tuple[np.ndarray, str | None, float]:
        if snap and self._map is not None:
            result = snap_to_landmark(requested, *self._map, self.config.snap_radius_m)
            if result is not None:
                return result.point, result.landmark, result.distance_m
        return requested, None, 0.0

    def _apply_point(self, record: dict[str, Any]) -> None:
        point = np.asarray(record["point"], dtype=float).reshape(3)
        with self._lock:
            self.assist.set_landing_point(point)
            self._point = dict(record)

    def set_point(self, point: Any, actor: str | None, *, snap: bool = True) -> dict[str, Any]:
        """Set the landing point (L, m): snapped, stored, logged. Returns the stored record."""
        requested = np.asarray(point, dtype=float).reshape(3)
        if not np.isfinite(requested).all():
            raise ValueError("the landing point must be three finite numbers")
        snapped, landmark, moved = self._snapped(requested, snap)
        record = {
            "requested": [float(v) for v in requested],
            "point": [float(v) for v in snapped],
            "snap": bool(snap),
            "landmark": landmark,
            "snap_distance_m": float(moved),
            "actor": actor,
        }
        self._apply_point(record)
        self.ctx.store.set_landing_point(record)
        x, y, z = record["point"]
        where = f" (snapped {moved:.2f} m to {landmark})" if landmark else ""
        self.ctx.events.record(
            "landing_point",
            f"landing point set at x {x:.2f}, y {y:.2f}, z {z:.2f} m (L){where}",
            actor=actor,
            data=record,
        )
        self._show_marker(record["point"])
        return record

    def clear_point(self, actor: str | None) -> None:
        with self._lock:
            self.assist.set_landing_point(None)
            self._point = None
        self.ctx.store.set_landing_point(None)
        self.ctx.events.record("landing_point", "landing point cleared", actor=actor, data=None)
        self._show_marker(None)

    def _show_marker(self, point: list[float] | None) -> None:
        show = getattr(self.ctx.scene, "show_landing_point", None)
        if show is not None:
            try:
                show(point)
            except Exception:
                log.debug("landing marker not drawn", exc_info=True)

    def _maybe_resnap(self) -> None:
        """Keep a snapped point on its landmark as the map is refined."""
        now = time.monotonic()
        if now < self._next_resnap:
            return
        self._next_resnap = now + RESNAP_PERIOD_S
        record = self._point
        if record is None or not record.get("snap") or self._map is None:
            return
        snapped, landmark, moved = self._snapped(np.asarray(record["requested"], float), True)
        if landmark is None or np.linalg.norm(snapped - np.asarray(record["point"])) < 1e-3:
            return
        record = {**record, "point": [float(v) for v in snapped], "landmark": landmark,
                  "snap_distance_m": float(moved)}
        self._apply_point(record)
        self.ctx.store.set_landing_point(record)
        self._show_marker(record["point"])

    # --- the gangway's own report -------------------------------------------------------
    def report_gangway(self, joints_si: np.ndarray, mode: str, actor: str | None) -> None:
        t = None
        last = self._last_output
        if last is not None and last.get("t") is not None:
            # On the output clock: the report is as old as the newest output plus its age.
            t = float(last["t"]) + (time.monotonic() - self._last_arrival)
        report = GangwayReport(t=t if t is not None else 0.0, joints=joints_si, mode=mode)  # type: ignore[arg-type]
        with self._lock:
            self.assist.report_gangway(report)
        if mode != self._gangway_mode:
            previous, self._gangway_mode = self._gangway_mode, mode
            self.ctx.events.record(
                "gangway",
                f"gangway {mode}" + (f" (was {previous})" if previous else ""),
                actor=actor,
                data={"mode": mode, **{j: float(v) for j, v in zip(JOINTS, joints_si)}},
            )

    # --- reads ------------------------------------------------------------------------------
    def latest(self) -> dict[str, Any]:
        """The newest solution (or, before the first output, what is known)."""
        with self._lock:
            if self._latest is not None:
                return dict(self._latest)
            return {
                "verdict": "NOT POSSIBLE",
                "state": "red",
                "reasons": ["no pose output yet"],
                "point": None if self._point is None else dict(self._point),
                "joints": [],
            }
