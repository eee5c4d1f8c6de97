"""Landing assist in the browser: the operator presses "pick in 3-D view" on the panel's
landing tab and sets the landing point by clicking the boat landing tube in the 3-D view; as
the vessel drifts away the verdict goes LANDING POSSIBLE →
MARGINAL → NOT POSSIBLE and the telescope bar shows amber before red.

The drift is ``assist_drift_short`` (drift from 30 s, telescope red about 63 s in), simulated
into a recording and replayed by a real console (``lru console --replay``): the replay is
paused while the page, viser's WebGL view and the click are made ready (on a loaded 2-core
machine that alone can take minutes), then sought back to 15 s before the drift and played
at twice real time, so the drift always comes after the point is set, however slow the
machine. The seek resets the reference and drops the output gate, as on the vessel; the
control role enables it again once the pose is OK.
"""

from __future__ import annotations

import subprocess
import time
from pathlib import Path

import pytest

from tests.helpers.browser import CHROMIUM, LRU, Console, open_page, wait_until
from tests.helpers.scene_click import TUBE_FRONT_L, SceneClicker, call_api, switch_gate_on

SCENARIO = "assist_drift_short"
RECORDED_S = 72.0
SEEK_S = 15.0
"""Where the drift is replayed from: the pose is OK and the verdict settled before it starts."""
SPEED = 2.0
"""× real time: the verdicts follow the pose time, so this only shortens the wait."""

if not Path(CHROMIUM).exists():  # pragma: no cover - `make test` installs it
    pytest.skip("Debian chromium missing (make browser)", allow_module_level=True)


@pytest.fixture(scope="module")
def drift_console(tmp_path_factory):
    home = tmp_path_factory.mktemp("landing")
    recording = home / "drift.sqlite"
    subprocess.run([str(LRU), "simulate", "--scenario", SCENARIO, "--duration",
                    str(RECORDED_S), "--out", str(recording)],
                   check=True, capture_output=True, timeout=600)
    console = Console(home, source=["--replay", str(recording)])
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


def _ok(api):
    return call_api(f"{api}/status").get("status") == "OK"


def _gate_on(api, control_token):
    """The output gate on, once the pose is OK: else "output gate off" holds."""
    return wait_until(lambda: switch_gate_on(api, control_token), 120.0, 0.5)


