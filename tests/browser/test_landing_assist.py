"""Landing assist in the browser: the operator sets the landing point by clicking the boat
landing tube in the 3-D view; as the vessel drifts away the verdict goes LANDING POSSIBLE →
MARGINAL → NOT POSSIBLE and the telescope bar shows amber before red.

A real console (``lru console --simulate``) on a copy of ``assist_drift_away`` whose drift
starts at DRIFT_START_S (the console, the page and the 3-D view must be up and the point set
before it does: on a loaded 2-core machine viser's WebGL client takes minutes to appear) and
runs at 10 cm/s, so the telescope passes its 11.5 m limit about 25 s later. Slow by design;
on a quiet machine DRIFT_START_S = 60 would do.
"""

from __future__ import annotations

import json
import math
import time
import urllib.request
from pathlib import Path

import pytest

from tests.helpers.browser import CHROMIUM, Console, open_page, wait_until

ROOT = Path(__file__).resolve().parents[2]
DRIFT_START_S = 200.0
TUBE_FRONT_L = (7.82, 1.25, 0.0)  # the left boat-landing tube where the horizontal plane cuts it
# The scene's initial camera (backend/scene/server.py) and viser's default vertical FOV.
CAMERA_POSITION = (-9.0, -6.0, 7.0)
CAMERA_LOOK_AT = (9.0, 0.0, 0.0)
FOV_DEG = 75.0

if not Path(CHROMIUM).exists():  # pragma: no cover - `make test` installs it
    pytest.skip("Debian chromium missing (make browser)", allow_module_level=True)


def _project(point, width, height):
    """Pixel (x, y) of a point in L for the scene's camera on a canvas of width × height."""
    c = [float(v) for v in CAMERA_POSITION]
    f = [t - s for t, s in zip(CAMERA_LOOK_AT, c)]
    n = math.sqrt(sum(v * v for v in f))
    f = [v / n for v in f]
    up = (0.0, 0.0, 1.0)
    r = [f[1] * up[2] - f[2] * up[1], f[2] * up[0] - f[0] * up[2], f[0] * up[1] - f[1] * up[0]]
    n = math.sqrt(sum(v * v for v in r))
    r = [v / n for v in r]
    u = [r[1] * f[2] - r[2] * f[1], r[2] * f[0] - r[0] * f[2], r[0] * f[1] - r[1] * f[0]]
    v = [p - s for p, s in zip(point, c)]
    x, y, z = (sum(a * b for a, b in zip(v, axis)) for axis in (r, u, f))
    t = math.tan(math.radians(FOV_DEG) / 2.0)
    ndc_x, ndc_y = x / (z * t * width / height), y / (z * t)
    return (ndc_x + 1.0) / 2.0 * width, (1.0 - ndc_y) / 2.0 * height


def _json(url, token=None, body=None, method="GET"):
    req = urllib.request.Request(url, method=method, data=None if body is None else
                                 json.dumps(body).encode(), headers={
                                     "Content-Type": "application/json",
                                     **({"Authorization": f"Bearer {token}"} if token else {})})
    with urllib.request.urlopen(req, timeout=5.0) as r:  # noqa: S310 - 127.0.0.1 only
        return json.loads(r.read() or b"null")


@pytest.fixture(scope="module")
def drift_console(tmp_path_factory):
    home = tmp_path_factory.mktemp("landing")
    text = (ROOT / "config/scenarios/assist_drift_away.toml").read_text()
    text = text.replace("velocity_m_s = [-0.06, 0.0]", "velocity_m_s = [-0.10, 0.0]")
    text = text.replace("start_s = 10.0", f"start_s = {DRIFT_START_S}")
    text = text.replace("duration_s = 70.0", "duration_s = 600.0")
    scenario = home / "drift_for_browser.toml"
    scenario.write_text(text)
    console = Console(home, source=["--simulate", str(scenario)])
    from backend.core.auth import create_token
    from backend.core.state_store import StateStore

    store = StateStore(console.state_dir)
    try:
        console.control_token = create_token(store, "gangway-control", "control")
    finally:
        store.close()
    console.start()
    yield console
    console.stop()


@pytest.mark.skip(reason="issue 10: has not passed on this machine yet (the 3-D view on "
                  "SwiftShader under load; see the issue note)")
