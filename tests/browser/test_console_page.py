"""The operator page in a real chromium against a real console on the simulator (issue 9,
tests 1-6, 8 and 9's measurement). One console serves the whole module."""

from __future__ import annotations

import io
import subprocess
import sys
import time

import numpy as np
import pytest
from PIL import Image

from tests.helpers.browser import LRU, login, open_page, wait_until

READOUTS = ["x", "y", "z", "roll", "pitch", "yaw"]


def wait_live(page, timeout_ms: int = 60000) -> None:
    page.wait_for_function("() => window.__lru && window.__lru.stream.live", timeout=timeout_ms)


def pixels(png: bytes) -> np.ndarray:
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=np.float64)


def luminance(css_rgb: str) -> float:
    """Relative luminance (0 black .. 1 white) of a CSS rgb()/rgba() string."""
    nums = [float(v) for v in css_rgb[css_rgb.index("(") + 1:-1].split(",")[:3]]
    lin = [(c / 255) / 12.92 if c / 255 <= 0.04045 else ((c / 255 + 0.055) / 1.055) ** 2.4
           for c in nums]
    return 0.2126 * lin[0] + 0.7152 * lin[1] + 0.0722 * lin[2]


def api(page, method: str, path: str, body=None) -> dict:
    """A request from inside the page (its cookie, its Origin): {status, body}."""
    return page.evaluate(
        """async ([method, path, body]) => {
            const init = {method, headers: {}};
            if (body !== null) { init.headers['Content-Type'] = 'application/json'; init.body = JSON.stringify(body); }
            const r = await fetch('/api/v1' + path, init);
            const t = await r.text();
            let b = null; try { b = JSON.parse(t); } catch (e) { b = t; }
            return {status: r.status, body: b};
        }""",
        [method, path, body],
    )


def chart_pixels(page, axis: str) -> dict:
    """Checksum and spread of a strip chart's canvas pixels (read in the page)."""
    return page.evaluate(
        """(axis) => {
            const c = document.querySelector(`[data-testid=chart-${axis}] canvas`);
            const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
            let sum = 0, sq = 0, n = 0;
            for (let i = 0; i < d.length; i += 4) {
                const v = d[i] + d[i + 1] + d[i + 2] + d[i + 3];
                sum = (sum + v * (i % 9973 + 1)) % 1e12; sq += v * v; n += 1;
            }
            let mean = 0; for (let i = 0; i < d.length; i += 4) mean += d[i] + d[i + 1] + d[i + 2] + d[i + 3];
            mean /= n;
            return {sum, std: Math.sqrt(Math.max(0, sq / n - mean * mean))};
        }""",
        axis,
    )


def test_readouts_change_and_strip_charts_draw(page_of):
    page, probe = page_of()
    wait_live(page)
    read = lambda: [page.get_by_test_id(f"readout-{a}").inner_text() for a in READOUTS]  # noqa: E731
    first = wait_until(lambda: (v := read()) and all(t != "—" for t in v) and v, 5.0)
    assert first, read()
    shot0 = chart_pixels(page, "z")
    changed = wait_until(lambda: read() != first, 2.0)
    assert changed, f"readouts did not change in 2 s: {first}"
    # the heave readout is a signed number in cm, or says it is not measured when the output
    # flags it (a loaded machine can starve the vertical scanner's matching)
    heave, measured = page.evaluate(
        "() => [document.getElementById('readout-z').innerText,"
        " document.querySelector('[data-testid=readout-box-z]').dataset.measured]")
    if measured == "false":
        assert heave == "not measured"
    else:
        assert heave[0] in "+−" and float(heave[1:]) >= 0, heave
    assert wait_until(lambda: chart_pixels(page, "z")["sum"] != shot0["sum"], 5.0), (
        "heave chart did not redraw")
    assert chart_pixels(page, "z")["std"] > 2.0, "heave chart is blank"
    hover = page.locator(".readout[data-axis=pitch]").get_attribute("title")
    assert "bow" in hover and "DOWN" in hover  # the sign convention on hover
    # the status bar: each sensor of /status with its rate (and latency) and down flag, the
    # output gate and the link, as the backend has them
    st = api(page, "GET", "/status")["body"]
    for name in st["sensors"]:
        shown = page.get_by_test_id(f"sensor-{name}")
        assert shown.count() == 1, name

        def agrees(name=name, shown=shown) -> bool:
            # The page has the status from its stream: on a loaded machine a scanner can go
            # down or up between its frame and this request, so ask again until both agree.
            down = api(page, "GET", "/status")["body"]["sensors"][name]["down"]
            return ("DOWN" in shown.inner_text()) == bool(down)

        assert wait_until(agrees, 5.0, 0.3), name
        assert "Hz" in shown.inner_text() and "latency p50" in shown.get_attribute("title")
    assert page.get_by_test_id("gate-state").inner_text() in ("ON", "OFF")
    assert page.get_by_test_id("link").get_attribute("data-state") == "open"
    probe.check()


