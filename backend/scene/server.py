"""The viser 3-D scene of the console: one thread in the console process, fed with
:class:`~backend.core.scene_frame.SceneFrame` s.

The channel reader hands each frame to :meth:`ConsoleScene.submit`, which only stores it in a
latest-only slot; the scene thread wakes at ``console.scene.rate_hz`` and sends what changed
to the viser clients inside ``server.atomic()``. Nodes are created once and their handles
updated (viser's performance notes): float32 points, uint8 colours.

Scene tree (paths a newcomer can find in the viser client's scene panel)::

    /grid                          10 m grid in L's xy plane
    /scans/<scanner>/points        returns, coloured per scanner and class
    /scans/<scanner>/lines|arcs    detected line segments, arcs as circles at fitted radius
    /map/lines, /map/arcs          the landmark map
    /vessel                        LRU body frame B at its pose
    /vessel/stern                  a simple stern outline
    /vessel/gangway                the gangway (GangwayView; hidden without a solution)
    /trail                         B's origin over the last 10 s
    /boxes/<scanner>/<i>           bounding boxes, translucent (green include, red exclude)
    /boxes/gizmo                   transform controls of the selected box
    /landing/marker                the landing point

Writes from the 3-D view go through callbacks the app wiring supplies (the same functions the
REST routes call). Box moves and sizes: as the actor who unlocked the view with an operator
token in its "Edit" panel. The landing point: the operator arms a pick in the browser panel
(``POST /api/v1/landing/pick``, where the login already is), and the next click on the view
sets it, as that operator (:meth:`ConsoleScene.arm_landing_pick`).
"""

from __future__ import annotations

import logging
import threading
import time
from collections import deque
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import viser

from backend.core.scene_frame import POINT_DROPPED, POINT_LANDMARK, SceneFrame
from lru_core.config.console import ConsoleSceneConfig

from . import geometry
from .gangway import GangwayView

log = logging.getLogger(__name__)

TRAIL_S = 10.0
PICK_RADIUS_M = 0.6
PICK_TIMEOUT_S = 60.0
"""An armed landing pick that saw no click on the structure for this long disarms, s."""
INITIAL_CAMERA_POSITION = (-9.0, -6.0, 7.0)
"""Where a new client's camera starts, L (m): behind and above the LRU..."""
INITIAL_CAMERA_LOOK_AT = (9.0, 0.0, 0.0)
"""...looking toward the target (+x of L)..."""
INITIAL_CAMERA_FOV_DEG = 75.0
"""...with this vertical field of view, °. Tests project points of L with these three."""
SOFTWARE_WEBGL_NOTICE_ID = "webgl-software-rendering"
"""The id of the notification viser's client (1.1, ``BrowserWarning.tsx``) shows, never to
close by itself, when WebGL runs in software (SwiftShader, llvmpipe: a PC without a GPU). In
the panel's small iframe it covers a third of the 3-D view, so each client is told to remove
it as it connects; the panel says the same in one line outside the view (``scene-software``)."""

SCANNER_COLOURS: dict[str, tuple[int, int, int]] = {
    "horizontal": (40, 175, 255),
    "vertical": (255, 150, 40),
}
_EXTRA_COLOURS = [(200, 90, 255), (90, 230, 140), (255, 90, 140)]
DROPPED_GREY = (95, 95, 95)
DIM = 0.45
INCLUDE_COLOUR = (40, 200, 80)
EXCLUDE_COLOUR = (230, 50, 50)
MAP_COLOUR = (235, 235, 120)

WriteBoxes = Callable[[str, list[dict[str, Any]], str], Any]
"""(scanner, ScanBox dicts, actor) → anything; raises with a message on refusal."""
SetLandingPoint = Callable[[tuple[float, float, float], str], Any]
"""(point in L, m; actor) → anything; raises with a message on refusal."""
Authorize = Callable[[str], "str | None"]
"""operator token → actor name when it may write, else None."""


@dataclass
class _LandingPick:
    """An armed landing pick: who armed it, until when (monotonic s)."""

    actor: str
    deadline: float
    timeout_s: float
    misses: int = 0
    """Clicks that hit no scan point (each keeps the pick armed)."""


@dataclass
class SceneCallbacks:
    """What the scene calls to change the console's state. None = that edit is off."""

    write_boxes: WriteBoxes | None = None
    set_landing_point: SetLandingPoint | None = None
    authorize: Authorize | None = None


