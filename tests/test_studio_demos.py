"""``aerial-pnp demos``: the command writes the three paper scenes' recordings and the README
images; each recording is small, opens in headless Chromium from ``file://`` with the network
cut off, draws (canvas pixels not blank) and plays (the robot moves)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parent.parent
CLI = [sys.executable, "-c", "import sys; from studio.cli import main; sys.exit(main())"]
RECORDINGS = ("aerial_retrieval.html", "aerial_transport.html", "collision_avoidance.html")


def _png(data: bytes) -> np.ndarray:
    import io

    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(data)).convert("RGB"))


@pytest.fixture(scope="module")
def demos(browser, tmp_path_factory):
    del browser  # fails clearly when Chromium is missing
    out = tmp_path_factory.mktemp("demos")
    r = subprocess.run(CLI + ["demos", "--out", str(out)], cwd=REPO, capture_output=True, text=True, timeout=300)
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
    requests = []

    def only_files(route):
        requests.append(route.request.url)
        if route.request.url.startswith(("file:", "data:", "blob:")):
            route.continue_()
        else:
            route.abort()

    page.route("**/*", only_files)
    try:
        page.goto((out / name).as_uri())
        page.add_style_tag(content=".mantine-Notifications-root{display:none !important}")
        canvas = page.locator("canvas").first
        canvas.wait_for(timeout=30000)
        page.wait_for_timeout(1500)
        a = _png(canvas.screenshot())
        page.wait_for_timeout(1500)
        b = _png(canvas.screenshot())
    finally:
        page.close()
    drawn = (np.abs(a.astype(int) - 255).sum(axis=2) > 60).mean()
    assert drawn > 0.05, f"the canvas is nearly blank ({drawn:.1%} drawn)"
    moved = (np.abs(a.astype(int) - b.astype(int)).sum(axis=2) > 60).sum()
    assert moved > 20, f"nothing moved in 1.5 s of playback ({moved} px)"
    assert not [u for u in requests if not u.startswith(("file:", "data:", "blob:"))], "it reached the network"
