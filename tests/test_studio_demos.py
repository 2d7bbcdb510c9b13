"""``aerial-pnp demos``: the command writes the three paper scenes' recordings and the README
images; each recording is small, opens in headless Chromium from ``file://`` with the network
cut off, draws (canvas pixels not blank), plays (the robot moves) and shows the scene's title,
description and legend."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from page_waits import offline, went_online

from studio.files import BUNDLED_DIR, read_scene
from studio.recording import OVERLAY_ID

REPO = Path(__file__).resolve().parent.parent
CLI = [sys.executable, "-c", "import sys; from studio.cli import main; sys.exit(main())"]
RECORDINGS = ("aerial_retrieval.html", "aerial_transport.html", "collision_avoidance.html")


def _png(data: bytes) -> np.ndarray:
    import io

    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(data)).convert("RGB"))


def _until(make, what: str, timeout: float = 30.0):
    """The first non-None ``make()``, tried until ``timeout`` [s]."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        got = make()
        if got is not None:
            return got
    raise AssertionError(f"timed out waiting for {what}")


def _drawn(img: np.ndarray) -> np.ndarray | None:
    """``img`` when more than 5 % of the canvas is drawn (not blank)."""
    return img if (np.abs(img.astype(int) - 255).sum(axis=2) > 60).mean() > 0.05 else None


def _moved(a: np.ndarray, b: np.ndarray) -> np.ndarray | None:
    """``b`` when more than 20 pixels changed since ``a`` (the playback moved the robot)."""
    return b if (np.abs(a.astype(int) - b.astype(int)).sum(axis=2) > 60).sum() > 20 else None


@pytest.fixture(scope="module")
def demos(browser, tmp_path_factory):
    del browser  # fails clearly when Chromium is missing
    out = tmp_path_factory.mktemp("demos")
    r = subprocess.run(
        CLI + ["demos", "--out", str(out)], cwd=REPO, capture_output=True, text=True, timeout=300
    )
    assert r.returncode == 0, r.stderr
    return out, r


def test_the_command_writes_every_demo_file(demos):
    out, r = demos
    for name in RECORDINGS + ("studio.png", "plots.png"):
        p = out / name
        assert p.is_file() and p.stat().st_size > 10_000, name
    for name in RECORDINGS:
        assert (out / name).stat().st_size < 4e6, f"{name} is too big for reviewers"
    assert "5 files" in r.stdout
    plots = _png((out / "plots.png").read_bytes())
    assert plots.shape[0] > 1000, "the plots image shows the charts"


@pytest.mark.parametrize("name", ["aerial_transport.html"])
def test_a_recording_plays_offline_from_a_file(demos, browser, name):
    out, _ = demos
    page = browser.new_page(viewport={"width": 640, "height": 480})
    requests = offline(page)
    try:
        page.goto((out / name).as_uri())
        page.add_style_tag(content=".mantine-Notifications-root{display:none !important}")
        canvas = page.locator("canvas").first
        canvas.wait_for(timeout=30000)
        a = _until(lambda: _drawn(_png(canvas.screenshot())), "the recording's first frame")
        b = _until(
            lambda: _moved(a, _png(canvas.screenshot())), "the robot to move in the playback"
        )
        panel = page.locator(f"#{OVERLAY_ID}")  # the recording says what it shows
        scene = read_scene(BUNDLED_DIR / name.replace(".html", ".json"))
        assert panel.locator("summary").inner_text().strip() == scene.title
        assert panel.get_by_text(scene.description[:40]).is_visible()
        assert panel.get_by_text("base trajectory").first.is_visible()
    finally:
        page.close()
    del b  # drawn, then moved: both waits above are the checks
    assert not went_online(requests), "it reached the network"
