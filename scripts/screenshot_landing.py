"""Screenshot of the landing assist panel on the drift scenario: ``docs/landing-assist.png``.

Usage: ``python scripts/screenshot_landing.py [--scenario assist_drift_away] [--at-s 42]
[--out docs/landing-assist.png] [--scene]``.

Runs ``lru console --simulate SCENARIO`` on 127.0.0.1 (its own state folder), enables the
output gate (a control token), sets the landing point on the left boat-landing tube by
``PUT /api/v1/landing/point``, waits until the scenario has run ``--at-s`` seconds (the
drift scenario is MARGINAL there) and photographs the page with the landing tab open.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from console_browser import CHROMIUM, CHROMIUM_ARGS, console_process, make_token  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def _call(url: str, token: str | None = None, body: object = None, method: str = "GET"):
    req = urllib.request.Request(url, method=method, data=None if body is None else
                                 json.dumps(body).encode(),
                                 headers={"Content-Type": "application/json",
                                          **({"Authorization": f"Bearer {token}"} if token else {})})
    with urllib.request.urlopen(req, timeout=5.0) as r:  # noqa: S310 - 127.0.0.1 only
        return json.loads(r.read() or b"null")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="assist_drift_away")
    parser.add_argument("--at-s", type=float, default=42.0)
    parser.add_argument("--out", default=str(ROOT / "docs" / "landing-assist.png"))
    parser.add_argument("--scene", action="store_true", help="include the 3-D view")
    args = parser.parse_args()
    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        control = make_token(work / "state", "screenshot-control", "control")
        with console_process(work, ["--simulate", args.scenario]) as (url, token):
            started = time.monotonic()
            api = f"{url}/api/v1"
            while _call(f"{api}/status").get("status") != "OK":
                time.sleep(0.5)
            _call(f"{api}/output", control, {"enabled": True}, "POST")
            _call(f"{api}/landing/point", token, {"x": 7.82, "y": 1.25, "z": 0.0}, "PUT")
            with sync_playwright() as p:
                browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
                page = browser.new_page(viewport={"width": 1280, "height": 900})
                page.goto(url + ("/" if args.scene else "/?scene=0"))
                act = {"force": True, "timeout": 120000}
                page.get_by_test_id("login-token").fill(token, **act)
                page.get_by_test_id("login-submit").click(**act)
                page.get_by_test_id("tab-landing").click(**act)
                while time.monotonic() - started < args.at_s:
                    time.sleep(0.5)
                time.sleep(2.0)
                Path(args.out).parent.mkdir(parents=True, exist_ok=True)
                page.screenshot(path=args.out)
                verdict = page.get_by_test_id("landing-verdict").get_attribute("data-verdict")
                browser.close()
    print(f"{args.out}: verdict {verdict}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