def scanner_colour(name: str, index: int) -> tuple[int, int, int]:
    """The display colour of a scanner (horizontal blue, vertical orange, others after)."""
    return SCANNER_COLOURS.get(name, _EXTRA_COLOURS[index % len(_EXTRA_COLOURS)])


def point_colours(point_class: np.ndarray, base: tuple[int, int, int]) -> np.ndarray:
    """(N, 3) uint8: landmark inliers in the scanner colour, other kept points dimmed,
    dropped points grey."""
    cls = np.asarray(point_class, dtype=np.uint8)
    bright = np.array(base, dtype=np.float32)
    out = np.empty((cls.shape[0], 3), dtype=np.uint8)
    out[:] = (bright * DIM).astype(np.uint8)
    out[cls == POINT_LANDMARK] = np.array(base, dtype=np.uint8)
    out[cls == POINT_DROPPED] = np.array(DROPPED_GREY, dtype=np.uint8)
    return out


class _ScannerNodes:
    """The nodes of one scanner, created once."""

    def __init__(self, server: viser.ViserServer, name: str, colour: tuple[int, int, int]):
        self.name = name
        self.colour = colour
        base = f"/scans/{name}"
        self.points = server.scene.add_point_cloud(
            f"{base}/points", points=np.zeros((1, 3), np.float32),
            colors=np.zeros((1, 3), np.uint8), point_size=0.18, precision="float32",
            point_shape="circle", point_shading="flat", visible=False,
        )
        self.lines = server.scene.add_line_segments(
            f"{base}/lines", points=np.zeros((1, 2, 3), np.float32), colors=colour,
            thickness=3.0, thickness_units="screen", visible=False,
        )
        self.arcs = server.scene.add_line_segments(
            f"{base}/arcs", points=np.zeros((1, 2, 3), np.float32), colors=colour,
            thickness=3.0, thickness_units="screen", visible=False,
        )
        self.last_t: float | None = None
        self.last_show_dropped: bool | None = None
        self.shown_points = np.zeros((0, 3), np.float32)


def _set_segments(handle: Any, segments: np.ndarray) -> None:
    if segments.shape[0] == 0:
        handle.visible = False
        return
    handle.points = np.ascontiguousarray(segments, dtype=np.float32)
    handle.visible = True