class TestSceneView:
    """The page with its 3-D view, loaded once for these checks: viser's WebGL client on
    SwiftShader takes most of a minute to draw on a loaded 2-core machine. The day palette,
    as the night palette dims the view."""

    @pytest.fixture(scope="class")
    @classmethod
    def scene_page(cls, browser, console):
        ctx, page, probe = open_page(browser, console.url + "/", palette="day")
        try:
            wait_live(page)
            page.wait_for_function(
                "() => document.querySelector('[data-testid=status]').dataset.status"
                " !== 'UNKNOWN'")
            frame = page.frame_locator("[data-testid=scene-frame]")
            frame.locator("canvas").first.wait_for(timeout=90000)
            yield page, probe
        finally:
            ctx.close()

    def test_page_loads_offline_without_console_errors(self, scene_page):
        page, probe = scene_page
        # the 3-D view loads its own assets and socket; give it time to fetch everything
        time.sleep(1.0)
        probe.check()
        assert probe.sockets and all(u.startswith("ws://127.0.0.1:") for u in probe.sockets), (
            probe.sockets)
        for tid in ("status", "readout-x", "readout-yaw", "record-start", "record-stop",
                    "recordings-list", "box-editor", "scene-frame", "connection-banner",
                    "login", "palette"):
            assert page.get_by_test_id(tid).count() == 1, tid
        # (The banner itself is test 7's: on a loaded machine SwiftShader can stall this page
        # past the 350 ms staleness limit, which rightly shows it here.)

    def test_viser_iframe_renders_webgl(self, scene_page):
        page, probe = scene_page
        # viser's client is up, and the scene's points arrive at the scene rate
        box = page.get_by_test_id("scene-frame").bounding_box()
        spread: list[float] = []
        # On a loaded machine SwiftShader stalls this page past the stream's staleness limit,
        # and the page rightly greys the view and halves its opacity (the reconnect test checks
        # the greying). This test asks whether WebGL draws, so it looks through that dimming.
        page.add_style_tag(content="body.stale .scene iframe { filter: none !important; }")

        def rendered() -> bool:
            img = pixels(page.screenshot(clip=box, timeout=120000))
            h, w = img.shape[:2]
            # Lower left of the view: WebGL only (viser's notices sit top left, its panel
            # bottom right, the page's software badge top right), where the grid and the stern
            # are drawn.
            spread.append(float(img[int(0.45 * h):, : int(0.4 * w)].std()))
            return spread[-1] > 2.0

        # One screenshot takes seconds on a loaded machine: allow as long as the canvas wait.
        assert wait_until(rendered, 90.0, 0.5), f"the 3-D view stayed blank (pixel std {spread})"
        probe.check()

    def test_frame_time_is_measured(self, scene_page):
        """Issue 9 test 9: rAF frame times of the page with its 3-D view and the 100 Hz
        stream, printed (the 50 ms bar is scripts/bench_browser.py's, not asserted here)."""
        page, probe = scene_page
        page.evaluate("window.__lruFrameTimes.length = 0")
        frames0 = page.evaluate("window.__lru.stream.frames")
        time.sleep(3.0)
        ft = np.array(page.evaluate("window.__lruFrameTimes"), dtype=float)
        frames = page.evaluate("window.__lru.stream.frames") - frames0
        assert ft.size >= 2 and frames > 0  # measured, whatever the figure
        print(f"\nrAF frame time with the 3-D view over 3 s: "
              f"p50 {np.percentile(ft, 50):.1f} ms, p95 {np.percentile(ft, 95):.1f} ms, "
              f"{ft.size} frames; {frames} stream frames", file=sys.stderr)
        probe.check()

    def test_scene_frame_has_no_share_button_nor_software_webgl_notice(self, scene_page):
        """The share button is off (an offline LAN), and viser's "Software WebGL rendering
        detected" notice (it never closes, and covered a third of the view) is removed, while
        the panel still says so in its corner. At 1280x800 viser lays its panel out as a
        bottom sheet whose header holds the share button when it is on."""
        page, probe = scene_page
        frame = page.frame_locator("[data-testid=scene-frame]")
        # connected: the header's connection icon and its settings button are in the DOM
        frame.locator("svg.tabler-icon-cloud-check").first.wait_for(state="attached")
        assert frame.locator("svg.tabler-icon-adjustments").count() >= 1, (
            "viser's header not found")
        assert frame.locator("svg.tabler-icon-share").count() == 0, "viser's share button is shown"
        # The panel's badge names the renderer: SwiftShader, so viser did show its notice...
        badge = page.get_by_test_id("scene-software")
        badge.wait_for(state="visible")
        assert "SwiftShader" in badge.get_attribute("title")
        # ...which the scene server removes as the client connects.
        notices = frame.locator(".mantine-Notification-root", has_text="Software WebGL")
        assert wait_until(lambda: notices.count() == 0, 10.0, 0.2), "viser's notice still shown"
        probe.check()


