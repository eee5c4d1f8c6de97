"""Issue 9 test 7: kill the console's web process under an open page: within 1 s the banner
says "connection lost" and every value greys out; restart it and the same page (no reload)
recovers by itself. Its own console, since it kills it."""

from __future__ import annotations

import time

from tests.helpers.browser import wait_until

STALE_CHECK = """() => {
    const stale = getComputedStyle(document.documentElement).getPropertyValue('--stale').trim();
    const probe = document.createElement('span'); probe.style.color = stale;
    document.body.appendChild(probe);
    const want = getComputedStyle(probe).color; probe.remove();
    const ids = ['readout-x','readout-y','readout-z','readout-roll','readout-pitch','readout-yaw'];
    return ids.every(id => getComputedStyle(document.getElementById(id)).color === want)
        && getComputedStyle(document.querySelector('[data-testid=status]')).color === want;
}"""


def test_backend_killed_then_restarted(page_of, console):
    page, probe = page_of(ignore_errors=("ERR_CONNECTION_REFUSED", "WebSocket", "Failed to load"))
    page.wait_for_function("() => window.__lru && window.__lru.stream.live", timeout=60000)
    page.evaluate("window.__sameDocument = 'yes'")
    banner = page.get_by_test_id("connection-banner")
    assert banner.is_hidden()
    assert not page.evaluate(STALE_CHECK)

    console.kill_web()
    t_kill = time.monotonic()
    page.wait_for_function(
        "() => { const b = document.querySelector('[data-testid=connection-banner]');"
        " return !b.hidden && /connection lost/.test(b.innerText); }", timeout=1000)
    t_banner = time.monotonic() - t_kill
    assert page.evaluate(STALE_CHECK), "values did not grey out"
    print(f"\nbanner {t_banner * 1000:.0f} ms after SIGKILL of the web process")

    console.start()
    banner.wait_for(state="hidden", timeout=15000)
    assert page.evaluate("window.__sameDocument") == "yes"  # recovered without a reload
    # the numbers move again (any of them: on a loaded machine heave may read "not measured")
    read = lambda: [page.get_by_test_id(f"readout-{a}").inner_text()  # noqa: E731
                    for a in ("x", "y", "z", "roll", "pitch", "yaw")]
    before = read()
    assert wait_until(lambda: read() != before, 3.0), before
    assert not page.evaluate(STALE_CHECK)
    assert probe.foreign == []
