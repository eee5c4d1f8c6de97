"""Setting the landing point by clicking the console's 3-D view, as an operator does.

The 3-D view is viser's client in the panel's ``scene-frame`` iframe. The logged-in operator
presses "pick in 3-D view" on the panel's landing tab (``POST /api/v1/landing/pick``), then
clicks the structure in the view; the backend picks the scan point or landmark nearest the
click's ray (backend/scene/server.py). Used by tests/browser/test_landing_assist.py and by
scripts/screenshot_landing.py, so the README's screenshot comes from the tested path.

Waits are deadlines, never timings: on a loaded 2-core machine SwiftShader draws viser's view
every few seconds. Every step looks for its effect (the pick armed on the panel, the point
the API reports) and repeats itself when it did not take.
"""

from __future__ import annotations

import json
import math
import time
import urllib.error
import urllib.request
from collections.abc import Sequence

from backend.scene.server import (
    INITIAL_CAMERA_FOV_DEG,
    INITIAL_CAMERA_LOOK_AT,
    INITIAL_CAMERA_POSITION,
)

TUBE_FRONT_L = (7.82, 1.25, 0.0)
"""The jacket's left boat-landing tube where the horizontal scanner's plane cuts it, L (m)."""


def project(point_l: Sequence[float], width: float, height: float) -> tuple[float, float]:
    """Pixel (x, y) of a point in L for the scene's initial camera on a width × height canvas."""
    c = [float(v) for v in INITIAL_CAMERA_POSITION]
    f = _unit([t - s for t, s in zip(INITIAL_CAMERA_LOOK_AT, c)])
    r = _unit(_cross(f, (0.0, 0.0, 1.0)))  # +z is up in L and in the view
    u = _cross(r, f)
    v = [p - s for p, s in zip(point_l, c)]
    x, y, z = (sum(a * b for a, b in zip(v, axis)) for axis in (r, u, f))
    t = math.tan(math.radians(INITIAL_CAMERA_FOV_DEG) / 2.0)
    ndc_x, ndc_y = x / (z * t * width / height), y / (z * t)
    return (ndc_x + 1.0) / 2.0 * width, (1.0 - ndc_y) / 2.0 * height


def _cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def _unit(a):
    n = math.sqrt(sum(v * v for v in a))
    return [v / n for v in a]


def call_api(url: str, token: str | None = None, body: object = None, method: str = "GET"):
    """One JSON request to the console (a bearer token if given); the decoded answer."""
    req = urllib.request.Request(url, method=method, data=None if body is None else
                                 json.dumps(body).encode(),
                                 headers={"Content-Type": "application/json",
                                          **({"Authorization": f"Bearer {token}"} if token else {})})
    with urllib.request.urlopen(req, timeout=5.0) as r:  # noqa: S310 - 127.0.0.1 only
        return json.loads(r.read() or b"null")


def switch_gate_on(api: str, control_token: str) -> bool:
    """The output gate is on, or switched on now (control role) if the pose is OK."""
    st = call_api(f"{api}/status")
    if st.get("output_enabled"):
        return True
    if st.get("status") == "OK":
        try:
            call_api(f"{api}/output", control_token, {"enabled": True}, "POST")
        except urllib.error.HTTPError:  # refused while the reference settles: again
            pass
    return False


def pick_status(api: str) -> dict:
    """The landing pick's status (GET /api/v1/landing/pick)."""
    with urllib.request.urlopen(f"{api}/landing/pick", timeout=5.0) as r:  # noqa: S310
        return json.loads(r.read())


def picked_point(api: str) -> list[float] | None:
    """The point the last landing pick set, L (m), or None while it is armed or when it set
    none."""
    body = pick_status(api)
    return None if body.get("armed") else body.get("point")


def _until(fn, timeout_s: float, step_s: float = 0.25):
    deadline = time.monotonic() + timeout_s
    v = fn()
    while not v and time.monotonic() < deadline:
        time.sleep(step_s)
        v = fn()
    return v


