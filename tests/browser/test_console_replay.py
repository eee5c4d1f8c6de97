"""The page on a replay of a real, laser-only SICK capture (LMS511, no IMU: x, y and yaw are
measured, z, roll and pitch are not). Issue 9: the readouts of unmeasured axes say so instead
of showing a number; the replay controls pause, seek and play; a stall (a paused replay) greys
every value and shows as a gap in the strip charts, not as a line. Its own console."""

from __future__ import annotations

import subprocess

import pytest

from tests.helpers.browser import LRU, Console, login, wait_until
from tests.helpers.lms511_capture import LMS511, ROOM_CONFIG


STALE_READOUTS = """() => {
    const probe = document.createElement('span');
    probe.style.color = getComputedStyle(document.documentElement).getPropertyValue('--stale').trim();
    document.body.appendChild(probe);
    const want = getComputedStyle(probe).color; probe.remove();
    return ['x','y','z','roll','pitch','yaw'].every(
        a => getComputedStyle(document.getElementById('readout-' + a)).color === want);
}"""


@pytest.fixture(scope="module")
def console(tmp_path_factory):
    if not LMS511.exists():
        pytest.skip("../shared/data/sick not present")
    work = tmp_path_factory.mktemp("replay-console")
    rec = work / "lms511.sqlite"
    subprocess.run([str(LRU), "import-capture", str(LMS511), "--out", str(rec)], check=True,
                   capture_output=True, timeout=120)
    c = Console(work, source=["--replay", str(rec), "--loop"], extra_config=ROOM_CONFIG)
    try:
        c.start()
        yield c
    finally:
        c.stop()


def readout(page, axis: str) -> str:
    return page.get_by_test_id(f"readout-{axis}").inner_text()


def test_unmeasured_axes_read_not_measured(page_of):
    page, probe = page_of()
    page.wait_for_function("() => window.__lru && window.__lru.stream.live", timeout=60000)
    # The reference settles within the first second of the 5.4 s capture; from then on the
    # output flags z, roll and pitch (no IMU, one horizontal scanner).
    page.wait_for_function(
        "() => document.querySelector('[data-testid=readout-box-z]').dataset.measured === 'false'",
        timeout=30000)
    for axis in ("z", "roll", "pitch"):
        box = page.get_by_test_id(f"readout-box-{axis}")
        assert box.get_attribute("data-measured") == "false", axis
        assert readout(page, axis) == "not measured", axis
        assert "NOT MEASURED" in box.get_attribute("title")
    measured = wait_until(lambda: all(
        page.get_by_test_id(f"readout-box-{a}").get_attribute("data-measured") == "true"
        and readout(page, a)[0] in "+−" for a in ("x", "y", "yaw")), 10.0)
    assert measured, [readout(page, a) for a in ("x", "y", "yaw")]
    # the unmeasured readout is drawn in the stale grey while the page is live; a measured
    # one is not (except while its status is INITIALISING, after each loop of the capture)
    page.wait_for_function("""() => {
        const p = document.createElement('span');
        p.style.color = getComputedStyle(document.documentElement).getPropertyValue('--stale').trim();
        document.body.appendChild(p); const want = getComputedStyle(p).color; p.remove();
        const grey = (a) => getComputedStyle(document.getElementById('readout-' + a)).color === want;
        const x = document.querySelector('[data-testid=readout-box-x]').dataset;
        return window.__lru.stream.live && grey('z') && x.axisStatus === 'OK' && !grey('x');
    }""", timeout=15000)
    # the heave chart gets no line for an unmeasured axis; the surge chart does
    page.wait_for_function(
        "() => window.__lru.charts.shown('x')[1].filter(v => v !== null).length > 5")
    assert all(v is None for v in page.evaluate("window.__lru.charts.shown('z')[1]"))
    # and the motion statistics give no figures for it
    page.wait_for_function(
        "() => document.querySelector('[data-testid=stats-z]').dataset.measured === 'false'",
        timeout=10000)
    assert "not measured" in page.get_by_test_id("stats-z").inner_text()
    assert page.get_by_test_id("stats-x").get_attribute("data-measured") == "true"
    probe.check()


def test_paused_replay_greys_out_and_leaves_a_gap(page_of, console):
    page, probe = page_of()
    page.wait_for_function("() => window.__lru && window.__lru.stream.live", timeout=60000)
    login(page, console.token)
    page.get_by_test_id("tab-replay").click()
    pause = page.get_by_test_id("replay-pause")
    page.wait_for_function("() => !document.querySelector('[data-testid=replay-pause]').disabled")
    page.wait_for_function(
        "() => window.__lru.charts.shown('x')[1].filter(v => v !== null).length > 5")
    pause.click()
    page.wait_for_function(
        "() => { const b = document.querySelector('[data-testid=connection-banner]');"
        " return !b.hidden && /replay paused/.test(b.innerText); }", timeout=10000)
    assert page.evaluate(STALE_READOUTS), "values did not grey out while the replay is paused"
    assert "paused" in page.get_by_test_id("replay-time").inner_text()
    t_pause = page.evaluate("window.__lru.charts.lastT")
    page.get_by_test_id("replay-play").click()
    page.get_by_test_id("connection-banner").wait_for(state="hidden", timeout=10000)
    # After the stall the surge chart's data holds a break (null) where the pause was, with
    # samples on both sides. (Replay time runs on across a pause: only the page saw the stall.)
    page.wait_for_function("""(tp) => {
        const [x, y] = window.__lru.charts.shown('x');
        const k = y.findIndex((v, i) => v === null && Math.abs(x[i] - tp) < 0.1);
        return k > 0 && y.slice(0, k).some(v => v !== null) && y.slice(k).some(v => v !== null);
    }""", arg=t_pause, timeout=10000)
    # ... put there because the page saw the stream stop (whatever the poses after it say)
    assert page.evaluate(
        "(tp) => window.__lru.charts.gapTimes.some("
        "    g => g.why === 'stall' && Math.abs(g.t - tp) < 0.1)",
        t_pause), page.evaluate("window.__lru.charts.gapTimes")
    # A seek: replay time continues without a jump, but the motion jumps and the reference is
    # reset (an event, then INITIALISING poses): that is a break in the line too.
    t_seek = page.evaluate("window.__lru.charts.lastT")
    seek = page.get_by_test_id("replay-seek")
    seek.fill("4")
    seek.dispatch_event("change")
    page.wait_for_function(
        "() => /replay seek/.test(document.querySelector('[data-testid=event-log]').innerText)",
        timeout=10000)
    page.wait_for_function(
        "(ts) => window.__lru.charts.gapTimes.some(g => g.t >= ts && g.t < ts + 1.0)",
        arg=t_seek, timeout=10000)
    assert page.get_by_test_id("replay-message").inner_text() == ""
    probe.check()