@pytest.mark.timeout(1200)  # a deadline for a loaded machine; about a minute when quiet
def test_click_landing_point_then_drift_goes_possible_marginal_not_possible(
    drift_console, browser
):
    console = drift_console
    api = f"{console.url}/api/v1"
    started = time.monotonic()

    def step(what):  # where the time went, in the captured output of a failure
        print(f"{time.monotonic() - started:6.1f} s  {what}", flush=True)
    # Scan points in the scene (the pose is OK), then hold the replay until the point is set.
    assert _gate_on(api, console.control_token), "the replay's pose never became OK"
    call_api(f"{api}/replay", console.token, {"action": "pause"}, "POST")
    step("pose OK, gate on, replay paused")

    # A bridge screen, as the README's screenshot.
    ctx, page, probe = open_page(browser, console.url + "/", viewport=(1920, 1080))
    try:
        # The panel's scripts are running (else the login form would submit natively).
        page.wait_for_function("() => !!(window.__lru && window.__lru.landing)")
        # viser's view first: the panel sets its iframe's address when its stream opens, and a
        # click then would wait for that page to load.
        scene = SceneClicker(page, timeout_s=300.0)
        scene.wait_drawn()
        step("3-D view drawn")
        page.get_by_test_id("login-token").fill(console.token)
        page.get_by_test_id("login-submit").click()
        page.wait_for_function(
            "() => document.querySelector('[data-testid=login-state]').dataset.role === "
            "'operator'")
        page.get_by_test_id("tab-landing").click()
        scene.arm()
        assert "click the structure in the 3-D view" in page.get_by_test_id(
            "landing-pick-status").text_content()
        step("logged in; landing pick armed on the panel")
        point = scene.pick_point(TUBE_FRONT_L, api)
        step(f"clicked: landing point {point}")
        # It is on the tube (snapped to its surface): about 7.8 m ahead, 1.25 m to port.
        assert abs(point[0] - 7.82) < 0.8 and abs(point[1] - 1.25) < 0.8, point
        page.wait_for_function(
            "() => document.querySelector('[data-testid=landing-point]').textContent"
            ".includes('landing point x')")
        # The panel says the pick is over and where the point went; the click set it as the
        # operator who armed it, and both are in the event log.
        page.wait_for_function(
            "() => { const s = document.querySelector('[data-testid=landing-pick-status]');"
            " return s.dataset.armed === 'false' && s.textContent.includes('landing point set'); }")
        events = call_api(f"{api}/events")["events"]
        assert any(e["kind"] == "landing_pick" and e["actor"] == "bridge-operator"
                   for e in events), events[-5:]
        assert any(e["kind"] == "landing_point" and e["actor"] == "bridge-operator"
                   for e in events), events[-5:]

        # The drift, from 15 s before it starts, at twice real time: the reference resets,
        # the gate goes on again once OK.
        call_api(f"{api}/replay", console.token, {"action": "seek", "t": SEEK_S}, "POST")
        call_api(f"{api}/replay", console.token, {"action": "play", "speed": SPEED}, "POST")
        assert wait_until(lambda: not call_api(f"{api}/status").get("output_enabled"), 60.0, 0.2)
        assert _gate_on(api, console.control_token), "no OK pose after the seek"
        step(f"replay from {SEEK_S:g} s at {SPEED:g}x, pose OK, gate on again")

        def history():
            return page.evaluate("() => window.__lru.landing.history")

        def from_possible():
            hist = history()
            verdicts = [h["verdict"] for h in hist]
            return hist[verdicts.index("LANDING POSSIBLE"):] if "LANDING POSSIBLE" in verdicts \
                else []

        def drift_red(h):
            # Red by the rules now (beyond the limit), with no instant event: under one every
            # joint is red, and it is held red for clear_hold_s after it.
            return h["raw"].get("telescope") == "red" and not h["instant"]

        def telescope_red():
            return any(drift_red(h) for h in from_possible())

        def watch():
            # The gangway control's part: on a loaded machine the pose may turn DEGRADED for a
            # moment, which drops the gate; it is switched on again once the pose is OK.
            switch_gate_on(api, console.control_token)
            return telescope_red()

        # A deadline, not a timing: the telescope passes its limit about 63 s into the
        # recording, 24 s after the seek at this speed.
        reached = wait_until(watch, 600.0, 0.5)
        hist = history()
        shown = "; ".join(f"{h['verdict']} {h['states'].get('telescope')}"
                          f"/{h['raw'].get('telescope')}"
                          f"{' ' + ','.join(h['instant']) if h['instant'] else ''}" for h in hist)
        step("history " + shown)
        assert reached, f"the telescope never turned red from the drift: {shown}"
        later = from_possible()
        red = next(i for i, h in enumerate(later) if drift_red(h))
        before_red = later[:red]
        # LANDING POSSIBLE → MARGINAL → NOT POSSIBLE, the telescope shown amber before it is
        # red. A red on the way is one that names its instant event (on a loaded machine the
        # pose turns DEGRADED for a moment, or "no pose output for … s"), or its hold, never
        # one from the motion.
        assert later[red]["verdict"] == "NOT POSSIBLE", later[red]
        assert later[red]["states"]["telescope"] == "red", later[red]
        assert "MARGINAL" in [h["verdict"] for h in before_red], shown
        assert "amber" in [h["states"].get("telescope") for h in before_red], shown
        for h in before_red:
            assert h["instant"] or "red" not in h["raw"].values(), h
        assert page.get_by_test_id("joint-telescope").get_attribute("data-state") == "red"
        body = call_api(f"{api}/landing")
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
