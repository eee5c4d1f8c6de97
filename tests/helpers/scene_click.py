"""Setting the landing point by clicking the console's 3-D view, as an operator does.

The 3-D view is viser's client in the panel's ``scene-frame`` iframe. The operator opens its
"Edit" folder, types an operator token, presses "unlock editing", ticks "click sets landing
point", and clicks the structure; the backend picks the scan point or landmark nearest the
click's ray (backend/scene/server.py). Used by tests/browser/test_landing_assist.py and by
scripts/screenshot_landing.py, so the README's screenshot comes from the tested path.

Waits are deadlines, never timings: on a loaded 2-core machine SwiftShader draws viser's view
every few seconds. Every step looks for its effect (the message viser shows, the checkbox's
state, the point the API reports) and repeats itself when it did not take.
"""

from __future__ import annotations

import json
import math
import re
import time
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


def landing_point(api: str) -> list[float] | None:
    """The landing point the console holds (GET /api/v1/landing), L (m), or None."""
    with urllib.request.urlopen(f"{api}/landing", timeout=5.0) as r:  # noqa: S310 - 127.0.0.1
        body = json.loads(r.read())
    return (body.get("point") or {}).get("point")


def _until(fn, timeout_s: float, step_s: float = 0.25):
    deadline = time.monotonic() + timeout_s
    v = fn()
    while not v and time.monotonic() < deadline:
        time.sleep(step_s)
        v = fn()
    return v


def _value(field) -> str | None:
    try:
        return field.input_value(timeout=5000)
    except Exception:  # playwright's Error: not an input (yet), or re-rendered meanwhile
        return None


class SceneClicker:
    """The 3-D view of one panel page, driven with real mouse clicks and key presses.

    Real clicks at the controls' boxes, not Playwright's element clicks (scrolling viser's
    panel into view hung on a loaded machine). The page should be wide enough (1920 px) that
    viser's view is over its 576 px "mobile" width: under it the controls are a bottom sheet
    whose collapsed sections kept the Edit folder shut.
    """

    def __init__(self, page, *, timeout_s: float = 120.0) -> None:
        self.page = page
        self.frame = page.frame_locator("[data-testid=scene-frame]")
        self.timeout_ms = timeout_s * 1000.0
        self.canvases = self.frame.locator("canvas")

    def _click(self, locator) -> None:
        locator.wait_for(state="visible", timeout=self.timeout_ms)
        b = locator.bounding_box()
        self.page.mouse.click(b["x"] + b["width"] / 2, b["y"] + b["height"] / 2)

    def _shows(self, text: str, timeout_s: float) -> bool:
        loc = self.frame.get_by_text(text, exact=False).first
        try:
            loc.wait_for(state="attached", timeout=timeout_s * 1000.0)
        except Exception:  # playwright's TimeoutError: not shown (yet)
            return False
        return True

    def canvas_box(self) -> dict | None:
        """The box on the page of viser's WebGL canvas, None while there is none.

        viser's client has more than one canvas, the first of them 0 × 0 pixels: the view is
        the largest one. (A click placed with the first canvas's box misses the view.)"""
        try:
            index = self.frame.locator("body").evaluate(
                "() => { let best = -1, area = 0;"
                " document.querySelectorAll('canvas').forEach((c, i) => {"
                " const a = c.width * c.height; if (a > area) { area = a; best = i; } });"
                " return best; }", timeout=self.timeout_ms)
            if index < 0:
                return None
            b = self.canvases.nth(index).bounding_box(timeout=self.timeout_ms)
        except Exception:  # playwright's TimeoutError: the view is being re-made just now
            return None
        return b if b is not None and b["width"] > 50 and b["height"] > 50 else None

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

    def arm_landing_pick(self, token: str, *, attempts: int = 4) -> None:
        """Unlock editing with ``token`` and tick "click sets landing point" (Edit folder),
        then fold the folder again: open, it covers the middle of the view."""
        edit = self.frame.get_by_text("Edit", exact=True)
        field = self.frame.get_by_label("operator token")
        button = self.frame.get_by_role("button", name="unlock editing")
        for _ in range(2 * attempts):  # a click on the minimised panel may only raise it
            if field.is_visible():
                break
            if not edit.is_visible():  # the scene starts with viser's panel minimised
                expand = self.frame.get_by_label(re.compile(r"^Expand")).first
                if expand.count():
                    self._click(expand)
                    _until(edit.is_visible, 60.0, 1.0)
                continue
            self._click(edit)
            try:
                field.wait_for(state="visible", timeout=60000)
            except Exception:  # playwright's TimeoutError: the folder did not open (yet)
                continue
        for _ in range(attempts):
            self._click(field)
            self.page.keyboard.press("Control+A")
            self.page.keyboard.type(token)
            # viser sends the text on change; the button press must reach the server after it.
            _until(lambda: _value(field) == token, 10.0)
            self._click(button)
            if self._shows("editing unlocked", 20.0):
                break
        else:
            raise AssertionError("the 3-D view did not unlock editing with the operator token")
        pick = self.frame.get_by_label("click sets landing point")
        for _ in range(attempts):
            if pick.is_checked():
                break
            self._click(pick)
            _until(pick.is_checked, 10.0)
        assert pick.is_checked(), "could not tick 'click sets landing point'"
        self._click(edit)

    def click_point(self, point_l: Sequence[float], api: str, *,
                    attempts: int = 20) -> list[float]:
        """Click where ``point_l`` (L, m) shows until the console holds a landing point."""
        for _ in range(attempts):  # the scene may still be filling in on a loaded machine
            box = self.wait_drawn()
            x, y = project(point_l, box["width"], box["height"])
            assert 0 < x < box["width"] and 0 < y < box["height"], "the point is out of view"
            self.page.mouse.click(box["x"] + x, box["y"] + y)
            point = _until(lambda: landing_point(api), 5.0)
            if point:
                return point
        raise AssertionError(f"{attempts} clicks at {point_l} in the 3-D view set no point")
