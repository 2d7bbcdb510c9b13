"""Benchmark of the studio's edit loop: how long from a drag event to the new plan's scene update
flushed to the clients, and how many replans per second reach the page during a continuous drag.

Targets (issue 12): p95 latency at most 100 ms on the paper scenes; at least 20 replans per second
during a drag; the final plan after the release within 100 ms. The events go through
``StudioServer.apply_edit``, the code path of a gizmo drag (``phase`` "update" while moving, "end"
at release); a headless Chromium page is connected when one is available, so the flush really goes
to a client.

``run_benchmark()`` returns the figures and prints a table; ``main(argv)`` is a command line
(``python -m studio.bench [SCENE ...]``) the ``aerial-pnp`` CLI can wire to a subcommand.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from planner_core.bundled import bundled_scenes_dir

PAPER_SCENES = ("collision_avoidance", "aerial_retrieval", "aerial_transport")
SCENES_DIR = bundled_scenes_dir()
TARGET_P95_MS = 100.0
TARGET_RATE_HZ = 20.0
TARGET_END_MS = 100.0  # from the release to the final plan flushed
DRAG_EVENT_HZ = 20.0  # viser's client throttles gizmo updates to one per 50 ms


@dataclass
class SceneFigures:
    scene: str
    target: str
    plans_ok: bool
    single_p50_ms: float
    single_p95_ms: float
    drag_p50_ms: float
    drag_p95_ms: float
    drag_rate_hz: float
    drag_end_ms: float
    plan_p50_ms: float
    draw_p50_ms: float
    with_browser: bool

    @property
    def meets_targets(self) -> bool:
        return (
            self.single_p95_ms <= TARGET_P95_MS
            and self.drag_p95_ms <= TARGET_P95_MS
            and self.drag_rate_hz >= TARGET_RATE_HZ
            and self.drag_end_ms <= TARGET_END_MS
        )


def _pct(xs, q) -> float:
    return float(np.percentile(np.asarray(xs, float), q)) if len(xs) else float("nan")


def _drag_target(scene) -> str:
    for o in scene.obstacles:
        if o.kind == "obstacle":
            return o.name
    return scene.obstacles[0].name if scene.obstacles else ("task-0" if scene.tasks else "end")


@dataclass(frozen=True)
class _Drag:
    """What the benchmark drags: the edit target ``name``, its position ``p0`` [m] and yaw [deg]
    (None when it has none)."""

    name: str
    p0: np.ndarray
    yaw: float | None


def _warm_up(studio, scene) -> _Drag:
    """The drag target of ``scene`` (``_drag_target``), after one edit putting it where it is
    (warms up the edit path)."""
    from . import editing

    name = _drag_target(scene)
    p0 = editing.position_of(scene, name)
    yaw = editing.yaw_deg_of(scene, name) if editing.resolve(scene, name).has_yaw else None
    studio.apply_edit(name, p0, yaw, phase="end")
    studio.wait_drawn(timeout=60)
    return _Drag(name, p0, yaw)


def _single_edits(studio, drag: _Drag, edits: int, amplitude: float) -> list[float]:
    """Latencies [ms] of ``edits`` single edits (a drag of one step: start, update ... end) of
    ``amplitude / 2`` [m] either side, the planner idle before each."""
    single = []
    for k in range(edits):
        dx = amplitude * (1 if k % 2 else -1) * 0.5
        studio.apply_edit(drag.name, drag.p0 + [dx, 0.0, 0.0], drag.yaw, phase="end")
        studio.wait_drawn(timeout=60)
        single.append((studio.drawn[-1].flushed - studio.drawn[-1].submitted) * 1e3)
    return single


def _continuous_drag(
    studio, drag: _Drag, drag_seconds: float, amplitude: float
) -> tuple[float, float]:
    """A drag of ``drag_seconds`` [s] at ``DRAG_EVENT_HZ``, moving the target along x by
    ``amplitude sin(pi t)`` [m], then its release; the start and end [s, perf_counter]."""
    t_start = time.perf_counter()
    period = 1.0 / DRAG_EVENT_HZ
    k = 0
    studio.apply_edit(drag.name, drag.p0, drag.yaw, phase="start")
    while True:
        now = time.perf_counter()
        if now - t_start >= drag_seconds:
            break
        s = math.sin(2.0 * math.pi * (now - t_start) / 2.0)
        studio.apply_edit(
            drag.name, drag.p0 + [amplitude * s, 0.0, 0.0], drag.yaw, phase="update", submitted=now
        )
        k += 1
        time.sleep(max(0.0, t_start + k * period - time.perf_counter()))
    t_end = time.perf_counter()
    studio.apply_edit(drag.name, drag.p0, drag.yaw, phase="end", submitted=t_end)
    studio.wait_drawn(timeout=60)
    return t_start, t_end


def _figures(
    path: Path,
    studio,
    name: str,
    single: list[float],
    n_before: int,
    edits: int,
    drag: tuple[float, float],
    with_browser: bool,
) -> SceneFigures:
    """The figures from the single edits' latencies ``single`` [ms] and the plans drawn from
    ``studio.drawn[n_before]`` on during the ``drag`` (start, end [s])."""
    t_start, t_end = drag
    during = [d for d in studio.drawn[n_before:] if d.flushed <= t_end]
    drag_lat = [(d.flushed - d.submitted) * 1e3 for d in during]
    last = studio.drawn[-1]
    drawn_all = studio.drawn[n_before - edits :]
    return SceneFigures(
        scene=path.stem,
        target=name,
        plans_ok=all(d.ok for d in drawn_all),
        single_p50_ms=_pct(single, 50),
        single_p95_ms=_pct(single, 95),
        drag_p50_ms=_pct(drag_lat, 50),
        drag_p95_ms=_pct(drag_lat, 95),
        drag_rate_hz=len(during) / (t_end - t_start),
        drag_end_ms=(last.flushed - last.submitted) * 1e3,
        plan_p50_ms=_pct([d.planned_ms for d in drawn_all], 50),
        draw_p50_ms=_pct([(d.flushed - d.planned) * 1e3 for d in drawn_all], 50),
        with_browser=with_browser,
    )


def bench_scene(
    path: Path,
    *,
    edits: int = 20,
    drag_seconds: float = 4.0,
    amplitude: float = 0.03,
    browser_page=None,
    planners: int = 1,
) -> SceneFigures:
    """Figures of one scene: ``edits`` single edits with the planner idle, then a continuous drag
    of ``drag_seconds`` at ``DRAG_EVENT_HZ`` moving the target by up to ``amplitude`` [m], with
    ``planners`` planning processes."""
    from planner_core.scene import load_scene

    from .app import StudioServer
    from .browser import open_studio

    scene = load_scene(path)
    studio = StudioServer(scene, path, planners=planners)
    studio.start("127.0.0.1", 0)
    page = None
    try:
        if not studio.wait_drawn(timeout=120):
            raise RuntimeError(f"{path}: the first plan was not drawn")
        if browser_page is not None:
            page, _client = open_studio(browser_page, studio, 1024, 700)
        drag = _warm_up(studio, scene)
        single = _single_edits(studio, drag, edits, amplitude)
        n_before = len(studio.drawn)
        window = _continuous_drag(studio, drag, drag_seconds, amplitude)
        return _figures(path, studio, drag.name, single, n_before, edits, window, page is not None)
    finally:
        if page is not None:
            page.close()
        studio.stop()


def run_benchmark(
    scenes: list[str | Path] | None = None,
    *,
    edits: int = 20,
    drag_seconds: float = 4.0,
    browser: bool = True,
    out: Callable[[str], None] = print,
    planners: int = 1,
) -> list[SceneFigures]:
    """Benchmark ``scenes`` (default: the three paper scenes) and print a table with ``out``."""
    paths = (
        [Path(s) for s in scenes] if scenes else [SCENES_DIR / f"{n}.json" for n in PAPER_SCENES]
    )
    figures: list[SceneFigures] = []
    ctx = None
    b = None
    if browser:
        from .browser import BrowserMissing, check_browser, launch

        try:
            check_browser()
            from playwright.sync_api import sync_playwright

            ctx = sync_playwright().start()
            b = launch(ctx)
        except BrowserMissing as e:
            out(f"(no browser connected: {e})")
    try:
        for p in paths:
            figures.append(
                bench_scene(
                    p, edits=edits, drag_seconds=drag_seconds, browser_page=b, planners=planners
                )
            )
    finally:
        if b is not None:
            b.close()
        if ctx is not None:
            ctx.stop()
    out(format_table(figures))
    return figures


def format_table(figures: list[SceneFigures]) -> str:
    head = (
        f"{'scene':22} {'dragged':10} {'edit p50':>9} {'edit p95':>9} {'drag p50':>9} "
        f"{'drag p95':>9} "
        f"{'replans/s':>9} {'end':>7} {'plan p50':>9} {'draw p50':>9}  verdict"
    )
    lines = [
        "studio edit loop: drag event -> new plan flushed to the clients [ms]; "
        f"targets: p95 <= {TARGET_P95_MS:.0f} ms, >= {TARGET_RATE_HZ:.0f} replans/s, "
        f"release -> final plan <= {TARGET_END_MS:.0f} ms",
        head,
    ]
    for f in figures:
        verdict = "meets targets" if f.meets_targets else "MISSES targets"
        if not f.plans_ok:
            verdict += " (some plans failed)"
        lines.append(
            f"{f.scene:22} {f.target:10} {f.single_p50_ms:9.1f} {f.single_p95_ms:9.1f} "
            f"{f.drag_p50_ms:9.1f} {f.drag_p95_ms:9.1f} {f.drag_rate_hz:9.1f} {f.drag_end_ms:7.1f} "
            f"{f.plan_p50_ms:9.1f} "
            f"{f.draw_p50_ms:9.1f}  {verdict}"
        )
    if figures and not figures[0].with_browser:
        lines.append("(no browser was connected: the flush went to no client)")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="studio-bench", description=__doc__.split("\n\n")[0])
    ap.add_argument("scenes", nargs="*", help="scene files (default: the paper scenes)")
    ap.add_argument("--edits", type=int, default=20, help="single edits per scene (default 20)")
    ap.add_argument(
        "--drag-seconds", type=float, default=4.0, help="length of the continuous drag [s]"
    )
    ap.add_argument(
        "--no-browser", action="store_true", help="do not connect a headless Chromium page"
    )
    ap.add_argument("--json", action="store_true", help="print the figures as JSON as well")
    ap.add_argument(
        "--planners", type=int, default=1, help="planning processes of the studio (default 1)"
    )
    ap.add_argument(
        "--page",
        action="store_true",
        help="measure the page's speed instead (first load, opening a scene, a parameter edit's "
        "redraw; studio.bench_page)",
    )
    a = ap.parse_args(argv)
    if a.page:
        return _page(a.json)
    figs = run_benchmark(
        a.scenes,
        edits=a.edits,
        drag_seconds=a.drag_seconds,
        browser=not a.no_browser,
        planners=a.planners,
    )
    if a.json:
        import json

        print(json.dumps([asdict(f) | {"meets_targets": f.meets_targets} for f in figs], indent=2))
    return 0 if all(f.meets_targets for f in figs) else 1


def _page(as_json: bool) -> int:
    from .bench_page import run_page_benchmark

    figs = run_page_benchmark()
    if as_json:
        import json

        print(json.dumps(asdict(figs) | {"medians": figs.medians()}, indent=2))
    return 0 if figs.meets_targets else 1


if __name__ == "__main__":
    sys.exit(main())
