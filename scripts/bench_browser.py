"""Frame time of the operator page in headless chromium with the 100 Hz stream (issue 9).

    .venv/bin/python scripts/bench_browser.py [--seconds 10] [--bar-ms 50]

Starts a console on the simulator (127.0.0.1), opens the page with the 3-D view, lets it
settle, then records ``requestAnimationFrame`` intervals for ``--seconds`` and prints
p50/p95/p99 and the stream frames received, beside the bar (p95 <= 50 ms). Exit status 1 when
the bar is missed. WebGL runs on SwiftShader here (no GPU), which costs CPU: on a loaded
machine the figure says more about the machine than the page, so note the load with it.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from playwright.sync_api import sync_playwright

sys.path.insert(0, str(Path(__file__).resolve().parent))
from console_browser import CHROMIUM, CHROMIUM_ARGS, console_process  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--bar-ms", type=float, default=50.0, help="p95 frame-time bar, ms")
    ap.add_argument("--no-scene", action="store_true", help="without the 3-D view iframe")
    ap.add_argument("--size", default="1280x800")
    args = ap.parse_args()
    w, h = (int(v) for v in args.size.split("x"))
    with tempfile.TemporaryDirectory(prefix="lru-bench-browser-") as tmp, sync_playwright() as p:
        with console_process(Path(tmp), ["--simulate", "default"]) as (url, _token):
            browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
            page = browser.new_page(viewport={"width": w, "height": h})
            page.goto(url + ("/?scene=0" if args.no_scene else "/"))
            page.wait_for_function("() => window.__lru && window.__lru.stream.live",
                                   timeout=60000)
            time.sleep(3.0)  # charts filling, the 3-D view connected
            page.evaluate("window.__lruFrameTimes.length = 0; window.__lru.stream.frames = 0")
            time.sleep(args.seconds)
            ft = np.array(page.evaluate("window.__lruFrameTimes"), dtype=float)
            frames = int(page.evaluate("window.__lru.stream.frames"))
            browser.close()
    load = os.getloadavg()[0]
    p50, p95, p99 = np.percentile(ft, [50, 95, 99]) if ft.size else (np.nan,) * 3
    ok = bool(ft.size) and p95 <= args.bar_ms
    print(f"page {'without' if args.no_scene else 'with'} the 3-D view, {w}x{h}, "
          f"{args.seconds:g} s: {ft.size} animation frames, {frames} stream frames "
          f"({frames / args.seconds:.0f}/s)")
    print(f"rAF frame time p50 {p50:.1f} ms, p95 {p95:.1f} ms, p99 {p99:.1f} ms; "
          f"bar p95 <= {args.bar_ms:g} ms: {'met' if ok else 'MISSED'} "
          f"(load average {load:.1f} on {os.cpu_count()} cores)")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
