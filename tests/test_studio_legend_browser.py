"""The legend and the camera in a real browser (headless Debian Chromium): the legend lists the
visible layers and changes when a layer's checkbox is clicked on the page; a camera preset button
and *Follow robot* move the browser's camera (the positions the browser reports back, waited
for). One page for the module; every wait is for a condition, with a deadline."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from studio import camera
from studio.browser import open_studio
from studio.legend import LEGEND_ID

VIEW = (1000, 900)
DEADLINE_S = 90.0
"""How long a wait may last before it fails (each returns as soon as its condition holds)."""

LEGEND_JS = f"""() => {{
  const el = document.getElementById('{LEGEND_ID}');
  return el === null ? null : [el.dataset.layers, el.innerText];
}}"""
"""The legend's visible layers (``data-layers``) and its text as the page shows them."""


class Reported:
    """The camera poses the browser reports (viser's camera messages), kept as they arrive."""

    def __init__(self, client):
        self.cond = threading.Condition()
        self.poses: list[tuple[np.ndarray, np.ndarray]] = []
        client.camera.on_update(self._add)

    def _add(self, cam) -> None:
        with self.cond:
            self.poses.append((np.array(cam.position, float), np.array(cam.look_at, float)))
            self.cond.notify_all()

    def mark(self) -> int:
        with self.cond:
            return len(self.poses)

    def wait(self, start: int, want, what: str) -> None:
        """Until a pose reported since ``mark()`` gave ``start`` satisfies ``want(position,
        look_at)``."""
        with self.cond:
            ok = self.cond.wait_for(
                lambda: any(want(p, q) for p, q in self.poses[start:]), DEADLINE_S
            )
            last = self.poses[-1] if self.poses else None
        assert ok, f"the browser never reported {what} (last: {last})"


@pytest.fixture(scope="module")
def page_client(browser, studio):
    page, client = open_studio(browser, studio, *VIEW)
    page.set_default_timeout(DEADLINE_S * 1000)
    yield page, client, Reported(client)
    studio.gui.camera.follow.value = False
    page.close()


def _legend(page, want, what: str) -> tuple[str, str]:
    handle = page.wait_for_function(
        f"() => {{ const r = ({LEGEND_JS})(); return r !== null && ({want}) ? r : null; }}",
        timeout=DEADLINE_S * 1000,
    )
    out = handle.json_value()
    assert out is not None, what
    return out[0], out[1]


def _checkbox(page, label: str):
    return page.locator(
        f"xpath=//label[normalize-space()='{label}']/ancestor::div[contains(@class,"
        f"'mantine-Flex-root')][1]//input"
    ).first


def _click_counted(studio, locator) -> None:
    """Click ``locator`` with the mouse and wait until the studio handled the event."""
    before = studio.handled.total("gui")
    locator.click()
    assert studio.handled.wait_total(before, "gui", timeout=DEADLINE_S), "click never handled"


def test_the_legend_lists_the_visible_layers_and_follows_a_checkbox(studio, page_client):
    page, _, _ = page_client
    layers, text = _legend(page, "r[0].split(' ').includes('path')", "no legend with the path")
    assert "A* path" in text and "safe flight corridor" in text
    assert "no_avoidance" not in layers.split(), "a hidden layer is not in the legend"
    assert "base speed" in text and " m/s" in text
    page.get_by_text("Layers", exact=True).first.click()
    box = _checkbox(page, "A* path")
    try:
        _click_counted(studio, box)
        assert studio.toggles["path"] is False
        layers, text = _legend(
            page, "!r[0].split(' ').includes('path')", "the legend kept the hidden path"
        )
        assert "A* path" not in text and "safe flight corridor" in text
    finally:
        if not studio.toggles["path"]:
            _click_counted(studio, box)
    _legend(page, "r[0].split(' ').includes('path')", "the path came back in the legend")


def test_a_camera_preset_button_moves_the_browsers_camera(studio, page_client):
    page, client, reported = page_client
    want = camera.preset(studio.scene, "Top")
    before = np.array(client.camera.position, float)
    assert np.linalg.norm(before - want.position) > 0.5, "the camera starts elsewhere"

    def from_above(p, q) -> bool:  # the preset's pose, whatever fov the page has
        d = q - p
        return p[2] > studio.scene.bounds.max[2] and d[2] < -0.99 * np.linalg.norm(d)

    n = reported.mark()
    page.get_by_role("button", name="Top", exact=True).click()
    reported.wait(n, from_above, "a camera looking down from above the room")
    iso = camera.preset(studio.scene, "Iso")
    n = reported.mark()
    page.get_by_role("button", name="Iso", exact=True).click()
    reported.wait(
        n, lambda p, q: np.linalg.norm(p - iso.position) < 0.05, "the three-quarter view's position"
    )


def test_follow_robot_keeps_the_camera_on_the_robot(studio, page_client):
    page, client, reported = page_client
    _click_counted(studio, _checkbox(page, "Follow robot"))
    try:
        t = 0.6 * studio.timeline.duration
        target = camera.robot_position(studio.shown_plan(), t)
        n = reported.mark()
        studio.set_time(t)  # as the slider does: the camera follows the robot there
        reported.wait(
            n, lambda p, q: np.linalg.norm(q - target) < 0.02, "a camera looking at the robot"
        )
    finally:
        _click_counted(studio, _checkbox(page, "Follow robot"))
    assert studio.gui.camera.follow.value is False