@pytest.mark.timeout(1200)
def test_click_landing_point_then_drift_goes_possible_marginal_not_possible(
    drift_console, browser
):
    console = drift_console
    api = f"{console.url}/api/v1"
    # The gate on (control role), once the LRU is OK: otherwise "output gate off" holds.
    assert wait_until(lambda: _json(f"{api}/status").get("status") == "OK", 120.0, 0.5)
    _json(f"{api}/output", console.control_token, {"enabled": True}, "POST")

    ctx, page, probe = open_page(browser, console.url + "/")
    try:
        # Deadlines, not timings: with the 3-D view on SwiftShader a loaded machine draws a
        # frame every few seconds, so actions wait long and skip the "stable" wait (force).
        act = {"force": True, "timeout": 120000}
        page.get_by_test_id("login-token").fill(console.token, **act)
        page.get_by_test_id("login-submit").click(**act)
        page.wait_for_function(
            "() => document.querySelector('[data-testid=login-state]').dataset.role === "
            "'operator'", timeout=60000)
        page.get_by_test_id("tab-landing").click(**act)
        frame = page.frame_locator("[data-testid=scene-frame]")
        canvas = frame.locator("canvas").first
        canvas.wait_for(timeout=300000)
        # Unlock editing with the operator token and switch the click to "landing point".
        # Real mouse clicks at the controls' boxes: viser's panel is a bottom sheet in the
        # narrow iframe, and Playwright's scrolling it into view hangs on a loaded machine.
        wait = {"timeout": 120000}

        def click(locator):
            locator.wait_for(state="visible", **wait)
            b = locator.bounding_box()
            page.mouse.click(b["x"] + b["width"] / 2, b["y"] + b["height"] / 2)

        click(frame.get_by_text("Edit", exact=True))
        click(frame.get_by_label("operator token"))
        page.keyboard.type(console.token)
        time.sleep(3.0)  # the text reaches the server before the button does
        click(frame.get_by_role("button", name="unlock editing"))
        click(frame.get_by_label("click sets landing point"))
        time.sleep(2.0)
        # Fold the Edit folder again: open, viser's panel covers the middle of the view.
        click(frame.get_by_text("Edit", exact=True))
        # Wait until the tube's returns are in the scene, then click where it projects.
        assert wait_until(lambda: page.evaluate(
            "() => !!(window.__lru && window.__lru.landing && window.__lru.landing.latest)"),
            60.0, 0.5), "no landing frames in the page"
        box = canvas.bounding_box()
        x, y = _project(TUBE_FRONT_L, box["width"], box["height"])
        point = None
        for attempt in range(20):  # the scene may still be filling in on a loaded machine
            page.mouse.click(box["x"] + x, box["y"] + y)
            point = wait_until(lambda: (_json(f"{api}/landing").get("point") or {}).get("point"),
                               3.0, 0.2)
            if point:
                break
            time.sleep(1.0)
        assert point, "clicking the landing tube in the 3-D view set no landing point"
        # It is on the tube (snapped to its surface): about 7.8 m ahead, 1.25 m to port.
        assert abs(point[0] - 7.82) < 0.8 and abs(point[1] - 1.25) < 0.8, point
        page.wait_for_function(
            "() => document.querySelector('[data-testid=landing-point]').textContent"
            ".includes('landing point x')", timeout=60000)

        # The drift: possible → marginal → not possible, as the panel shows it.
        def verdict():
            return page.get_by_test_id("landing-verdict").get_attribute("data-verdict")

        deadline = DRIFT_START_S + 120.0
        seen: list[str] = []
        start = time.monotonic()
        while time.monotonic() - start < deadline:
            v = verdict()
            if v and (not seen or seen[-1] != v):
                seen.append(v)
            if "NOT POSSIBLE" in seen and "MARGINAL" in seen:
                break
            time.sleep(0.2)
        history = page.evaluate("() => window.__lru.landing.history")
        verdicts = [h["verdict"] for h in history]
        assert "LANDING POSSIBLE" in verdicts, verdicts
        first_possible = verdicts.index("LANDING POSSIBLE")
        later = verdicts[first_possible:]
        assert "MARGINAL" in later and "NOT POSSIBLE" in later, later
        assert later.index("MARGINAL") < later.index("NOT POSSIBLE"), later
        # The telescope bar was amber before it was red, and it is red at the end.
        tele = [h["states"].get("telescope") for h in history[first_possible:]]
        assert "amber" in tele and "red" in tele, tele
        assert tele.index("amber") < tele.index("red"), tele
        assert page.get_by_test_id("joint-telescope").get_attribute("data-state") == "red"
        body = _json(f"{api}/landing")
        assert body["verdict"] == "NOT POSSIBLE"
        assert any("telescope" in r for r in body["reasons"]), body["reasons"]
        assert body["sudden"] == []
        # The rest of the panel is filled in.
        assert page.get_by_test_id("park-text").text_content().startswith("hold:")
        assert "Hs" in page.get_by_test_id("sea-state").text_content()
        page.screenshot(path=str(console.workdir / "landing.png"))
        probe.check()
    finally:
        ctx.close()
