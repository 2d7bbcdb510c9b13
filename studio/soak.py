"""The studio under load: headless browser pages making random edits through the page, as people
would, against one studio with its planning process (``python -m studio.soak --clients 4 --edits
1000``; CI runs a short one, ``tests/test_studio_soak.py``).

Each edit is made in one randomly chosen page: gizmo drags with the mouse (moves), typed sizes
and yaws, invalid values (a box larger than the room, a parameter out of range, a bad upload),
Undo and Redo, parameters, file opens, adding, duplicating and removing obstacles; now and then
a page is closed and another one opens. Each edit waits until the studio has handled its event
(``StudioServer.handled``), not for its plan, so plans lag behind the edits as under real load;
an event never handled within ``EVENT_DEADLINE_S`` is *lost*. An invalid edit must leave the
scene as it was. At the end every page must show the studio's final plan (its status line and
plan count) and the scene's title.

Reported: edits by kind, clients, lost events, invalid edits accepted, server exceptions (every
traceback printed and every error logged while it ran), peak memory of the studio's process
(the server and this driver's Playwright side; the browsers are processes of their own) and of
the planning child, and whether every page converged.
"""

from __future__ import annotations

import argparse
import json
import logging
import random
import signal
import sys
import tempfile
import threading
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

from .soak_edits import BAD_UPLOAD, EVENT_DEADLINE_S, KINDS, Edits
from .soak_figures import ErrorsSeen, SoakFigures, memory_mb

CONVERGE_DEADLINE_S = 180.0
"""Longest wait for the last plan to reach every page [s]."""
PAGE_SIZE = (640, 420)
"""Pages wide enough for the sidebar to dock at the right (narrower ones get viser's bottom
sheet, whose folded part hides the fields), with a small canvas for software WebGL [px]."""
RECONNECT_EVERY = 150
"""About one page in this many edits is closed and another one opened."""


class Soak(Edits):
    """The pages and the random edits they make on ``studio`` (a started ``StudioServer``); the
    edits themselves are ``soak_edits.Edits``."""

    def __init__(self, studio, browser, clients: int, rng: random.Random, size=PAGE_SIZE):
        self.st, self.browser, self.rng, self.size = studio, browser, rng, size
        # the kinds of edit from a generator of their own: ``rng`` also draws inside the edits, as
        # many times as the pages' state asks, so a seed gives the same kinds in every run
        self.kinds = random.Random(rng.random())
        self.pages: list[tuple[Any, Any]] = [self._new_page() for _ in range(clients)]
        self.fig = SoakFigures(clients, 0)
        self._doing = ""
        self._bad = Path(studio.scenes_dir) / ".soak-upload.json"  # hidden: not in the Open list
        self._bad.write_text(json.dumps(BAD_UPLOAD))

    def _new_page(self):
        from .browser import open_studio

        page, client = open_studio(self.browser, self.st, *self.size, timeout=CONVERGE_DEADLINE_S)
        page.set_default_timeout(EVENT_DEADLINE_S * 1000)
        for folder in ("Scene files", "Parameters"):  # folded by default; each page folds its own
            page.get_by_text(folder, exact=True).first.dispatch_event("click")
        return page, client

    def reconnect(self) -> None:
        k = self.rng.randrange(len(self.pages))
        self.pages[k][0].close()
        self.pages[k] = self._new_page()
        self.fig.reconnects += 1

    # ------------------------------------------------------------------ one edit
    def edit(self) -> None:
        """One random edit in one random page (a move that grabbed nothing is not counted)."""
        kind = self.kinds.choices(list(KINDS), weights=list(KINDS.values()))[0]
        n = len(self.st.scene.obstacles)
        if (kind in ("resize", "yaw", "duplicate", "remove") and n == 0) or (
            kind == "remove" and n < 2
        ):
            kind = "add"
        if kind in ("add", "duplicate") and n >= 8:
            kind = "remove"
        page, client = self.rng.choice(self.pages)
        before, refusals = self.st.scene, self.st.session.refusals
        self._doing = kind
        try:
            handled = getattr(self, f"_{kind}")(page, client)
        except Exception as e:  # noqa: BLE001 - Playwright: the page never let us; counted, go on
            handled = e
        if handled is None:  # nothing was done (a drag with nothing to grab, or that missed)
            return
        self.fig.edits += 1
        self.fig.by_kind[kind] = self.fig.by_kind.get(kind, 0) + 1
        if isinstance(handled, Exception):
            self.fig.driver_errors += 1
            self._note(
                f"edit {self.fig.edits} ({self._doing}) in a page failed: "
                f"{type(handled).__name__}: {handled}"
            )
            return
        if not handled:
            self.fig.lost += 1
            self._note(f"edit {self.fig.edits} ({self._doing}): the studio never handled its event")
            return
        refused = self.st.session.refusals != refusals
        self.fig.refused += refused
        if kind == "invalid" and (self.st.scene is not before or not refused):
            self.fig.invalid_accepted += 1
            self._note(
                f"edit {self.fig.edits} ({self._doing}) was not refused: "
                f"refusal {self.st.refusal!r}, "
                f"scene {'changed' if self.st.scene is not before else 'kept'}"
            )

    def _note(self, words: str) -> None:
        logging.getLogger(__name__).warning("%s", words[:600])
        if len(self.fig.notes) < 10:
            self.fig.notes.append(words[:2000])

    # ------------------------------------------------------------------ the end
    def converge(self) -> bool:
        """Wait until the last plan is drawn and every page shows it; True when they all do."""
        from .browser import barrier, wait_panel_value

        st = self.st
        if not (
            st.worker.wait_idle(CONVERGE_DEADLINE_S) and st.wait_drawn(timeout=CONVERGE_DEADLINE_S)
        ):
            self._note("the studio never finished planning and drawing the last edit")
            return False
        self.fig.final_status = st.status_text
        for k, (page, client) in enumerate(self.pages):
            try:
                barrier(client, timeout=CONVERGE_DEADLINE_S)
                wait_panel_value(page, "Plans drawn", str(st.plan_counter), CONVERGE_DEADLINE_S)
                wait_panel_value(page, "Status", st.status_text, CONVERGE_DEADLINE_S)
                if st.title() not in page.inner_text("body"):
                    raise AssertionError(f"the title {st.title()!r} is not on the page")
            except Exception as e:  # noqa: BLE001 - a page that never showed it: not converged
                self._note(f"page {k} did not converge: {type(e).__name__}: {e}")
                return False
        return True


