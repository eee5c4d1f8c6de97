"""The viser scene, driven with SceneFrames directly (no real-time process): nodes are made
once and updated, dropped points hide or grey by the toggle, clicks pick the nearest point,
a gizmo drag writes the moved box through the callback, refusals come back as messages."""

from __future__ import annotations

import dataclasses
import time
from types import SimpleNamespace

import numpy as np
import pytest

from backend.core.scene_frame import POINT_DROPPED, POINT_KEPT, POINT_LANDMARK, SceneFrame, ScannerScene
from backend.scene import ConsoleScene, SceneCallbacks
from backend.scene import geometry
from lru_core.config.console import ConsoleSceneConfig

BOX = {"kind": "include", "frame": "vessel", "x_min_m": 6.5, "x_max_m": 20.0,
       "second_min_m": -15.0, "second_max_m": 15.0}


def make_frame(t: float, *, n: int = 50, x: float = 0.0, boxes=None, seed: int = 0) -> SceneFrame:
    rng = np.random.default_rng(seed)
    pts = np.zeros((n, 3), np.float32)
    pts[:, 0] = np.linspace(5.0, 15.0, n)
    pts[:, 1] = rng.normal(0.0, 0.05, n)
    cls = np.full(n, POINT_KEPT, np.uint8)
    cls[: n // 5] = POINT_DROPPED
    cls[-n // 5:] = POINT_LANDMARK
    sc = ScannerScene(
        scanner="horizontal", t=t, points_l=pts, point_class=cls,
        lines_l=np.array([[[10, -1, 0], [10, 1, 0]]], np.float32),
        arcs_l=np.array([[12, 3, 0, 0.5, 0, 0, 1]], np.float32),
        kept=int((cls != POINT_DROPPED).sum()), dropped=int((cls == POINT_DROPPED).sum()),
    )
    state = {"type": "lru.state", "t": t, "status": "OK", "x": x, "y": 0.0, "z": 0.1,
             "roll_deg": 1.0, "pitch_deg": -0.5, "yaw_deg": 2.0}
    return SceneFrame(t=t, state=state, scanners={"horizontal": sc},
                      map_lines_l=np.array([[[10, -2, 0], [10, 2, 0]]], np.float32),
                      boxes={"horizontal": [dict(BOX)]} if boxes is None else boxes)


@pytest.fixture
def scene():
    written: list = []
    refuse: list = []

    def write(scanner, boxes, actor):
        if refuse:
            raise ValueError(refuse[0])
        written.append((scanner, boxes, actor))

    s = ConsoleScene(ConsoleSceneConfig(port=0, rate_hz=25.0),
                     callbacks=SceneCallbacks(write_boxes=write,
                                              authorize=lambda tok: "alice" if tok == "good" else None))
    s.start()
    s.written, s.refuse = written, refuse
    yield s
    s.stop()


def test_port_is_real_and_nodes_are_made_once(scene):
    assert isinstance(scene.port, int) and scene.port > 0
    scene.apply(make_frame(1.0))
    nodes = scene._scanners["horizontal"]
    points_handle = nodes.points
    scene.apply(make_frame(1.1, x=0.2))
    assert scene._scanners["horizontal"].points is points_handle
    assert nodes.points.points.dtype == np.float32
    assert nodes.points.colors.dtype == np.uint8
    # dropped points hidden by default: 40 of 50 shown
    assert nodes.points.points.shape == (40, 3)
    np.testing.assert_allclose(scene._vessel.position, (0.2, 0.0, 0.1), atol=1e-6)


def test_dropped_toggle_shows_them_grey(scene):
    scene.apply(make_frame(1.0))
    scene._gui_show_dropped.value = True
    scene.apply(make_frame(1.0))  # same scan, but the toggle changed: resent
    nodes = scene._scanners["horizontal"]
    assert nodes.points.points.shape == (50, 3)
    grey = (nodes.points.colors == np.array([95, 95, 95], np.uint8)).all(axis=1)
    assert grey.sum() == 10


def test_unchanged_scan_is_not_resent(scene):
    scene.apply(make_frame(1.0))
    nodes = scene._scanners["horizontal"]
    sent = nodes.points.points
    scene.apply(make_frame(1.0))
    assert nodes.points.points is sent


def test_thread_applies_submitted_frames(scene):
    for k in range(5):
        scene.listener("scene", make_frame(1.0 + k * 0.01))
        scene.listener("output", {"t": 1.0})  # other kinds are ignored
    # The thread may take an early frame before the last one lands in its slot; it must
    # end on the newest. A deadline, not a timing: in CI at load 15 the first frame (every
    # node created) took over 5 s.
    deadline = time.monotonic() + 60.0
    while time.monotonic() < deadline and not (
        scene.latest is not None and scene.latest.t == pytest.approx(1.04)
    ):
        time.sleep(0.02)
    assert scene.frames_applied >= 1
    assert scene.latest is not None and scene.latest.t == pytest.approx(1.04)


def test_pick_nearest_point_to_ray(scene):
    scene.apply(make_frame(1.0))
    target = scene._scanners["horizontal"].shown_points[20].astype(float)
    origin = np.array([-5.0, 0.0, 8.0])
    p = scene.pick(origin, target - origin)
    np.testing.assert_allclose(p, target, atol=1e-5)
    assert scene.pick(origin, np.array([0.0, 0.0, 1.0])) is None  # up into the sky


def test_gizmo_drag_writes_moved_box_as_the_unlocked_actor(scene):
    client = SimpleNamespace(client_id=7, add_notification=lambda **k: None)
    scene.apply(make_frame(1.0))
    scene._gui_box.value = scene._gui_box.options[1]
    scene._on_box_selected()
    h = scene._box_handles[("horizontal", 0)]
    # locked: nothing written
    moved = np.asarray(h.position) + np.array([1.0, 0.0, 0.0])
    gizmo = SimpleNamespace(position=moved, wxyz=h.wxyz)
    scene._on_gizmo(SimpleNamespace(phase="start", target=gizmo, client=client))
    scene._on_gizmo(SimpleNamespace(phase="end", target=gizmo, client=client))
    assert scene.written == []
    assert "read-only" in scene._gui_message.content
    scene._gui_token.value = "good"
    scene._on_unlock(SimpleNamespace(client=client))
    scene._on_gizmo(SimpleNamespace(phase="start", target=gizmo, client=client))
    scene._on_gizmo(SimpleNamespace(phase="end", target=gizmo, client=client))
    (scanner, boxes, actor), = scene.written
    assert (scanner, actor) == ("horizontal", "alice")
    # x moved by 1 m in L, turned into the vessel frame (yaw 2°): sizes kept
    b = boxes[0]
    assert b["x_max_m"] - b["x_min_m"] == pytest.approx(13.5)
    assert b["x_min_m"] == pytest.approx(6.5 + np.cos(np.deg2rad(2.0)), abs=0.02)
    scene.refuse.append("x_min_m must be at least 0.3 m")
    scene._on_gizmo(SimpleNamespace(phase="end", target=gizmo, client=client))
    assert "refused: x_min_m must be at least 0.3 m" in scene._gui_message.content


def test_box_placement_round_trips():
    pos = np.array([0.3, -0.2, 0.1])
    for axis in ("y", "z"):
        for frame in ("vessel", "target"):
            b = dict(BOX, frame=frame)
            centre, dims, _ = geometry.box_placement(b, axis, pos, 0.3)
            back = geometry.box_moved_to(b, axis, centre, pos, 0.3)
            for k in ("x_min_m", "x_max_m", "second_min_m", "second_max_m"):
                assert back[k] == pytest.approx(b[k], abs=0.01)


def test_circle_segments_at_fitted_radius():
    seg = geometry.circle_segments(np.array([[1, 2, 3, 0.5, 0, 0, 1]], np.float32), n=16)
    r = np.linalg.norm(seg[:, 0, :] - np.array([1, 2, 3]), axis=1)
    np.testing.assert_allclose(r, 0.5, atol=1e-5)


def test_gangway_view_draws_a_solution_and_hides_without_one(scene):
    from backend.scene.gangway import gangway_segments

    sol = {"base_b": [1.0, 0.0, 2.0], "slew_deg": 90.0, "luff_deg": 0.0, "telescope_m": 8.0}
    base, tip = gangway_segments(sol)
    np.testing.assert_allclose(tip, (1.0, 8.0, 2.0), atol=1e-9)  # slewed to port
    scene.gangway.update(sol)
    assert scene.gangway._boom.visible and scene.gangway._tip.visible
    np.testing.assert_allclose(scene.gangway._tip.position, (1.0, 8.0, 2.0), atol=1e-6)
    scene.gangway.update(None)
    assert not scene.gangway._boom.visible


def test_refusal_sentences_name_the_field():
    from fastapi import HTTPException

    from backend.scene.wiring import _refusal

    assert _refusal(HTTPException(409, "boxes of horizontal not applied: busy")) == (
        "boxes of horizontal not applied: busy")
    err = HTTPException(422, [{"loc": ["body", "boxes", 0, "x_min_m"], "msg": "too small"}])
    assert _refusal(err) == "boxes.0.x_min_m: too small"


def test_scanners_differ_in_colour_and_landmark_inliers_are_brightest(scene):
    frame = make_frame(1.0)
    horizontal = frame.scanners["horizontal"]
    vertical = dataclasses.replace(horizontal, scanner="vertical")
    scene.apply(dataclasses.replace(frame, scanners={"horizontal": horizontal,
                                                     "vertical": vertical}))
    h, v = scene._scanners["horizontal"], scene._scanners["vertical"]
    assert h.colour != v.colour
    for nodes in (h, v):
        # dropped hidden: the first 40 shown are kept (dim) then landmark inliers (bright)
        brightness = nodes.points.colors.astype(int).sum(axis=1)
        landmark, other = brightness[-10:], brightness[:-10]
        assert landmark.min() > other.max(), nodes.name
        np.testing.assert_array_equal(nodes.points.colors[-1], nodes.colour)
    # the fitted lines and arcs are drawn in the scanner's colour, the map apart
    assert h.lines.visible and h.arcs.visible and scene._map_lines.visible


def test_trail_holds_the_last_10_s_of_the_origin(scene):
    for k in range(150):  # 15 s at 10 Hz, moving 1 cm per step
        scene.apply(make_frame(k * 0.1, x=0.01 * k))
    segs = np.asarray(scene._trail_node.points)
    xs = segs[:, :, 0].ravel()
    assert xs.max() == pytest.approx(1.49, abs=1e-5)
    assert xs.min() == pytest.approx(0.01 * 49, abs=0.015)  # from t = 4.9..5 s on, not 0


def test_scene_rate_is_bounded_by_config():
    from pydantic import ValidationError

    assert ConsoleSceneConfig().rate_hz == 10.0
    with pytest.raises(ValidationError, match="rate_hz"):
        ConsoleSceneConfig(rate_hz=30.0)


def test_number_inputs_size_the_selected_box_and_the_camera_is_set_on_connect(scene):
    client = SimpleNamespace(client_id=8, add_notification=lambda **k: None,
                             camera=SimpleNamespace())
    scene.apply(make_frame(1.0))
    scene._gui_box.value = scene._gui_box.options[1]
    scene._on_box_selected()
    assert scene._gui_fields["x_max_m"].value == pytest.approx(20.0)  # filled from the box
    scene._gui_token.value = "good"
    scene._on_unlock(SimpleNamespace(client=client))
    scene._gui_fields["x_max_m"].value = 18.5
    scene._on_apply_fields(SimpleNamespace(client=client))
    (scanner, boxes, actor), = scene.written
    assert (scanner, actor) == ("horizontal", "alice")
    assert boxes[0]["x_max_m"] == pytest.approx(18.5)
    assert boxes[0]["x_min_m"] == pytest.approx(6.5)
    # a new client's camera: z up, behind and above the LRU, looking toward the target (+x)
    scene._on_client_connect(client)
    assert tuple(client.camera.up_direction) == (0.0, 0.0, 1.0)
    assert client.camera.position[0] < 0 < client.camera.look_at[0]


def test_an_armed_landing_pick_takes_one_click_as_its_operator(scene):
    set_points: list = []
    scene.callbacks.set_landing_point = lambda p, actor: set_points.append((p, actor))
    client = SimpleNamespace(client_id=9, add_notification=lambda **k: None)
    scene.apply(make_frame(1.0))
    target = scene._scanners["horizontal"].shown_points[20].astype(float)
    origin = np.array([-5.0, 0.0, 8.0])
    on_target = SimpleNamespace(client=client, ray_origin=origin, ray_direction=target - origin)
    into_sky = SimpleNamespace(client=client, ray_origin=origin, ray_direction=(0.0, 0.0, 1.0))

    def registered():
        return [e.callback for e in scene.server.scene._scene_pointer_cb]

    # Not armed: viser sends no clicks, and one that comes anyway sets nothing.
    assert registered() == [] and not scene.landing_pick_status()["armed"]
    scene._on_pick_click(on_target)
    assert set_points == []
    status = scene.arm_landing_pick("alice")
    assert status["armed"] and status["actor"] == "alice" and 59.0 < status["remaining_s"] <= 60.0
    assert registered() == [scene._on_pick_click]
    scene._on_pick_click(into_sky)  # a miss keeps it armed and says so
    assert set_points == [] and scene.landing_pick_status()["armed"]
    assert "no scan point near the click" in scene.landing_pick_status()["message"]
    scene._on_pick_click(on_target)
    ((point, actor),) = set_points
    assert actor == "alice"
    np.testing.assert_allclose(point, target, atol=1e-5)
    status = scene.landing_pick_status()
    assert not status["armed"] and registered() == []
    np.testing.assert_allclose(status["point"], target, atol=1e-5)
    assert status["message"].startswith("landing point set at x")
    assert scene._landing.visible
    scene._on_pick_click(on_target)  # one click, one point
    assert len(set_points) == 1


def test_a_landing_pick_times_out_or_is_cancelled_without_a_point(scene):
    scene.apply(make_frame(1.0))
    scene.arm_landing_pick("alice", timeout_s=0.2)
    # The scene thread disarms it once the time is up.
    deadline = time.monotonic() + 5.0
    while scene.landing_pick_status()["armed"] and time.monotonic() < deadline:
        time.sleep(0.05)
    status = scene.landing_pick_status()
    assert not status["armed"] and status["point"] is None
    assert status["message"].startswith("timed out") and "hit no scan point" not in status["message"]
    assert scene.server.scene._scene_pointer_cb == []
    # A click beside the structure keeps it armed; the timeout then says so.
    scene.arm_landing_pick("alice", timeout_s=0.2)
    scene._on_pick_click(SimpleNamespace(client=None, ray_origin=(-5.0, 0.0, 8.0),
                                         ray_direction=(0.0, 0.0, 1.0)))
    while scene.landing_pick_status()["armed"] and time.monotonic() < deadline + 5.0:
        time.sleep(0.05)
    assert scene.landing_pick_status()["message"].endswith("(1 click(s) hit no scan point)")
    assert scene.server.scene._scene_pointer_cb == []
    scene.arm_landing_pick("alice")
    scene.arm_landing_pick("alice")  # arming again restarts the time, registered once
    assert len(scene.server.scene._scene_pointer_cb) == 1
    status = scene.disarm_landing_pick()
    assert not status["armed"] and status["message"] == "cancelled"
    assert scene.server.scene._scene_pointer_cb == []