class SceneClicker:
    """The 3-D view of one panel page, with the panel's landing pick, driven with real mouse
    clicks at the projected pixel of a point.

    Call :meth:`pick_point` logged in as an operator with the landing tab open.
    """

    def __init__(self, page, *, timeout_s: float = 120.0) -> None:
        self.page = page
        self.frame = page.frame_locator("[data-testid=scene-frame]")
        self.timeout_ms = timeout_s * 1000.0
        self.canvases = self.frame.locator("canvas")

    def canvas_box(self) -> dict | None:
        """The box on the page of viser's WebGL canvas, None while there is none.

        viser's client has more than one canvas, the first of them 0 × 0: the view is the
        largest one on screen. (By its box, not its pixel buffer: viser lowers the buffer's
        resolution when it draws slowly, and a click placed on another canvas misses.)"""
        try:
            index = self.frame.locator("body").evaluate(
                "() => { let best = -1, area = 0;"
                " document.querySelectorAll('canvas').forEach((c, i) => {"
                " const r = c.getBoundingClientRect(), a = r.width * r.height;"
                " if (a > area) { area = a; best = i; } });"
                " return best; }", timeout=self.timeout_ms)
            if index < 0:
                return None
            b = self.canvases.nth(index).bounding_box(timeout=self.timeout_ms)
        except Exception:  # playwright's TimeoutError: the view is being re-made just now
            return None
        return b if b is not None and b["width"] > 50 and b["height"] > 50 else None

    def under(self, x: float, y: float, box: dict) -> str:
        """What the view has at (x, y) of ``box`` (for a failure message): a tag name."""
        try:
            return self.frame.locator("body").evaluate(
                "([x, y]) => { const e = document.elementFromPoint(x, y);"
                " return e ? e.tagName + (e.className ? '.' + e.className : '') : 'nothing'; }",
                [box["x"] + x - self._frame_origin()[0], box["y"] + y - self._frame_origin()[1]],
                timeout=30000)
        except Exception as err:  # playwright's errors: say so rather than fail here
            return f"? ({type(err).__name__})"

    def _frame_origin(self) -> tuple[float, float]:
        b = self.page.get_by_test_id("scene-frame").bounding_box()
        return (b["x"], b["y"]) if b else (0.0, 0.0)

    def wait_drawn(self) -> dict:
        """Until viser's view is laid out, and the same a moment later; its box."""
        self.canvases.first.wait_for(state="attached", timeout=self.timeout_ms)

        def steady():
            first = self.canvas_box()
            time.sleep(1.0)
            return first is not None and self.canvas_box() == first and first

        box = _until(steady, self.timeout_ms / 1000.0)
        assert box, "viser's view never settled"
        return box

    def armed(self) -> bool:
        status = self.page.get_by_test_id("landing-pick-status")
        return status.get_attribute("data-armed") == "true"

    def arm(self) -> None:
        """Press "pick in 3-D view" until the panel says the pick is armed."""
        button = self.page.get_by_test_id("landing-pick")
        for _ in range(4):
            if self.armed():
                return
            button.click(timeout=self.timeout_ms)
            if _until(self.armed, 30.0):
                return
        raise AssertionError("the panel's landing pick did not arm")

    def pick_point(self, point_l: Sequence[float], api: str, *,
                   attempts: int = 20) -> list[float]:
        """Arm the pick and click where ``point_l`` (L, m) shows until a point is set."""
        seen = []
        for _ in range(attempts):
            # A click the loaded view sent late may have set it meanwhile: not armed again.
            point = picked_point(api)
            if point:
                return point
            # Armed again when it timed out (a slow machine) or the click came too early.
            self.arm()
            box = self.wait_drawn()
            x, y = project(point_l, box["width"], box["height"])
            assert 0 < x < box["width"] and 0 < y < box["height"], "the point is out of view"
            self.page.mouse.click(box["x"] + x, box["y"] + y)
            point = _until(lambda: picked_point(api), 5.0)
            if point:
                return point
            seen.append(f"{pick_status(api).get('message')} [under the click: "
                        f"{self.under(x, y, box)}]")
        raise AssertionError(f"{attempts} clicks at {point_l} in the 3-D view set no point; "
                             f"the pick said {seen}")
