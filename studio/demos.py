"""``aerial-pnp demos [--out static]``: the reviewers' files, made in one go.

- ``<scene>.html`` for each paper scene: a self-contained recording of its plan (the robot's
  motion at ``exports.RECORDING_HZ``), which plays offline from ``file://`` and explains itself
  (``recording``: the scene's title and description, the legend, the phase over the robot);
- ``studio.png``: the studio page on the aerial transport scene;
- ``plots.png``: the studio's plots panel (velocities, accelerations, workspace, clearance).

Exit codes: 0 every file written; 2 no browser (the recordings are still written); 3 a bundled
scene did not plan.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from planner_core.errors import EXIT_FAILED, EXIT_INVALID, EXIT_OK

from . import browser, files, recording

SHOT_SCENE = "aerial_transport.json"
PAPER_SCENES = ("aerial_retrieval.json", "aerial_transport.json", "collision_avoidance.json")
SHOT_TIME_S = 20.0


@dataclass
class DemoResult:
    code: int
    written: list[Path] = field(default_factory=list)
    messages: list[str] = field(default_factory=list)


def make_recordings(out: Path, step=lambda what: None) -> DemoResult:
    from planner_core.pipeline import plan

    res = DemoResult(EXIT_OK)
    for path in [files.BUNDLED_DIR / n for n in PAPER_SCENES]:
        scene = files.read_scene(path)
        p = plan(scene)
        if not p.ok:
            res.code = EXIT_FAILED
            res.messages.append(
                f"{path.name}: the plan failed ({p.failure.stage if p.failure else p.status}); "
                "recorded anyway"
            )
        target = out / f"{path.stem}.html"
        size = recording.write_recording(p, target)
        res.written.append(target)
        res.messages.append(f"wrote {target} ({size / 1e6:.1f} MB, {p.duration:.1f} s of flight)")
        step(target.name)
    return res


def plots_screenshot(
    b, scene, out: Path, width: int = 1280, height: int = 1500, scene_path: Path | None = None
) -> None:
    """The plots panel of the studio on ``scene`` at ``SHOT_TIME_S`` (other folders closed)."""
    from .app import StudioServer

    # the 3D view is not in the picture: no translucent polyhedra to render, the planner in-process
    st = StudioServer(
        scene,
        scene_path,
        gizmos=False,
        autosave=False,
        planner_process=False,
        toggles={
            "corridor": False,
            "manipulation": False,
            "approach_tubes": False,
            "collision_model": False,
        },
    )
    st.start("127.0.0.1", 0)
    try:
        st.wait_drawn(timeout=120)
        st.set_time(SHOT_TIME_S)
        page, client = browser.open_studio(b, st, width, height)
        try:
            for name in ("Status", "Timeline", "Edit", "Plots"):  # fold the others, open the plots
                page.get_by_text(name, exact=True).first.click()
            page.locator(".uplot").first.wait_for(timeout=20000)
            page.wait_for_timeout(600)
            canvas = page.locator("canvas").first.bounding_box()
            x0 = int(canvas["width"])
            page.screenshot(
                path=str(out), clip={"x": x0, "y": 0, "width": width - x0, "height": height}
            )
        finally:
            page.close()
    finally:
        st.stop()


DEMO_STEPS = len(PAPER_SCENES) + 2
"""The files ``make_demos`` writes, for a progress bar: the recordings and the two pictures."""


def make_demos(out: str | Path = "static", browser_obj=None, step=lambda what: None) -> DemoResult:
    """Write every demo file into ``out``; see the module docstring. ``step(name)`` after each
    file."""
    from .screenshot import take_screenshot

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    res = make_recordings(out, step)
    try:
        browser.check_browser()
    except browser.BrowserMissing as e:
        res.code = max(res.code, EXIT_INVALID)
        res.messages.append(f"no screenshots: {e}")
        return res
    scene_path = files.BUNDLED_DIR / SHOT_SCENE
    scene = files.read_scene(scene_path)

    def shots(b) -> None:
        shot = take_screenshot(
            scene,
            out / "studio.png",
            time_s=SHOT_TIME_S,
            size=(1280, 800),
            scene_path=scene_path,
            browser_obj=b,
        )
        if shot.code != 0:
            res.code = max(res.code, shot.code)
        res.messages.append(f"{shot.message} ({shot.status})")
        res.written.append(out / "studio.png")
        step("studio.png")
        plots_screenshot(b, scene, out / "plots.png", scene_path=scene_path)
        res.written.append(out / "plots.png")
        step("plots.png")
        res.messages.append(f"wrote {out / 'plots.png'}")

    browser.with_browser(shots, browser_obj)
    return res


def cmd_demos(args) -> int:
    from planner_core.cli import show_progress
    from planner_core.progress import Progress

    t0 = time.perf_counter()
    with Progress(
        DEMO_STEPS, "demos", enabled=show_progress(args)
    ) as bar:  # on a terminal's stderr
        res = make_demos(args.out, step=bar.step)
    for m in res.messages:
        print(f"aerial-pnp demos: {m}", file=sys.stdout if res.code == EXIT_OK else sys.stderr)
    print(
        f"aerial-pnp demos: {len(res.written)} files in {time.perf_counter() - t0:.1f} s",
        flush=True,
    )
    return res.code


def register(sub) -> None:
    d = sub.add_parser(
        "demos", help="write the reviewers' recordings and README images (headless Chromium)"
    )
    d.add_argument("--out", default="static", help="folder to write into (default: static)")
    d.set_defaults(func=cmd_demos)
