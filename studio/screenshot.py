"""``aerial-pnp screenshot``: serve a scene on a free loopback port, apply edits through the same
code path as a gizmo drag (``StudioServer.apply_edit``), wait for the replan, and capture the page
in headless Chromium.

Exit codes: 0 the plan is ok and the picture written; 2 bad input (scene, edit name, numbers,
size; or no browser); 3 the plan failed (the picture is still written and shows the failure).
"""

from __future__ import annotations

import re
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

from planner_core.errors import EXIT_FAILED, EXIT_INVALID, EXIT_OK, SceneError
from planner_core.scene import Scene

from . import browser, editing


@dataclass
class ShotResult:
    code: int
    message: str
    path: Path | None = None
    status: str = ""
    timings_s: dict[str, float] = field(default_factory=dict)


def parse_size(text: str) -> tuple[int, int]:
    m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", text or "")
    if not m:
        raise editing.EditError(f"--size {text!r} must look like WIDTHxHEIGHT, e.g. 1280x800")
    w, h = int(m.group(1)), int(m.group(2))
    if not (200 <= w <= 8000 and 200 <= h <= 8000):
        raise editing.EditError(
            f"--size {text!r}: width and height must be between 200 and 8000 pixels"
        )
    return w, h


def check_edits(scene: Scene, edits: list[tuple[str, tuple[float, float, float]]]) -> Scene:
    """Apply ``edits`` to ``scene`` without a server, to refuse bad input before starting one."""
    for name, xyz in edits:
        scene = editing.move(scene, name, xyz)
    return scene


@dataclass
class _Shot:
    """One picture to take: the file ``out``, its ``size`` (width, height) [px], the timeline's
    time ``time_s`` [s] (None: where the studio puts it), the wait ``timeout`` [s] of each step,
    and the ``marks`` of the steps done [s since ``clock``, a ``perf_counter``]."""

    out: Path
    size: tuple[int, int]
    time_s: float | None
    timeout: float
    clock: float
    marks: dict[str, float] = field(default_factory=dict)

    def mark(self, step: str) -> None:
        self.marks[step] = time.perf_counter() - self.clock


def _read_input(
    scene: Scene, edits: Sequence[str], time_s: float | None, size: str | tuple[int, int]
) -> tuple[tuple[int, int], list[tuple[str, tuple[float, float, float]]]]:
    """The picture's ``(width, height)`` [px] and the parsed ``edits``, checked against
    ``scene``; ``EditError`` or ``SceneError`` for bad input (before any server starts)."""
    w, h = parse_size(size) if isinstance(size, str) else (int(size[0]), int(size[1]))
    parsed = [editing.parse_edit_arg(e) for e in edits]
    check_edits(scene, parsed)
    if time_s is not None and not (
        time_s == time_s and abs(time_s) != float("inf") and time_s >= 0
    ):
        raise editing.EditError(f"--time {time_s} must be a finite, non-negative number of seconds")
    return (w, h), parsed


def _capture(studio, b, shot: _Shot) -> None:
    """The page of ``studio`` in browser ``b``, written to ``shot.out`` once it shows the latest
    plan (its status and plan counter) and every scene update has arrived."""
    page, client = browser.open_studio(b, studio, *shot.size)
    try:
        shot.mark("page_loaded")
        studio.wait_drawn(timeout=shot.timeout)
        browser.wait_panel_value(page, "Status", studio.status_text, shot.timeout)
        browser.wait_panel_value(page, "Plans drawn", str(studio.plan_counter), shot.timeout)
        browser.barrier(client)
        page.screenshot(path=str(shot.out))
    finally:
        page.close()


def _replan_and_capture(
    studio, parsed: list[tuple[str, tuple[float, float, float]]], shot: _Shot, browser_obj
) -> ShotResult:
    """On a started ``studio``: wait for the first plan, apply the ``parsed`` edits as a gizmo
    drag would, wait for the replan, set the timeline's time and take the picture."""
    if not studio.wait_drawn(timeout=shot.timeout):
        return ShotResult(EXIT_FAILED, "the first plan did not arrive in time")
    shot.mark("first_plan")
    for name, xyz in parsed:
        if not studio.apply_edit(name, xyz, phase="end"):
            return ShotResult(EXIT_INVALID, f"edit {name}={xyz} refused: {studio.refusal}")
    if not studio.wait_drawn(timeout=shot.timeout):
        return ShotResult(EXIT_FAILED, "the replan did not arrive in time")
    shot.mark("replanned")
    if shot.time_s is not None:
        studio.set_time(shot.time_s)
    browser.with_browser(lambda b: _capture(studio, b, shot), browser_obj)
    shot.mark("captured")
    p = studio.plan
    ok = p is not None and p.ok and studio.planner_error is None
    return ShotResult(
        EXIT_OK if ok else EXIT_FAILED,
        f"wrote {shot.out}",
        shot.out,
        studio.status_text,
        shot.marks,
    )


def take_screenshot(
    scene: Scene,
    out: str | Path,
    edits: Sequence[str] = (),
    time_s: float | None = None,
    size: str | tuple[int, int] = (1280, 800),
    scene_path: str | Path | None = None,
    gizmos: bool = False,
    timeout: float = 120.0,
    browser_obj=None,
) -> ShotResult:
    """Everything ``aerial-pnp screenshot`` does, as a function (no ``sys.exit``). ``browser_obj``:
    an already launched Playwright browser to use (default: launch the system Chromium)."""
    from .app import StudioServer

    clock = time.perf_counter()
    try:
        wh, parsed = _read_input(scene, edits, time_s, size)
    except (editing.EditError, SceneError) as e:
        return ShotResult(EXIT_INVALID, str(e))
    try:
        browser.check_browser()
    except browser.BrowserMissing as e:
        return ShotResult(EXIT_INVALID, str(e))
    shot = _Shot(Path(out), wh, time_s, timeout, clock)
    shot.out.parent.mkdir(parents=True, exist_ok=True)
    studio = StudioServer(scene, scene_path, gizmos=gizmos, autosave=False)
    studio.start("127.0.0.1", 0)
    try:
        return _replan_and_capture(studio, parsed, shot, browser_obj)
    finally:
        studio.stop()


def cmd_screenshot(args) -> int:
    from planner_core.bundled import resolve_scene
    from planner_core.scene import load_scene

    path = resolve_scene(args.scene)  # a file, or a bundled scene's name as every command takes
    try:
        scene = load_scene(path)
    except SceneError as e:
        print(f"aerial-pnp screenshot: {e}", file=sys.stderr)
        return EXIT_INVALID
    res = take_screenshot(
        scene,
        args.out,
        args.edit or [],
        args.time,
        args.size,
        scene_path=path,
        gizmos=args.gizmos,
    )
    stream = sys.stdout if res.code == EXIT_OK else sys.stderr
    if res.path is not None:
        print(f"aerial-pnp screenshot: {res.message} ({res.status})", file=stream)
    else:
        print(f"aerial-pnp screenshot: {res.message}", file=sys.stderr)
    return res.code