class ConsoleScene:
    """The viser server and the thread that keeps its scene up to date.

    Args:
        config: ``console.scene`` (rate and port).
        host: address viser binds (the console's host).
        callbacks: how edits in the 3-D view reach the backend.
        projections: scanner name → "xy" or "xz" (its levelled plane); guessed from the name
            when missing.
    """

    def __init__(
        self,
        config: ConsoleSceneConfig,
        *,
        host: str = "127.0.0.1",
        callbacks: SceneCallbacks | None = None,
        projections: Mapping[str, str] | None = None,
    ) -> None:
        self.config = config
        self.host = host
        self.callbacks = callbacks or SceneCallbacks()
        self.projections = dict(projections or {})
        self._slot: SceneFrame | None = None
        self._slot_lock = threading.Lock()
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._state_lock = threading.RLock()
        self.server: viser.ViserServer | None = None
        self.frames_applied = 0
        self.latest: SceneFrame | None = None
        self.landing_point_l: tuple[float, float, float] | None = None
        self._actors: dict[int, str] = {}
        self._pick_lock = threading.Lock()
        self._pick: _LandingPick | None = None
        self._pick_outcome: dict[str, Any] = {"message": "not armed", "point": None}
        self._scanners: dict[str, _ScannerNodes] = {}
        self._boxes: dict[str, list[dict[str, Any]]] = {}
        self._box_handles: dict[tuple[str, int], Any] = {}
        self._trail: deque[tuple[float, np.ndarray]] = deque()
        self._map_key: tuple[bytes, bytes] | None = None
        self._selected: tuple[str, int] | None = None
        self._dragging = False
        self._pose = (np.zeros(3), np.zeros(3))

    # ---- life cycle ----
    @property
    def port(self) -> int | None:
        """The port viser really got (it moves on if the configured one is busy)."""
        return None if self.server is None else int(self.server.get_port())

    def start(self) -> None:
        self.server = viser.ViserServer(host=self.host, port=self.config.port, verbose=False)
        self.server.gui.configure_theme(
            dark_mode=True, show_share_button=False, show_logo=False, control_width="medium"
        )
        self.server.scene.set_up_direction("+z")
        self._build_static()
        self._build_gui()
        self.server.gui.main_panel.minimize()  # the panel's iframe is small: the scene first
        self.server.on_client_connect(self._on_client_connect)
        self.server.on_client_disconnect(lambda c: self._actors.pop(c.client_id, None))
        self._thread = threading.Thread(target=self._run, name="lru-scene", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        self._wake.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        if self.server is not None:
            self.server.stop()

    def submit(self, frame: SceneFrame) -> None:
        """Hand over the newest frame (called on the channel reader thread: never blocks)."""
        with self._slot_lock:
            self._slot = frame
        self._wake.set()

    def listener(self, kind: str, payload: Any) -> None:
        """A ``ConsoleSession.add_listener`` callback: keeps the "scene" frames."""
        if kind == "scene" and isinstance(payload, SceneFrame):
            self.submit(payload)

    # ---- the thread ----
    def _run(self) -> None:
        period = 1.0 / self.config.rate_hz
        next_t = time.monotonic()
        while not self._stop.is_set():
            self._wake.wait(timeout=period)
            self._wake.clear()
            self._expire_landing_pick()
            now = time.monotonic()
            if now < next_t:  # at most rate_hz: a faster producer only replaces the slot
                if self._stop.wait(next_t - now):
                    break
            next_t = max(next_t + period, time.monotonic())
            with self._slot_lock:
                frame, self._slot = self._slot, None
            if frame is None:
                continue
            try:
                self.apply(frame)
            except Exception:  # a bad frame must not end the scene
                log.exception("scene update failed")

    def apply(self, frame: SceneFrame) -> None:
        """Send one frame's changes to the clients (the scene thread; tests call it too)."""
        server = self.server
        assert server is not None, "start() first"
        with self._state_lock, server.atomic():
            self.latest = frame
            pos, rpy = geometry.state_pose(frame.state)
            self._pose = (pos, rpy)
            for i, (name, sc) in enumerate(frame.scanners.items()):
                nodes = self._scanners.get(name)
                if nodes is None:
                    nodes = self._scanners[name] = _ScannerNodes(
                        server, name, scanner_colour(name, i)
                    )
                self._update_scanner(nodes, sc)
            self._update_map(frame)
            self._update_vessel(frame.t, pos, rpy)
            self._update_boxes(frame.boxes, pos, rpy[2])
        self.frames_applied += 1

    def _update_scanner(self, nodes: _ScannerNodes, sc: Any) -> None:
        show_dropped = bool(self._gui_show_dropped.value)
        if nodes.last_t == sc.t and nodes.last_show_dropped == show_dropped:
            return  # same scan: don't resend the cloud
        nodes.last_t = sc.t
        nodes.last_show_dropped = show_dropped
        pts = np.asarray(sc.points_l, dtype=np.float32).reshape(-1, 3)
        cls = np.asarray(sc.point_class, dtype=np.uint8).reshape(-1)
        if not show_dropped:
            keep = cls != POINT_DROPPED
            pts, cls = pts[keep], cls[keep]
        nodes.shown_points = pts
        if pts.shape[0] == 0:
            nodes.points.visible = False
        else:
            nodes.points.points = np.ascontiguousarray(pts)
            nodes.points.colors = point_colours(cls, nodes.colour)
            nodes.points.visible = True
        _set_segments(nodes.lines, np.asarray(sc.lines_l, dtype=np.float32).reshape(-1, 2, 3))
        _set_segments(nodes.arcs, geometry.circle_segments(sc.arcs_l))

    def _update_map(self, frame: SceneFrame) -> None:
        lines = np.asarray(frame.map_lines_l, dtype=np.float32).reshape(-1, 2, 3)
        arcs = np.asarray(frame.map_arcs_l, dtype=np.float32).reshape(-1, 7)
        key = (lines.tobytes(), arcs.tobytes())
        show = bool(self._gui_show_map.value)
        if key == self._map_key and self._map_lines.visible == (show and lines.shape[0] > 0):
            return
        self._map_key = key
        _set_segments(self._map_lines, lines)
        _set_segments(self._map_arcs, geometry.circle_segments(arcs))
        if not show:
            self._map_lines.visible = False
            self._map_arcs.visible = False

    def _update_vessel(self, t: float, pos: np.ndarray, rpy: np.ndarray) -> None:
        self._vessel.position = pos
        self._vessel.wxyz = geometry.wxyz_from_rpy(*rpy)
        self._trail.append((t, pos.copy()))
        while self._trail and self._trail[0][0] < t - TRAIL_S:
            self._trail.popleft()
        if self._trail and self._trail[-1][0] < self._trail[0][0]:
            self._trail.clear()  # the source restarted
        if len(self._trail) >= 2:
            p = np.array([q for _, q in self._trail], dtype=np.float32)
            _set_segments(self._trail_node, np.stack([p[:-1], p[1:]], axis=1))

    # ---- boxes ----
    def _axis(self, scanner: str) -> str:
        return geometry.second_axis(scanner, self.projections.get(scanner))

    def _update_boxes(self, boxes: Mapping[str, list[dict[str, Any]]], pos: np.ndarray,
                      yaw: float) -> None:
        server = self.server
        assert server is not None
        changed = dict(boxes) != self._boxes
        self._boxes = {k: [dict(b) for b in v] for k, v in boxes.items()}
        wanted = {(s, i) for s, bl in self._boxes.items() for i in range(len(bl))}
        for key in list(self._box_handles):
            if key not in wanted:
                self._box_handles[key].visible = False
        for scanner, bl in self._boxes.items():
            axis = self._axis(scanner)
            for i, b in enumerate(bl):
                centre, dims, wxyz = geometry.box_placement(b, axis, pos, yaw)
                colour = INCLUDE_COLOUR if b.get("kind") == "include" else EXCLUDE_COLOUR
                h = self._box_handles.get((scanner, i))
                if h is None:
                    h = self._box_handles[(scanner, i)] = server.scene.add_box(
                        f"/boxes/{scanner}/{i}", color=colour, dimensions=tuple(dims),
                        opacity=0.18, cast_shadow=False, receive_shadow=False, side="double",
                    )
                if (self._dragging and self._selected == (scanner, i)):
                    continue  # the gizmo owns it while it is dragged
                h.color = colour
                h.dimensions = tuple(float(d) for d in dims)
                h.position = centre
                h.wxyz = wxyz
                h.visible = True
        if changed:
            self._refresh_box_gui()
        self._place_gizmo()

    def _place_gizmo(self) -> None:
        sel = self._selected
        h = self._box_handles.get(sel) if sel is not None else None
        if h is None or not h.visible:
            self._gizmo.visible = False
            return
        if not self._dragging:
            self._gizmo.position = h.position
            self._gizmo.wxyz = h.wxyz
            axis = self._axis(sel[0])
            self._gizmo.active_axes = (True, axis == "y", axis == "z")
        self._gizmo.visible = True

    def _box_labels(self) -> dict[str, tuple[str, int]]:
        out: dict[str, tuple[str, int]] = {}
        for scanner, bl in self._boxes.items():
            for i, b in enumerate(bl):
                label = f"{scanner} {i + 1}: {b.get('kind')} ({b.get('frame', 'vessel')})"
                if b.get("name"):
                    label += f" {b['name']}"
                out[label] = (scanner, i)
        return out

    def _refresh_box_gui(self) -> None:
        labels = self._box_labels()
        options = ["(none)", *labels]
        if tuple(self._gui_box.options) != tuple(options):
            current = self._gui_box.value
            self._gui_box.options = options
            self._gui_box.value = current if current in options else "(none)"
        self._on_box_selected()

    def _on_box_selected(self, *_: Any) -> None:
        with self._state_lock:
            self._selected = self._box_labels().get(self._gui_box.value)
            b = self._selected_box()
            for key, num in self._gui_fields.items():
                num.disabled = b is None
                if b is not None:
                    num.value = float(b[key])
            if b is not None:
                axis = self._axis(self._selected[0])  # type: ignore[index]
                self._gui_fields["second_min_m"].label = f"{axis} min, m"
                self._gui_fields["second_max_m"].label = f"{axis} max, m"
            self._place_gizmo()

    def _selected_box(self) -> dict[str, Any] | None:
        if self._selected is None:
            return None
        scanner, i = self._selected
        bl = self._boxes.get(scanner, [])
        return bl[i] if i < len(bl) else None

    def _write_selected(self, new_box: dict[str, Any], client: Any) -> None:
        """Replace the selected box with ``new_box`` through the backend."""
        if self._selected is None:
            return
        scanner, i = self._selected
        actor = self._actor(client)
        if actor is None:
            return
        write = self.callbacks.write_boxes
        if write is None:
            self._say(client, "box edits from the 3-D view are not wired in this console")
            return
        boxes = [dict(b) for b in self._boxes.get(scanner, [])]
        if i >= len(boxes):
            return
        boxes[i] = new_box
        try:
            write(scanner, boxes, actor)
        except Exception as exc:  # the backend's refusal, shown as it is
            self._say(client, f"refused: {exc}")
            return
        with self._state_lock:
            self._boxes[scanner] = boxes
        self._say(client, f"box {i + 1} of {scanner} applied")

    def _on_gizmo(self, event: Any) -> None:
        if event.phase == "start":
            self._dragging = True
            return
        with self._state_lock:
            h = self._box_handles.get(self._selected) if self._selected else None
            if h is not None:
                h.position = event.target.position
        if event.phase != "end":
            return
        self._dragging = False
        b = self._selected_box()
        if b is None or self._selected is None:
            return
        pos, rpy = self._pose
        moved = geometry.box_moved_to(
            b, self._axis(self._selected[0]), event.target.position, pos, float(rpy[2])
        )
        self._write_selected(moved, event.client)

    def _on_apply_fields(self, event: Any) -> None:
        b = self._selected_box()
        if b is None:
            return
        new = dict(b)
        for key, num in self._gui_fields.items():
            new[key] = round(float(num.value), 2)
        self._write_selected(new, event.client)

    # ---- landing point ----
    def pick(self, ray_origin: Any, ray_direction: Any) -> np.ndarray | None:
        """The shown scan point or landmark end nearest the ray, in L (None: nothing close)."""
        with self._state_lock:
            cands = [n.shown_points for n in self._scanners.values()]
            if self.latest is not None:
                cands.append(np.asarray(self.latest.map_lines_l, np.float32).reshape(-1, 3))
                cands.append(np.asarray(self.latest.map_arcs_l, np.float32).reshape(-1, 7)[:, :3])
        pts = np.concatenate([c.reshape(-1, 3) for c in cands]) if cands else np.zeros((0, 3))
        i = geometry.nearest_to_ray(pts, ray_origin, ray_direction, max_distance_m=PICK_RADIUS_M)
        return None if i is None else pts[i].astype(np.float64)

    def arm_landing_pick(self, actor: str, *, timeout_s: float = PICK_TIMEOUT_S) -> dict[str, Any]:
        """Arm the 3-D view: its next click on the structure sets the landing point as
        ``actor`` (an operator, checked by the caller). Disarms after that click or after
        ``timeout_s``; arming again restarts the time. Returns :meth:`landing_pick_status`.

        While armed viser's click events are on (the view's cursor shows it), else off, so a
        click meant to orbit the camera never moves the point."""
        server = self.server
        assert server is not None, "start() first"
        with self._pick_lock:
            was_armed = self._pick is not None
            self._pick = _LandingPick(actor=actor, deadline=time.monotonic() + timeout_s,
                                      timeout_s=timeout_s)
            self._pick_outcome = {"message": "click the structure in the 3-D view",
                                  "point": None}
            if not was_armed:
                server.scene.on_click()(self._on_pick_click)
        return self.landing_pick_status()

    def disarm_landing_pick(self, message: str = "cancelled") -> dict[str, Any]:
        """Disarm (no point is set); ``message`` is what the status then says."""
        with self._pick_lock:
            if self._pick is not None:
                self._end_pick(message, None)
        return self.landing_pick_status()

    def landing_pick_status(self) -> dict[str, Any]:
        """``armed``, by whom, seconds left, and the last outcome (``message``, ``point``)."""
        with self._pick_lock:
            pick = self._pick
            left = None if pick is None else max(0.0, pick.deadline - time.monotonic())
            return {"armed": pick is not None, "actor": None if pick is None else pick.actor,
                    "remaining_s": left, "timeout_s": None if pick is None else pick.timeout_s,
                    **self._pick_outcome}

    def _end_pick(self, message: str, point: Any) -> None:
        """Disarm (``_pick_lock`` held) and keep the outcome."""
        self._pick = None
        self._pick_outcome = {"message": message, "point": point}
        if self.server is not None:
            self.server.scene.remove_click_callback(self._on_pick_click)

    def _expire_landing_pick(self) -> None:
        with self._pick_lock:
            pick = self._pick
            if pick is not None and time.monotonic() > pick.deadline:
                missed = f" ({pick.misses} click(s) hit no scan point)" if pick.misses else ""
                self._end_pick(f"timed out: no click on the structure in {pick.timeout_s:.0f} s"
                               + missed, None)

    def _on_pick_click(self, event: Any) -> None:
        """viser's click (its thread pool): the armed pick takes the point nearest the ray."""
        self._expire_landing_pick()
        with self._pick_lock:
            pick = self._pick
            if pick is None:
                return
            p = self.pick(event.ray_origin, event.ray_direction)
            if p is None:  # a miss keeps the pick armed: the operator clicks again
                pick.misses += 1
                self._pick_outcome = {"message": "no scan point near the click: click on "
                                                 "the structure", "point": None}
                self._say(event.client, self._pick_outcome["message"])
                return
            self._end_pick("setting the landing point", None)  # one click, one point
        shown, message = self.set_landing_point(p, pick.actor, client=event.client)
        with self._pick_lock:
            if self._pick is None:  # unless armed again meanwhile
                self._pick_outcome = {"message": message,
                                      "point": None if shown is None else list(shown)}

    def set_landing_point(self, p: Any, actor: str, *, client: Any = None
                          ) -> tuple[tuple[float, float, float] | None, str]:
        """Set the point through the backend as ``actor``. Returns the point as set (after
        any snap; None when the backend refused it) and the sentence said to the client."""
        point = (float(p[0]), float(p[1]), float(p[2]))
        cb = self.callbacks.set_landing_point
        if cb is not None:
            try:
                result = cb(point, actor)
            except Exception as exc:
                message = f"landing point refused: {exc}"
                self._say(client, message)
                return None, message
            # The landing assist may snap the point to a landmark: show where it really is.
            if isinstance(result, Mapping) and result.get("point") is not None:
                point = tuple(float(v) for v in result["point"])  # type: ignore[assignment]
        self.show_landing_point(point)
        message = "landing point set at x {:.2f}, y {:.2f}, z {:.2f} m (L)".format(*point)
        self._say(client, message)
        return point, message

    def show_landing_point(self, point: Any) -> None:
        """Draw the landing marker at ``point`` (L, m), or hide it for None (no callback)."""
        if point is None:
            self.landing_point_l = None
            self._landing.visible = False
            self._landing_label.visible = False
            return
        p = (float(point[0]), float(point[1]), float(point[2]))
        self.landing_point_l = p
        self._landing.position = p
        self._landing.visible = True
        self._landing_label.position = (p[0], p[1], p[2] + 0.6)
        self._landing_label.visible = True

    # ---- auth in the 3-D view ----
    def _actor(self, client: Any) -> str | None:
        cid = getattr(client, "client_id", None)
        actor = self._actors.get(cid) if cid is not None else None
        if actor is None:
            self._say(client, "read-only: unlock editing with an operator token (Edit panel)")
        return actor

    def _on_unlock(self, event: Any) -> None:
        client = event.client
        token = self._gui_token.value.strip()
        self._gui_token.value = ""
        auth = self.callbacks.authorize
        actor = auth(token) if (auth is not None and token) else None
        if actor is None:
            self._say(client, "not unlocked: that token may not write")
            return
        self._actors[client.client_id] = actor
        self._say(client, f"editing unlocked for {actor}")

    def _say(self, client: Any, message: str) -> None:
        self._gui_message.content = message
        if client is not None:
            try:
                client.add_notification(title="LRU", body=message, auto_close_seconds=4.0)
            except Exception:  # the client may have gone
                log.debug("notification not delivered", exc_info=True)

    # ---- construction ----
    def _build_static(self) -> None:
        server = self.server
        assert server is not None
        scene = server.scene
        scene.add_grid("/grid", width=60.0, height=60.0, cell_size=1.0, section_size=10.0,
                       plane="xy", cell_color=(70, 70, 70), section_color=(110, 110, 110),
                       position=(10.0, 0.0, -2.0), shadow_opacity=0.0)
        self._map_lines = scene.add_line_segments(
            "/map/lines", points=np.zeros((1, 2, 3), np.float32), colors=MAP_COLOUR,
            thickness=1.5, thickness_units="screen", visible=False)
        self._map_arcs = scene.add_line_segments(
            "/map/arcs", points=np.zeros((1, 2, 3), np.float32), colors=MAP_COLOUR,
            thickness=1.5, thickness_units="screen", visible=False)
        self._vessel = scene.add_frame("/vessel", axes_length=1.0, axes_radius=0.04)
        scene.add_line_segments("/vessel/stern", points=geometry.stern_outline(),
                                colors=(170, 170, 170), thickness=2.0, thickness_units="screen")
        self.gangway = GangwayView(scene, "/vessel/gangway")
        self._trail_node = scene.add_line_segments(
            "/trail", points=np.zeros((1, 2, 3), np.float32), colors=(250, 250, 250),
            thickness=2.0, thickness_units="screen", visible=False)
        self._gizmo = scene.add_transform_controls(
            "/boxes/gizmo", scale=1.5, disable_rotations=True, visible=False)
        self._gizmo.on_update(self._on_gizmo)
        self._landing = scene.add_icosphere("/landing/marker", radius=0.25, color=(255, 60, 200),
                                            visible=False)
        self._landing_label = scene.add_label("/landing/label", text="landing point",
                                              visible=False)

    def _build_gui(self) -> None:
        server = self.server
        assert server is not None
        gui = server.gui
        with gui.add_folder("Display", expand_by_default=False):
            self._gui_show_dropped = gui.add_checkbox(
                "show dropped points", initial_value=False,
                hint="Points outside the bounding boxes: hidden, or shown grey.")
            self._gui_show_map = gui.add_checkbox("show landmark map", initial_value=True)
        with gui.add_folder("Edit", expand_by_default=False):
            self._gui_token = gui.add_text("operator token", initial_value="",
                                           hint="Unlocks box edits.")
            gui.add_button("unlock editing").on_click(self._on_unlock)
            self._gui_box = gui.add_dropdown("box", options=["(none)"], initial_value="(none)")
            self._gui_box.on_update(self._on_box_selected)
            self._gui_fields = {
                key: gui.add_number(label, initial_value=0.0, step=0.05, disabled=True)
                for key, label in (("x_min_m", "x min, m"), ("x_max_m", "x max, m"),
                                   ("second_min_m", "second min, m"),
                                   ("second_max_m", "second max, m"))
            }
            gui.add_button("apply box size").on_click(self._on_apply_fields)
            self._gui_message = gui.add_markdown("read-only")
        for h in (self._gui_show_dropped, self._gui_show_map):
            h.on_update(lambda _e: self._force_redraw())

    def _force_redraw(self) -> None:
        with self._state_lock:
            for n in self._scanners.values():
                n.last_t = None
            self._map_key = None
            frame = self.latest
        if frame is not None:
            self.submit(frame)

    def _on_client_connect(self, client: viser.ClientHandle) -> None:
        _remove_software_webgl_notice(client)
        # Behind and above the LRU, looking toward the target (+x of L).
        client.camera.up_direction = (0.0, 0.0, 1.0)
        client.camera.position = INITIAL_CAMERA_POSITION
        client.camera.look_at = INITIAL_CAMERA_LOOK_AT
        client.camera.fov = np.deg2rad(INITIAL_CAMERA_FOV_DEG)


def _remove_software_webgl_notice(client: viser.ClientHandle) -> None:
    """Remove viser's "Software WebGL rendering detected" notification from ``client``.

    The client shows it as it mounts, before its websocket connects, so a removal sent on
    connect comes after it. viser has no option for it and hands out no handle to it: this
    sends viser's own removal message with the notification's fixed id (private API of
    viser 1.1; tests/browser/test_console_page.py fails if a later viser breaks it).
    """
    try:
        from viser._messages import RemoveNotificationMessage

        client._websock_connection.queue_message(  # private: see the docstring
            RemoveNotificationMessage(SOFTWARE_WEBGL_NOTICE_ID))
    except Exception:  # a viser without this message: the notice stays, the scene works
        log.warning("could not remove viser's software-WebGL notice", exc_info=True)

