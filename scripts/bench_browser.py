"""Frame time of the operator page in headless chromium with the 100 Hz stream (issue 9).

    .venv/bin/python scripts/bench_browser.py [--seconds 10] [--bar-ms 50]
        [--pages scene,scene-shared,no-scene,peer]

Starts one console on the simulator (127.0.0.1) and, one after the other in the same
chromium, opens each page of ``--pages``: ``scene`` the page as an operator gets it (3-D view,
the default night palette), ``scene-day`` the same in the day palette (no dimming filter on
the 3-D view), ``scene-fixed`` with the 3-D view's resolution fixed at a pixel ratio of 1
(instead of viser's adaptive one), ``scene-shared`` the operator's page in a chromium that
ignores the panel's ``Origin-Agent-Cluster`` header (``--disable-features=OriginIsolationHeader``:
the panel and the 3-D view then share one renderer process and its main thread, as before the
header), ``no-scene`` without the 3-D view (``?scene=0``), ``peer``
an empty page with only a rAF loop (what this chromium does on this machine at all). For each
it lets the page settle, records ``requestAnimationFrame`` intervals for ``--seconds`` and
prints p50/p95/p99, the stream frames received and the strip-chart redraws, beside the bar
(p95 <= 50 ms) and the ratio to the peer. Exit status 1 when the first page misses the bar.
WebGL runs on SwiftShader here (no GPU), which costs CPU: on a loaded machine the figure says
more about the machine than the page, so note the load with it.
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

SHARED_PROCESS_ARG = "--disable-features=OriginIsolationHeader"
"""Chromium then keeps the panel and its same-site 3-D view in one renderer process."""

PEER_PAGE = """<!doctype html><html><body><script>
window.__lruFrameTimes = []; let last = null;
function f(now) { if (last !== null) window.__lruFrameTimes.push(now - last); last = now;
  requestAnimationFrame(f); }
requestAnimationFrame(f);
</script></body></html>"""

PAGES = {
    "scene": ("/", "night"),
    "scene-shared": ("/", "night"),
    "scene-day": ("/", "day"),
    "scene-fixed": ("/?scene_dpr=1", "night"),
    "no-scene": ("/?scene=0", "night"),
    "peer": (None, None),
}


def measure(browser, url: str, page_kind: str, seconds: float, size: tuple[int, int]) -> dict:
    path, palette = PAGES[page_kind]
    ctx = browser.new_context(viewport={"width": size[0], "height": size[1]})
    try:
        if palette is not None:
            ctx.add_init_script(f"localStorage.setItem('lru.palette', '{palette}')")
        page = ctx.new_page()
        if path is None:
            page.set_content(PEER_PAGE)
            time.sleep(1.0)
        else:
            page.goto(url + path)
            page.wait_for_function("() => window.__lru && window.__lru.stream.live",
                                   timeout=60000)
            time.sleep(3.0)  # charts filling, the 3-D view connected
            page.evaluate("window.__lru.stream.frames = 0; window.__lru.charts.redraws = 0")
        page.evaluate("window.__lruFrameTimes.length = 0")
        time.sleep(seconds)
        ft = np.array(page.evaluate("window.__lruFrameTimes"), dtype=float)
        counts = (page.evaluate("[window.__lru.stream.frames, window.__lru.charts.redraws]")
                  if path is not None else [0, 0])
    finally:
        ctx.close()
    p50, p95, p99 = np.percentile(ft, [50, 95, 99]) if ft.size else (np.nan,) * 3
    return {"page": page_kind, "frames": int(ft.size), "stream": int(counts[0]),
            "redraws": int(counts[1]), "p50": p50, "p95": p95, "p99": p99,
            "load": os.getloadavg()[0]}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--bar-ms", type=float, default=50.0, help="p95 frame-time bar, ms")
    ap.add_argument("--pages", default="scene,scene-shared,no-scene,peer",
                    help=f"comma-separated, measured in this order: {', '.join(PAGES)}")
    ap.add_argument("--no-scene", action="store_true", help="same as --pages no-scene,peer")
    ap.add_argument("--size", default="1280x800")
    args = ap.parse_args()
    size = tuple(int(v) for v in args.size.split("x"))
    pages = ["no-scene", "peer"] if args.no_scene else args.pages.split(",")
    unknown = [p for p in pages if p not in PAGES]
    if unknown:
        ap.error(f"unknown page {unknown[0]!r}; one of {', '.join(PAGES)}")
    results = []
    with tempfile.TemporaryDirectory(prefix="lru-bench-browser-") as tmp, sync_playwright() as p:
        with console_process(Path(tmp), ["--simulate", "default"]) as (url, _token):
            browsers = {}
            try:
                for kind in pages:
                    shared = kind.endswith("-shared")
                    if shared not in browsers:
                        extra = [SHARED_PROCESS_ARG] if shared else []
                        browsers[shared] = p.chromium.launch(executable_path=CHROMIUM,
                                                             args=CHROMIUM_ARGS + extra)
                    results.append(measure(browsers[shared], url, kind, args.seconds, size))
            finally:
                for browser in browsers.values():
                    browser.close()
    peer = next((r for r in results if r["page"] == "peer"), None)
    print(f"{size[0]}x{size[1]}, {args.seconds:g} s per page, on {os.cpu_count()} cores")
    for r in results:
        ratio = f", p95 {r['p95'] / peer['p95']:.2f}x the peer's" if peer and peer is not r else ""
        extra = (f"; {r['stream']} stream frames ({r['stream'] / args.seconds:.0f}/s), "
                 f"{r['redraws']} chart redraws" if r["page"] != "peer" else "")
        print(f"{r['page']:>14}: rAF p50 {r['p50']:.1f} ms, p95 {r['p95']:.1f} ms, "
              f"p99 {r['p99']:.1f} ms over {r['frames']} frames{extra}{ratio} "
              f"(load average {r['load']:.1f})")
    first = results[0]
    ok = first["frames"] > 0 and first["p95"] <= args.bar_ms
    print(f"bar p95 <= {args.bar_ms:g} ms on '{first['page']}': {'met' if ok else 'MISSED'}")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
