"""``aerial-pnp screenshot`` end to end in headless Chromium: an edit through the drag code path,
the replan, the capture at a given time and size, and exit code 3 with the failure in the
picture."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np

from studio import palette as P

REPO = Path(__file__).resolve().parent.parent
CLI = [sys.executable, "-c", "import sys; from studio.cli import main; sys.exit(main())"]


def _png(path: Path) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(path).convert("RGB"))


def test_screenshot_of_an_infeasible_edit_exits_3_and_shows_the_failure(
    browser, simple_scene_path, tmp_path, helpers
):
    del browser  # the fixture fails the test clearly when Chromium is missing
    out = tmp_path / "fail.png"
    r = subprocess.run(
        CLI
        + [
            "screenshot",
            str(simple_scene_path),
            "--out",
            str(out),
            "--edit",
            "block=2,0,1.5",
            "--time",
            "5",
            "--size",
            "900x600",
        ],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=180,
    )
    assert r.returncode == 3, r.stderr
    assert "FAILED at" in r.stderr and str(out) in r.stderr
    img = _png(out)
    assert img.shape == (600, 900, 3)
    red = helpers.color_mask(img, P.FAILURE, tol=60).sum()
    assert red > 200, f"no failure highlight in the picture ({red} red pixels)"


def test_screenshot_in_process_exit_0(browser, simple_scene, tmp_path):
    from studio.screenshot import take_screenshot

    out = tmp_path / "ok.png"
    res = take_screenshot(
        simple_scene, out, ["task-0=2,0.3,1.0"], time_s=0.0, size="640x480", browser_obj=browser
    )
    assert res.code == 0, res.message
    assert res.status.startswith("ok") and _png(out).shape == (480, 640, 3)


def test_screenshot_takes_a_bundled_scenes_name_like_every_command(monkeypatch, capsys):
    """``aerial-pnp screenshot rack_pick`` reads the bundled scene (it said "cannot read file")."""
    import argparse

    from planner_core.bundled import bundled_scenes_dir
    from studio import screenshot

    seen = {}

    def fake(scene, out, edits, time_s, size, scene_path=None, gizmos=False):
        seen.update(scene=scene, path=scene_path)
        return screenshot.ShotResult(0, "wrote x", out, "ok")

    monkeypatch.setattr(screenshot, "take_screenshot", fake)
    args = argparse.Namespace(
        scene="rack_pick", out="x.png", edit=None, time=None, size="10x10", gizmos=False
    )
    assert screenshot.cmd_screenshot(args) == 0
    assert seen["path"] == bundled_scenes_dir() / "rack_pick.json"
    assert seen["scene"].obstacle("rack").geometry is not None
    args.scene = "no_such_scene"
    assert screenshot.cmd_screenshot(args) == 2
    assert "no_such_scene" in capsys.readouterr().err
