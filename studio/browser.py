"""Headless Chromium (Debian's system build) driven by Playwright, following the project's measured
recipe (docs: browser-testing.md): the real binary under /usr/lib/chromium, ``?fixedDpr=1``,
``client.get_render`` as a barrier (from a thread), the notification toasts hidden.

Shared by ``aerial-pnp screenshot``, the benchmark and the browser tests."""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any

CHROMIUM = os.environ.get("AERIAL_PNP_CHROMIUM", "/usr/lib/chromium/chromium")
INSTALL_HINT = ("headless Chromium is needed: install Debian's build with `sudo apt-get install chromium` "
                "(or `make chromium`); never `playwright install`")
CHROMIUM_ARGS = ["--disable-background-networking", "--disable-component-update", "--disable-sync",
                 "--no-first-run", "--disable-quic"]
HIDE_TOASTS = ".mantine-Notifications-root{display:none !important}"


class BrowserMissing(RuntimeError):
    """No Chromium binary or no Playwright package: the message says how to install them."""


def check_browser() -> None:
    if not Path(CHROMIUM).exists():
        raise BrowserMissing(f"{CHROMIUM} not found; {INSTALL_HINT}")
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        raise BrowserMissing("the Python package playwright is missing: pip install playwright "
                             "(the package only; the browser is Debian's chromium)") from None


def launch(playwright) -> Any:
    """A headless browser from a started ``sync_playwright()``."""
    check_browser()
    return playwright.chromium.launch(executable_path=CHROMIUM, headless=True, args=CHROMIUM_ARGS)


def with_browser(fn, browser_obj=None):
    """``fn(browser)`` with ``browser_obj`` when given, else with a headless Chromium launched for
    the call and closed after it."""
    if browser_obj is not None:
        return fn(browser_obj)
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        b = launch(pw)
        try:
            return fn(b)
        finally:
            b.close()


def page_url(base_url: str) -> str:
    return base_url.rstrip("/") + "/?fixedDpr=1"


def wait_for_new_client(server, known: set[int], timeout: float = 30.0):
    """The ClientHandle of a browser that connected to viser ``server`` and is not in ``known``."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        for cid, c in server.get_clients().items():
            if cid not in known:
                return c
        time.sleep(0.02)
    raise TimeoutError("the browser did not connect to the studio")


def wait_camera(client, timeout: float = 30.0) -> None:
    """Wait until the client reported its camera (``client.camera.*`` raises before that)."""
    deadline = time.monotonic() + timeout
    while True:
        try:
            _ = client.camera.position, client.camera.wxyz
            return
        except Exception:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.02)


def barrier(client, timeout: float = 30.0) -> None:
    """Return once every scene message sent before this call was applied and drawn by ``client``."""
    client.get_render(8, 8, timeout=timeout)


PANEL_VALUE_JS = """([label, value]) => {
  const xp = `//label[normalize-space()='${label}']/ancestor::div[contains(@class,'mantine-Flex-root')][1]//input`;
  const el = document.evaluate(xp, document, null, XPathResult.FIRST_ORDERED_NODE_TYPE, null).singleNodeValue;
  return el !== null && el.value === value;
}"""


def wait_panel_value(page, label: str, value: str, timeout: float = 30.0) -> None:
    """Wait until the sidebar's input labelled ``label`` shows ``value``: the panel has drawn
    the last update sent to it (its label is not tied to the input, so found by the row)."""
    page.wait_for_function(PANEL_VALUE_JS, arg=[label, value], timeout=timeout * 1000)


def open_studio(browser, studio, width: int = 1280, height: int = 800) -> tuple[Any, Any]:
    """Open the studio in a new page of ``browser``; return ``(page, client)`` once the page drew
    the current scene."""
    known = set(studio.server.get_clients())
    page = browser.new_page(viewport={"width": width, "height": height})
    page.goto(page_url(studio.url))
    client = wait_for_new_client(studio.server, known)
    page.add_style_tag(content=HIDE_TOASTS)
    wait_camera(client)
    barrier(client)
    return page, client
