"""Benchmark of the page's speed (issue 15, item 8), in a real headless Chromium page:

- **first load**: from ``page.goto`` to the first frame the page rendered after applying every
  scene message the server had sent (the scene and its plan drawn); target 3 s;
- **open a scene**: from the open call (the Files panel's *Open* runs it) to the page's first
  frame after the new scene's plan was flushed to it; target 1 s;
- **parameter edit**: from the planner's answer (``DrawnPlan.planned``) to the page's first frame
  after that plan; target 300 ms. The edit's planning time is printed beside it.

Each figure ends when the page shows the plan's number in *Plans drawn* and two animation frames
have passed after that (``DRAWN_JS``): the figure includes the websocket, the page applying the
update and the WebGL frame drawing it (software rendering here: SwiftShader). Not
``browser.barrier``: its ``get_render`` capture alone costs 0.8-2.4 s here, with nothing to draw.

``run_page_benchmark()`` returns ``PageFigures`` and prints them; ``python -m studio.bench
--page`` runs it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

from planner_core.bundled import bundled_scenes_dir

TARGET_FIRST_LOAD_S = 3.0
TARGET_OPEN_S = 1.0
TARGET_PARAM_REDRAW_MS = 300.0
OPENED = ("collision_avoidance", "aerial_retrieval", "aerial_transport")
PARAM = "r_S"  # the flying sphere's radius [m]: every stage replans
PARAM_VALUES = (0.42, 0.4)  # alternated: each edit is a change
DRAWN_JS = """(n) => new Promise((done) => {
  const counter = () => {
    const label = [...document.querySelectorAll('label')]
      .find((l) => l.textContent.trim() === 'Plans drawn');
    const input = label && label.closest('.mantine-Flex-root').querySelector('input');
    return input ? Number(input.value) : -1;
  };
  const poll = () => counter() >= n
    ? requestAnimationFrame(() => requestAnimationFrame(() => done(true)))
    : requestAnimationFrame(poll);
  poll();
})"""
"""Resolves once the sidebar's *Plans drawn* shows ``n`` or more and two frames followed: the
scene update sent before that number was drawn (viser applies scene messages in its render
loop, in the order sent)."""


def wait_page_drawn(page, studio) -> None:
    """Until ``page`` drew every plan ``studio`` has drawn (``DRAWN_JS``)."""
    page.evaluate(DRAWN_JS, studio.plan_counter)


@dataclass(frozen=True)
class PageFigures:
    first_load_s: list[float]
    open_s: dict[str, list[float]]  # scene name -> seconds per open
    param_redraw_ms: list[float]  # planner's answer -> page frame
    param_plan_ms: list[float]  # the planning time of the same edits
    viewport: tuple[int, int]

    def medians(self) -> dict[str, float]:
        m = {"first_load_s": float(np.median(self.first_load_s))}
        m |= {f"open_{k}_s": float(np.median(v)) for k, v in self.open_s.items()}
        m["param_redraw_ms"] = float(np.median(self.param_redraw_ms))
        m["param_plan_ms"] = float(np.median(self.param_plan_ms))
        return m

    @property
    def meets_targets(self) -> bool:
        m = self.medians()
        opens = [v for k, v in m.items() if k.startswith("open_")]
        return (
            m["first_load_s"] <= TARGET_FIRST_LOAD_S
            and all(v <= TARGET_OPEN_S for v in opens)
            and m["param_redraw_ms"] <= TARGET_PARAM_REDRAW_MS
        )


def _first_load(browser, studio, viewport: tuple[int, int]) -> tuple[float, Any]:
    """Seconds from ``goto`` to the page's first frame with the whole scene, and the page."""
    from .browser import page_url, wait_for_new_client

    known = set(studio.server.get_clients())
    page = browser.new_page(viewport={"width": viewport[0], "height": viewport[1]})
    t0 = time.perf_counter()
    page.goto(page_url(studio.url), timeout=120_000)
    wait_for_new_client(studio.server, known, 120.0)
    wait_page_drawn(page, studio)
    return time.perf_counter() - t0, page


