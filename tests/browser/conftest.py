"""Browser tests: a REAL console (``lru console`` in a uvicorn subprocess on 127.0.0.1, on the
simulator) driven by Debian's chromium through Playwright.

One console per test module (it takes a few seconds to reach OK); every page gets a route
interceptor that fails the test on any request to a host other than 127.0.0.1, and a console
listener that collects JS errors.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.helpers.browser import CHROMIUM, CHROMIUM_ARGS, Console, open_page

if not Path(CHROMIUM).exists():  # pragma: no cover - `make test` installs it
    pytest.skip("Debian chromium missing (make browser)", allow_module_level=True)


@pytest.fixture(scope="module")
def console(tmp_path_factory) -> Iterator[Console]:
    c = Console(tmp_path_factory.mktemp("console"))
    c.start()
    yield c
    c.stop()


@pytest.fixture(scope="module")
def browser():
    # Per module, not per session: Playwright's sync API keeps an event loop running on the
    # main thread while it is open, which breaks every later test that calls asyncio.run().
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        yield b
        b.close()


@pytest.fixture
def page_of(browser, console):
    opened = []

    def make(*, scene: bool = False, **kw):
        # The 3-D view (WebGL on SwiftShader) costs much CPU: only the tests that look at it
        # load it.
        url = console.url + ("/" if scene else "/?scene=0")
        ctx, page, probe = open_page(browser, url, **kw)
        opened.append(ctx)
        return page, probe

    yield make
    for ctx in opened:
        ctx.close()


