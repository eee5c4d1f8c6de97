"""PNGs of the operator console for the README: day and night, live (simulator) and replay.

    .venv/bin/python scripts/screenshots.py            # writes docs/console-*.png

Starts its own consoles on 127.0.0.1 (one on the simulator, one replaying a short simulated
recording), opens each in Debian's chromium at 1280x800 and captures the page once the strip
charts have filled for a while. Needs /usr/bin/chromium (``make browser``).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from playwright.sync_api import sync_playwright

sys.path.insert(0, str(Path(__file__).resolve().parent))
from console_browser import CHROMIUM, CHROMIUM_ARGS, LRU, console_process  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def capture(browser, url: str, token: str, out: Path, *, palette: str, tab: str,
            settle_s: float, size: tuple[int, int]) -> None:
    page = browser.new_page(viewport={"width": size[0], "height": size[1]})
    page.set_default_timeout(180000)  # WebGL on SwiftShader: slow on a loaded machine
    page.goto(url + "/")
    page.evaluate(f"localStorage.setItem('lru.palette', '{palette}')")
    page.reload()
    page.wait_for_function("() => window.__lru && window.__lru.stream.live", timeout=60000)
    page.get_by_test_id("login-token").fill(token)
    page.get_by_test_id("login-submit").click()
    page.get_by_test_id(f"tab-{tab}").click()
    time.sleep(settle_s)
    page.screenshot(path=str(out), timeout=120000)
    page.close()
    print(f"wrote {out.relative_to(ROOT) if out.is_relative_to(ROOT) else out}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", type=Path, default=ROOT / "docs", help="folder for the PNGs")
    ap.add_argument("--settle", type=float, default=20.0,
                    help="seconds of data on the charts before each capture")
    ap.add_argument("--size", default="1280x800", help="viewport, WxH")
    args = ap.parse_args()
    size = tuple(int(v) for v in args.size.split("x"))
    args.out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="lru-shots-") as tmp, sync_playwright() as p:
        work = Path(tmp)
        browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        with console_process(work / "live", ["--simulate", "default"]) as (url, token):
            for palette in ("day", "night"):
                capture(browser, url, token, args.out / f"console-live-{palette}.png",
                        palette=palette, tab="boxes", settle_s=args.settle, size=size)
        rec = work / "replay.sqlite"
        subprocess.run([str(LRU), "simulate", "--scenario", "default", "--duration", "60",
                        "--seed", "1", "--out", str(rec)], check=True, capture_output=True)
        with console_process(work / "replay", ["--replay", str(rec), "--loop"]) as (url, token):
            for palette in ("day", "night"):
                capture(browser, url, token, args.out / f"console-replay-{palette}.png",
                        palette=palette, tab="replay", settle_s=args.settle, size=size)
        browser.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