def test_recording_start_stop_download_and_replay(page_of, console, tmp_path):
    page, probe = page_of()
    wait_live(page)
    login(page, console.token)
    page.get_by_test_id("tab-recordings").click()
    start = page.get_by_test_id("record-start")
    page.wait_for_function("() => !document.querySelector('[data-testid=record-start]').disabled")
    page.get_by_test_id("record-name").fill("browser test")
    page.get_by_test_id("record-note").fill("started from the page")
    start.click()
    page.wait_for_function(
        "() => !document.querySelector('[data-testid=record-stop]').disabled", timeout=20000)
    page.wait_for_function(
        "() => /recording/.test(document.querySelector('[data-testid=recordings-list]').innerText)",
        timeout=20000)
    # elapsed time and size of the running recording, counting up
    elapsed = page.get_by_test_id("record-elapsed")
    page.wait_for_function(
        "() => /\\d\\d:\\d\\d/.test(document.querySelector('[data-testid=record-elapsed]').innerText)"
        " && /\\d (B|kB|MB)/.test(document.querySelector('[data-testid=record-size]').innerText)",
        timeout=20000)
    first = elapsed.inner_text()
    assert wait_until(lambda: elapsed.inner_text() != first, 5.0), first
    page.get_by_test_id("record-stop").click()
    page.wait_for_function(
        "() => /complete/.test(document.querySelector('[data-testid=recordings-list]').innerText)",
        timeout=30000)
    row = page.get_by_test_id("recordings-list").locator("tr", has_text="browser test")
    assert row.count() == 1
    assert "started from the page" in row.inner_text()
    with page.expect_download() as dl:
        row.get_by_text("download").click()
    path = tmp_path / "downloaded.sqlite"
    dl.value.save_as(path)
    assert path.stat().st_size > 0
    out = tmp_path / "poses.csv"
    res = subprocess.run([str(LRU), "replay", str(path), "--out", str(out)],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr[-2000:]
    assert len(out.read_text().splitlines()) > 10
    probe.check()


def _landmark_region(page, scanner: str):
    """A small region of the vessel-frame top view holding landmark inliers, with margin."""
    pts = api(page, "GET", f"/scene/points?scanner={scanner}")["body"]
    v = np.array(pts["vessel"], dtype=float).reshape(-1, 2)
    cls = np.array(pts["point_class"])
    lm = v[cls == 2] if (cls == 2).sum() >= 10 else v[cls == 1]
    assert lm.shape[0] >= 10, "no landmark points to blank"
    # the densest 2 m x 2 m neighbourhood of landmark points
    counts = [(np.abs(lm - p) < 1.0).all(axis=1).sum() for p in lm]
    c = lm[int(np.argmax(counts))]
    return c - 1.0, c + 1.0


def test_blanking_box_drawn_in_the_editor_drops_points(page_of, console):
    page, probe = page_of(ignore_errors=("422",))  # the refused value below is a 422
    wait_live(page)
    login(page, console.token)
    before_boxes = api(page, "GET", "/boxes")["body"]["scanners"]
    scanner = "horizontal" if "horizontal" in before_boxes else sorted(before_boxes)[0]
    page.get_by_test_id("tab-boxes").click()
    page.get_by_test_id("box-scanner").select_option(scanner)
    page.get_by_test_id("box-view-frame").select_option("vessel")
    page.get_by_test_id("box-draw-kind").select_option("exclude")
    page.wait_for_function("() => window.__lru.boxes.points && window.__lru.boxes.points.vessel.length > 0")
    lo, hi = _landmark_region(page, scanner)
    dropped0 = console_dropped(page, scanner)
    page.get_by_test_id("box-canvas").hover()  # the top view does not refit under the pointer
    # drag from one corner of the region to the other on the top view
    corners = page.evaluate(
        """([a0, b0, a1, b1]) => {
            const ed = window.__lru.boxes; ed.view = null; ed.renderCanvas();
            const c = document.querySelector('[data-testid=box-canvas]').getBoundingClientRect();
            const k = c.width / ed.el.canvas.width;
            const p = ed.toCanvas(a0, b0), q = ed.toCanvas(a1, b1);
            return [c.left + p[0] * k, c.top + p[1] * k, c.left + q[0] * k, c.top + q[1] * k];
        }""",
        [lo[0], lo[1], hi[0], hi[1]],
    )
    page.mouse.move(corners[0], corners[1])
    page.mouse.down()
    page.mouse.move((corners[0] + corners[2]) / 2, (corners[1] + corners[3]) / 2, steps=4)
    page.mouse.move(corners[2], corners[3], steps=4)
    page.mouse.up()
    n_before = len(before_boxes[scanner])
    assert page.get_by_test_id(f"box-{n_before}-kind").input_value() == "exclude"
    box_events = "document.querySelectorAll('[data-testid=event-log] li[data-kind=boxes]').length"
    n_events = page.evaluate(box_events)
    page.get_by_test_id("box-apply").click()
    page.wait_for_function(
        "() => /applied/.test(document.querySelector('[data-testid=box-message]').innerText)",
        timeout=20000)
    assert wait_until(lambda: console_dropped(page, scanner) > dropped0 + 5, 8.0), (
        f"dropped points stayed at {console_dropped(page, scanner)} (before {dropped0})")
    page.get_by_test_id("tab-events").click()
    page.wait_for_function(f"() => {box_events} > {n_events}", timeout=20000)
    assert scanner in page.locator("[data-testid=event-log] li[data-kind=boxes]").first.inner_text()
    # the status bar shows the counts too (at the status channel's rate: wait for a frame)
    shown = page.get_by_test_id(f"points-{scanner}")
    assert wait_until(lambda: int(shown.get_attribute("data-dropped")) > dropped0, 10.0), (
        shown.get_attribute("data-dropped"), dropped0)
    # a refused value shows the backend's message next to its field
    page.get_by_test_id("tab-boxes").click()
    page.get_by_test_id(f"box-{n_before}-x_min_m").fill("95")
    page.get_by_test_id(f"box-{n_before}-x_min_m").dispatch_event("change")
    page.get_by_test_id("box-apply").click()
    err = page.locator(f"[data-testid^='box-{n_before}-'][data-testid$='-error']").first
    err.wait_for(timeout=20000)
    assert err.inner_text().strip()
    assert "refused" in page.get_by_test_id("box-message").inner_text()
    res = api(page, "PUT", "/boxes", {"scanner": scanner, "boxes": before_boxes[scanner]})
    assert res["status"] == 200, res
    probe.check()


def console_dropped(page, scanner: str) -> int:
    st = api(page, "GET", "/status")["body"]
    return int(st.get("points", {}).get(scanner, {}).get("dropped", 0))


def test_writes_without_login_are_refused_and_say_why(page_of, console):
    page, probe = page_of(ignore_errors=("401",))
    wait_live(page)
    assert "read-only" in page.get_by_test_id("login-state").inner_text()
    page.get_by_test_id("tab-recordings").click()
    start = page.get_by_test_id("record-start")
    assert start.is_disabled()
    assert "log in" in start.get_attribute("title")
    apply = page.get_by_test_id("box-apply")
    assert apply.is_disabled() and "log in" in apply.get_attribute("title")
    pick = page.get_by_test_id("landing-pick")
    assert pick.is_disabled() and "log in" in pick.get_attribute("title")
    # the backend refuses a write without login, whatever the page does
    boxes = api(page, "GET", "/boxes")["body"]["scanners"]
    scanner = sorted(boxes)[0]
    res = api(page, "PUT", "/boxes", {"scanner": scanner, "boxes": boxes[scanner]})
    assert res["status"] == 401, res
    # a wrong token is refused with the backend's message
    page.get_by_test_id("login-token").fill("not-a-token")
    page.get_by_test_id("login-submit").click()
    page.wait_for_function("() => document.querySelector('[data-testid=login-error]').innerText.length > 0")
    assert "token" in page.get_by_test_id("login-error").inner_text()
    login(page, console.token)
    page.wait_for_function("() => !document.querySelector('[data-testid=record-start]').disabled")
    assert start.get_attribute("title") == ""
    # the operator still may not switch the output gate, and the button says so
    gate = page.get_by_test_id("gate-toggle")
    assert gate.is_disabled() and "needs control" in gate.get_attribute("title")
    # the landing pick needs a 3-D view to click in: this page has none (?scene=0)
    assert pick.is_disabled() and "3-D view is off" in pick.get_attribute("title")
    # the login survives a reload (HttpOnly cookie)
    page.reload()
    page.wait_for_function(
        "() => document.querySelector('[data-testid=login-state]').dataset.role === 'operator'",
        timeout=20000)
    probe.check()


def test_a_gate_change_raises_an_alarm_that_stays_until_acknowledged(page_of, console):
    # 409: the gate refused while the status is out of OK for a moment on a loaded machine
    page, probe = page_of(ignore_errors=("409",))
    wait_live(page)
    login(page, console.make_token("bridge-control", "control"), "control")
    toggle, banner = page.get_by_test_id("gate-toggle"), page.get_by_test_id("alarm-banner")
    page.wait_for_function("() => window.__lru.log.primed")
    assert banner.is_hidden()  # the log's history raises nothing

    def switched(word: str) -> bool:
        # refused (409) while the status is out of OK for a moment on a loaded machine: again
        if page.get_by_test_id("gate-state").inner_text() == word:
            return True
        if not toggle.is_disabled():
            toggle.click()
        return False

    assert wait_until(lambda: switched("ON"), 90.0, 1.0), "the gate never went on"
    banner.wait_for(state="visible", timeout=10000)
    assert "output enabled" in page.get_by_test_id("alarm-text").inner_text()
    assert page.locator("[data-testid=event-log] li[data-level=alarm][data-kind=gate]").count()
    page.get_by_test_id("alarm-ack").click()
    assert banner.is_hidden()
    assert wait_until(lambda: switched("OFF"), 30.0, 1.0)
    banner.wait_for(state="visible", timeout=10000)
    assert "output disabled" in page.get_by_test_id("alarm-text").inner_text()
    probe.check()


def test_palette_switch_changes_luminance_and_survives_reload(page_of):
    page, probe = page_of()
    wait_live(page)
    bg = lambda: luminance(page.evaluate("getComputedStyle(document.body).backgroundColor"))  # noqa: E731
    palette = page.get_by_test_id("palette")
    palette.select_option("day")
    day = bg()
    palette.select_option("night")
    night = bg()
    assert day > 0.5 > 0.02 > night, (day, night)
    # night: no element has a bright background
    brightest = page.evaluate(
        """() => Math.max(...[...document.querySelectorAll('body *')].map(e => {
            const c = getComputedStyle(e).backgroundColor.match(/[\\d.]+/g);
            if (!c || (c.length > 3 && Number(c[3]) === 0)) return 0;
            const [r, g, b] = c.slice(0, 3).map(Number);
            return (0.2126 * r + 0.7152 * g + 0.0722 * b) / 255;
        }))""")
    assert brightest < 0.35, f"a bright background at night ({brightest:.2f})"
    page.reload()
    wait_live(page)
    assert palette.input_value() == "night"
    assert abs(bg() - night) < 1e-6
    palette.select_option("dusk")
    page.reload()
    assert palette.input_value() == "dusk"
    assert night < bg() < day
    probe.check()


def test_layout_fits_1280x800_and_1920x1080(page_of):
    """Everything an operator reads or clicks is on screen, without scrolling, at both sizes;
    the readouts stay big (legible from 2 m: >= 40 px glyphs) and their widest values (sign,
    4 digits and the point; and "not measured") fit their boxes."""
    page, probe = page_of()
    wait_live(page)
    # the status bar at its full width: the sensors arrive with the first status frame
    page.wait_for_function("() => document.querySelectorAll('#sensors .sensor').length > 0")
    for w, h in ((1280, 800), (1920, 1080)):
        page.set_viewport_size({"width": w, "height": h})
        page.wait_for_function(f"() => innerWidth === {w} && innerHeight === {h}")
        got = page.evaluate("""() => {
            const ids = ['status', 'sensors', 'gate-state', 'link', 'login', 'palette',
                         'readout-box-x', 'readout-box-y', 'readout-box-z', 'readout-box-roll',
                         'readout-box-pitch', 'readout-box-yaw', 'scene-frame', 'charts',
                         'chart-x', 'chart-yaw', 'stats', 'tab-boxes', 'tab-recordings',
                         'tab-events'];
            const off = [];
            for (const id of ids) {
                const r = document.querySelector(`[data-testid=${id}]`).getBoundingClientRect();
                if (r.width < 10 || r.height < 10 || r.left < 0 || r.top < 0
                    || r.right > innerWidth + 0.5 || r.bottom > innerHeight + 0.5) off.push(id);
            }
            // Each readout with its widest text, set and measured in this one task (the
            // stream cannot write in between), then given back.
            const clipped = [], fonts = [];
            for (const [id, wide] of [['x', '−888.8'], ['y', '−888.8'], ['z', '−888.8'],
                                      ['roll', '−88.88'], ['pitch', '−88.88'], ['yaw', '−88.88']]) {
                const e = document.getElementById(`readout-${id}`), box = e.closest('.readout');
                const text = e.textContent, unmeasured = box.classList.contains('unmeasured');
                box.classList.remove('unmeasured');
                for (const [t, cls] of [[wide, false], ['not measured', true]]) {
                    box.classList.toggle('unmeasured', cls);
                    e.textContent = t;
                    if (e.scrollWidth > e.clientWidth || e.clientWidth === 0)
                        clipped.push(`${id} "${t}": ${e.scrollWidth} > ${e.clientWidth} px`);
                    if (!cls) fonts.push(parseFloat(getComputedStyle(e).fontSize));
                }
                box.classList.toggle('unmeasured', unmeasured);
                e.textContent = text;
            }
            const de = document.documentElement;
            return {off, clipped, scroll: [de.scrollWidth - innerWidth, de.scrollHeight - innerHeight],
                    font: Math.min(...fonts)};
        }""")
        assert got["off"] == [], (w, h, got)
        assert got["clipped"] == [], (w, h, got)
        assert got["scroll"][0] <= 0 and got["scroll"][1] <= 0, (w, h, got)
        assert got["font"] >= 40, (w, h, got)
    probe.check()