def run_soak(
    clients: int = 4,
    edits: int = 1000,
    scene: str | None = None,
    seed: int = 0,
    size=PAGE_SIZE,
    progress=None,
    browser=None,
    stop: threading.Event | None = None,
) -> SoakFigures:
    """Serve ``scene`` (default the bundled ``aerial_transport``) with its planning process, open
    ``clients`` pages (in ``browser``, else a headless Chromium of its own) and make ``edits``
    random edits; the studio's user folder is a temporary one. ``stop`` set: no more edits, the
    pages converge and the figures are of the edits made."""
    from planner_core.bundled import resolve_scene
    from planner_core.scene import load_scene

    from .app import StudioServer
    from .browser import with_browser

    path = resolve_scene(scene or "aerial_transport")
    t0 = time.monotonic()
    with ErrorsSeen() as errors, tempfile.TemporaryDirectory(prefix="soak-user-") as user:
        st = StudioServer(load_scene(path), path, scenes_dir=user)
        st.start("127.0.0.1", 0)
        try:
            if not st.wait_drawn(timeout=CONVERGE_DEADLINE_S):
                raise RuntimeError(
                    f"the first plan of {path} was not drawn in {CONVERGE_DEADLINE_S:.0f} s"
                )
            fig = with_browser(
                lambda b: _drive(
                    Soak(st, b, clients, random.Random(seed), size),
                    edits,
                    progress,
                    stop or threading.Event(),
                ),
                browser,
            )
        finally:
            st.stop()
        fig.exceptions, fig.first_exception = errors.count, errors.first
    fig.seconds = time.monotonic() - t0
    return fig


def _drive(soak: Soak, edits: int, progress, stop: threading.Event) -> SoakFigures:
    """Make ``edits`` counted edits (at most three tries each), sampling the server's memory
    every 25 and reconnecting a page now and then, until ``stop`` is set; then converge and
    measure. The pages are closed at the end."""
    st, fig = soak.st, soak.fig
    try:
        tries = 0
        # a move that grabbed nothing is not counted: again
        while fig.edits < edits and tries < 3 * edits and not stop.is_set():
            tries, done = tries + 1, fig.edits
            soak.edit()
            if fig.edits == done:
                continue
            if done % 25 == 0:
                fig.server_rss_mb.append(round(memory_mb("self", "VmRSS"), 1))
            if soak.rng.randrange(RECONNECT_EVERY) == 0:
                soak.reconnect()
            if progress is not None:
                progress(fig.edits, edits)
        fig.converged = soak.converge()
        fig.server_rss_mb.append(round(memory_mb("self", "VmRSS"), 1))
        fig.plans_drawn = st.plan_counter
        fig.server_peak_mb = memory_mb("self", "VmHWM")
        pid = st.planning.child_pid
        fig.child_peak_mb = memory_mb(pid, "VmHWM") if pid is not None else float("nan")
    finally:
        for page, _ in soak.pages:
            page.close()
    return fig


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m studio.soak", description=__doc__.split("\n\n")[0])
    ap.add_argument("--clients", type=int, default=4, help="browser pages (default 4)")
    ap.add_argument("--edits", type=int, default=1000, help="random edits (default 1000)")
    ap.add_argument(
        "--scene", default=None, help="scene file or bundled name (default aerial_transport)"
    )
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", action="store_true", help="print the figures as JSON")
    args = ap.parse_args(argv)
    if args.clients < 1 or args.edits < 0:
        ap.error("--clients must be at least 1 and --edits at least 0")

    def progress(i: int, n: int) -> None:
        if i % 50 == 0 or i == n:
            print(f"soak: {i}/{n} edits", file=sys.stderr, flush=True)

    # Ctrl-C: no more edits; the pages converge and the figures are printed
    stop = threading.Event()
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    fig = run_soak(args.clients, args.edits, args.scene, args.seed, progress=progress, stop=stop)
    print(json.dumps(asdict(fig), indent=2) if args.json else fig.table())
    return 0 if fig.clean else 1


if __name__ == "__main__":
    sys.exit(main())