def _open_once(studio, page, path: Path) -> float:
    """Seconds from opening ``path`` to the page's frame with its plan."""
    t0 = time.perf_counter()
    if not studio.open_file(path):
        raise RuntimeError(f"{path}: refused: {studio.refusal}")
    if not studio.wait_drawn(timeout=120):
        raise RuntimeError(f"{path}: its plan was not drawn")
    wait_page_drawn(page, studio)
    return time.perf_counter() - t0


def _param_once(studio, page, value: float) -> tuple[float, float]:
    """``(planner's answer -> page frame [ms], planning time [ms])`` of one parameter edit."""
    from . import parameters

    if not studio.edit(lambda s: parameters.set_param(s, PARAM, value), "param"):
        raise RuntimeError(f"{PARAM}={value}: refused: {studio.refusal}")
    if not studio.wait_drawn(timeout=120):
        raise RuntimeError(f"{PARAM}={value}: the plan was not drawn")
    wait_page_drawn(page, studio)
    d = studio.drawn[-1]
    return (time.perf_counter() - d.planned) * 1e3, d.planned_ms


def run_page_benchmark(
    loads: int = 3,
    opens: int = 3,
    edits: int = 8,
    viewport: tuple[int, int] = (1280, 800),
    out: Callable[[str], None] = print,
) -> PageFigures:
    """``loads`` fresh pages, ``opens`` opens of each of ``OPENED`` and ``edits`` parameter edits,
    on one studio serving ``collision_avoidance``; prints ``format_page``."""
    from playwright.sync_api import sync_playwright

    from planner_core.scene import load_scene

    from .app import StudioServer
    from .browser import launch

    scenes = bundled_scenes_dir()
    first = scenes / f"{OPENED[0]}.json"
    studio = StudioServer(load_scene(first), first, autosave=False)
    studio.start("127.0.0.1", 0)
    try:
        if not studio.wait_drawn(timeout=120):
            raise RuntimeError("the first plan was not drawn")
        with sync_playwright() as pw:
            b = launch(pw)
            try:
                figs = _measure(b, studio, scenes, loads, opens, edits, viewport)
            finally:
                b.close()
    finally:
        studio.stop()
    out(format_page(figs))
    return figs


def _measure(b, studio, scenes: Path, loads, opens, edits, viewport) -> PageFigures:
    first: list[float] = []
    for k in range(loads):
        s, page = _first_load(b, studio, viewport)
        first.append(s)
        if k < loads - 1:
            page.close()
    opened: dict[str, list[float]] = {n: [] for n in OPENED}
    for _ in range(opens):
        for n in OPENED[1:] + OPENED[:1]:  # each open changes the scene
            opened[n].append(_open_once(studio, page, scenes / f"{n}.json"))
    redraw, planned = [], []
    for k in range(edits):
        r, p = _param_once(studio, page, PARAM_VALUES[k % 2])
        redraw.append(r)
        planned.append(p)
    page.close()
    return PageFigures(first, opened, redraw, planned, viewport)


def format_page(f: PageFigures) -> str:
    m = f.medians()
    lines = [
        f"studio page speed, headless Chromium {f.viewport[0]}x{f.viewport[1]} (medians; "
        f"targets: first load <= {TARGET_FIRST_LOAD_S:.0f} s, open <= {TARGET_OPEN_S:.0f} s, "
        f"parameter redraw <= {TARGET_PARAM_REDRAW_MS:.0f} ms)",
        f"  first page load, goto -> scene drawn   {m['first_load_s']:6.2f} s  "
        f"(runs: {', '.join(f'{x:.2f}' for x in f.first_load_s)})",
    ]
    for k, v in f.open_s.items():
        lines.append(
            f"  open {k:22} -> plan drawn   {m[f'open_{k}_s']:6.2f} s  "
            f"(runs: {', '.join(f'{x:.2f}' for x in v)})"
        )
    lines.append(
        f"  parameter edit, plan -> page frame     {m['param_redraw_ms']:6.0f} ms "
        f"(its planning: {m['param_plan_ms']:.0f} ms)"
    )
    lines.append("  verdict: " + ("meets targets" if f.meets_targets else "MISSES targets"))
    return "\n".join(lines)
