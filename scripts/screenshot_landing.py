"""Screenshot of the landing assist on the short drift scenario: ``docs/landing-assist.png``.

Usage: ``python scripts/screenshot_landing.py [--scenario assist_drift_short]
[--verdict MARGINAL] [--out docs/landing-assist.png]``.

The operator's path, as ``tests/browser/test_landing_assist.py`` drives it (the same
helper, ``tests/helpers/scene_click.py``): the scenario is simulated into a recording and
replayed by ``lru console --replay`` on 127.0.0.1 (its own state folder), paused while the
page and viser's 3-D view load; the operator logs in, presses *pick in 3-D view* on the
landing tab and clicks the left boat-landing tube in the 3-D view.
Then the replay is sought to its start and played, the output gate is enabled (control
token) once the pose is OK, and the page (landing tab open, 3-D view included) is
photographed when the verdict first reads ``--verdict`` after a LANDING POSSIBLE, with the
telescope's state.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(ROOT))

from console_browser import (  # noqa: E402
    CHROMIUM,
    CHROMIUM_ARGS,
    LRU,
    console_process,
    make_token,
)

from tests.helpers.scene_click import (  # noqa: E402
    TUBE_FRONT_L,
    SceneClicker,
    call_api,
    switch_gate_on,
)

WAIT_S = 600.0
"""Deadline for each step (a loaded machine draws viser's view every few seconds), s."""


def _until(fn, what: str, timeout_s: float = WAIT_S, step_s: float = 0.5):
    deadline = time.monotonic() + timeout_s
    while not (v := fn()):
        if time.monotonic() > deadline:
            raise SystemExit(f"timed out waiting for {what}")
        time.sleep(step_s)
    return v


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="assist_drift_short")
    parser.add_argument("--duration", type=float, default=75.0, help="recorded, s")
    parser.add_argument("--verdict", default="MARGINAL",
                        choices=("LANDING POSSIBLE", "MARGINAL", "NOT POSSIBLE"))
    parser.add_argument("--out", default=str(ROOT / "docs" / "landing-assist.png"))
    args = parser.parse_args()
    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        recording = work / "drift.sqlite"
        subprocess.run([str(LRU), "simulate", "--scenario", args.scenario, "--duration",
                        str(args.duration), "--out", str(recording)], check=True)
        control = make_token(work / "state", "screenshot-control", "control")
        with console_process(work, ["--replay", str(recording)]) as (url, token):
            api = f"{url}/api/v1"
            _until(lambda: switch_gate_on(api, control), "an OK pose")
            call_api(f"{api}/replay", token, {"action": "pause"}, "POST")
            with sync_playwright() as p:
                browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
                # A bridge screen: viser's view wider than its 576 px "mobile" layout.
                page = browser.new_page(viewport={"width": 1920, "height": 1080})
                page.set_default_timeout(WAIT_S * 1000)
                page.goto(url + "/")
                page.wait_for_function("() => !!(window.__lru && window.__lru.landing)")
                # viser's view first: the panel sets its iframe's address when its stream
                # opens, and a click then would wait for that page to load.
                scene = SceneClicker(page, timeout_s=WAIT_S)
                scene.wait_drawn()
                page.get_by_test_id("login-token").fill(token)
                page.get_by_test_id("login-submit").click()
                page.wait_for_function(
                    "() => document.querySelector('[data-testid=login-state]')"
                    ".dataset.role === 'operator'")
                page.get_by_test_id("tab-landing").click()
                point = scene.pick_point(TUBE_FRONT_L, api)
                print(f"clicked the tube: landing point {point}")
                call_api(f"{api}/replay", token, {"action": "seek", "t": 0.0}, "POST")
                call_api(f"{api}/replay", token, {"action": "play"}, "POST")
                _until(lambda: not call_api(f"{api}/status").get("output_enabled"), "the reset")
                _until(lambda: switch_gate_on(api, control), "an OK pose after the seek")

                def shown():
                    switch_gate_on(api, control)  # on again after a DEGRADED moment under load
                    # Now, and after the first LANDING POSSIBLE (not the warm-up MARGINAL of
                    # the start); one call: on a loaded machine each takes a while.
                    v = page.evaluate(
                        "() => window.__lru.landing.history.some("
                        "h => h.verdict === 'LANDING POSSIBLE') && document.querySelector("
                        "'[data-testid=landing-verdict]').dataset.verdict")
                    return v == args.verdict and v

                _until(shown, f"the verdict {args.verdict}", step_s=0.2)
                time.sleep(1.0)  # the 3-D view's gangway in the same colour
                Path(args.out).parent.mkdir(parents=True, exist_ok=True)
                page.screenshot(path=args.out)
                tele = page.get_by_test_id("joint-telescope").get_attribute("data-state")
                browser.close()
    print(f"{args.out}: verdict {args.verdict}, telescope {tele}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
