"""Headless Chromium (Debian's system build) driven by Playwright, following the project's measured
recipe (docs: browser-testing.md): the real binary under /usr/lib/chromium, ``?fixedDpr=1``,
``client.get_render`` as a barrier (from a thread), the notification toasts hidden.

Shared by ``aerial-pnp screenshot``, the benchmark and the browser tests."""

from __future__ import annotations

import math
import os
import time
import weakref
from pathlib import Path
from typing import Any

CHROMIUM = os.environ.get("AERIAL_PNP_CHROMIUM", "/usr/lib/chromium/chromium")
INSTALL_HINT = (
    "headless Chromium is needed: install Debian's build with `sudo apt-get install chromium` "
    "(or `make chromium`); never `playwright install`"
)
CHROMIUM_ARGS = [
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-quic",
]
HIDE_TOASTS = ".mantine-Notifications-root{display:none !important}"
HIDE_TOASTS_ID = "aerial-pnp-hide-toasts"


class BrowserMissing(RuntimeError):
    """No Chromium binary or no Playwright package: the message says how to install them."""


def check_browser() -> None:
    if not Path(CHROMIUM).exists():
        raise BrowserMissing(f"{CHROMIUM} not found; {INSTALL_HINT}")
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        raise BrowserMissing(
            "the Python package playwright is missing: pip install playwright "
            "(the package only; the browser is Debian's chromium)"
        ) from None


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


PANEL_SYNC_ID = "aerial-pnp-panel-sync"
PANEL_SYNC_JS = """([id, n]) => {
  const e = document.getElementById(id);
  return e !== null && e.dataset.n === String(n);
}"""
# client -> (its marker, the last number sent); by the handle, not its id: another studio in the
# same process numbers its clients from the start again
_panel_markers: weakref.WeakKeyDictionary[Any, tuple[Any, int]] = weakref.WeakKeyDictionary()


def panel_barrier(page, client, timeout: float = 30.0) -> None:
    """Return once ``page`` (the page of ``client``) has applied every message sent to it before
    this call: a numbered marker, an empty element of that client's own sidebar, is sent behind
    them and waited for in the page's DOM. viser applies a connection's messages in order and
    commits a batch's panel updates together, so the panel shows everything before the marker.
    About one frame, where ``barrier`` (a render of the scene) costs three: for the panel's
    state; what must be drawn in the canvas needs ``barrier``."""
    marker, n = _panel_markers.get(client, (None, 0))
    n += 1
    html = f'<span id="{PANEL_SYNC_ID}" data-n="{n}"></span>'
    if marker is None:
        marker = client.gui.add_html(html)
    else:
        marker.content = html
    _panel_markers[client] = (marker, n)
    client.flush()
    page.wait_for_function(PANEL_SYNC_JS, arg=[PANEL_SYNC_ID, n], timeout=timeout * 1000)


PANEL_VALUE_JS = """([label, value]) => {
  const xp = `//label[normalize-space()='${label}']` +
    `/ancestor::div[contains(@class,'mantine-Flex-root')][1]//input`;
  const el = document.evaluate(
    xp, document, null, XPathResult.FIRST_ORDERED_NODE_TYPE, null
  ).singleNodeValue;
  return el !== null && el.value === value;
}"""


def wait_panel_value(page, label: str, value: str, timeout: float = 30.0) -> None:
    """Wait until the sidebar's input labelled ``label`` shows ``value``: the panel has drawn
    the last update sent to it (its label is not tied to the input, so found by the row)."""
    page.wait_for_function(PANEL_VALUE_JS, arg=[label, value], timeout=timeout * 1000)


SHOW_TOASTS_JS = """([id, css, show]) => {
  const old = document.getElementById(id);
  if (old) old.remove();
  if (!show) {
    const s = document.createElement('style');
    s.id = id;
    s.textContent = css;
    document.head.appendChild(s);
  }
}"""


def show_toasts(page, show: bool = True) -> None:
    """Show or hide the notification toasts of ``page`` (hidden for stable pictures: SwiftShader
    always raises "Software WebGL rendering detected")."""
    page.evaluate(SHOW_TOASTS_JS, [HIDE_TOASTS_ID, HIDE_TOASTS, show])


def open_studio(
    browser,
    studio,
    width: int = 1280,
    height: int = 800,
    toasts: bool = False,
    timeout: float = 30.0,
) -> tuple[Any, Any]:
    """Open the studio in a new page of ``browser``; return ``(page, client)`` once the page drew
    the current scene (each wait at most ``timeout`` [s]). ``toasts`` False hides the notification
    toasts (``show_toasts``)."""
    known = set(studio.server.get_clients())
    page = browser.new_page(viewport={"width": width, "height": height})
    page.goto(page_url(studio.url), timeout=timeout * 1000)
    client = wait_for_new_client(studio.server, known, timeout)
    show_toasts(page, toasts)
    wait_camera(client, timeout)
    barrier(client, timeout)
    return page, client


# ----------------------------------------------------------------------------- a person's mouse
def _wxyz_matrix(wxyz) -> Any:
    import numpy as np

    w, x, y, z = (float(v) for v in wxyz)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def page_point(page, client, p) -> tuple[float, float] | None:
    """World point ``p`` [m] -> page pixels, from the client's camera (OpenCV axes); None when it
    lies behind the camera."""
    import numpy as np

    cam = client.camera
    pc = _wxyz_matrix(cam.wxyz).T @ (np.asarray(p, float) - np.asarray(cam.position, float))
    if pc[2] <= 1e-6:
        return None
    H, W = cam.image_height, cam.image_width
    f = (H / 2.0) / math.tan(cam.fov / 2.0)
    box = page.locator("canvas").first.bounding_box()
    u, v = f * pc[0] / pc[2] + W / 2.0, f * pc[1] / pc[2] + H / 2.0
    return box["x"] + u * box["width"] / W, box["y"] + v * box["height"] / H


def gizmo_drag_points(page, client, gizmo, axis: int, metres: float, margin: float = 8.0):
    """Page pixels where a drag of ``gizmo``'s translation arrow ``axis`` (0 x, 1 y, 2 z) by about
    ``metres`` starts and ends (grabbed near the arrow's tip, beyond the rotation arcs), or None
    when either lies off the canvas."""
    import numpy as np

    d = _wxyz_matrix(gizmo.wxyz)[:, axis]
    grab = np.asarray(gizmo.position, float) + 0.88 * gizmo.scale * d
    a, b = page_point(page, client, grab), page_point(page, client, grab + metres * d)
    box = page.locator("canvas").first.bounding_box()
    for p in (a, b):
        if p is None or not (
            box["x"] + margin < p[0] < box["x"] + box["width"] - margin
            and box["y"] + margin < p[1] < box["y"] + box["height"] - margin
        ):
            return None
    return a, b


def mouse_drag(page, a, b, steps: int = 8) -> None:
    """Press at ``a``, move to ``b`` in ``steps`` mouse events, release (page pixels)."""
    page.bring_to_front()  # a background page gets few animation frames: its mouse events crawl
    page.mouse.move(*a)
    page.mouse.down()
    page.mouse.move(*b, steps=steps)
    page.mouse.up()
