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

import numpy as np

from .soak_figures import ErrorsSeen, SoakFigures, memory_mb

EVENT_DEADLINE_S = 60.0
"""Longest wait for the studio to handle one browser event [s] (a deadline: waits end at once)."""
CONVERGE_DEADLINE_S = 180.0
"""Longest wait for the last plan to reach every page [s]."""
KINDS = {
    "move": 20,
    "resize": 13,
    "yaw": 9,
    "invalid": 15,
    "undo": 9,
    "redo": 7,
    "param": 13,
    "open": 5,
    "add": 3,
    "duplicate": 3,
    "remove": 3,
}
"""Relative weights of the edits."""
DRAG_STEPS = 3
"""Mouse moves of a drag: each costs a software-WebGL frame (about a second on two busy cores)."""
PAGE_SIZE = (640, 420)
"""Pages wide enough for the sidebar to dock at the right (narrower ones get viser's bottom
sheet, whose folded part hides the fields), with a small canvas for software WebGL [px]."""
RECONNECT_EVERY = 150
"""About one page in this many edits is closed and another one opened."""


# ----------------------------------------------------------------------------- the edits
def _until(cond, timeout: float = EVENT_DEADLINE_S) -> bool:
    """Wait until ``cond()`` holds (looked at every 20 ms); False after ``timeout`` [s]."""
    deadline = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.02)
    return True


def _input(page, label: str, nth: int = 0):
    return page.locator(
        f"xpath=//label[normalize-space()='{label}']/ancestor::div[contains(@class,"
        f"'mantine-Flex-root')][1]//input"
    ).nth(nth)


def _pose(client) -> np.ndarray:
    """The client's camera as seven numbers: position [m] and orientation ``wxyz``."""
    return np.concatenate(
        [np.asarray(client.camera.position, float), np.asarray(client.camera.wxyz, float)]
    )


def _fmt(v: float, decimals: int) -> str:
    """A number as a person types it (never an exponent: the page's fields do not take one)."""
    return f"{v:.{decimals}f}".rstrip("0").rstrip(".") if decimals else f"{v:.0f}"


class Soak:
    """The pages and the random edits they make on ``studio`` (a started ``StudioServer``)."""

    def __init__(self, studio, browser, clients: int, rng: random.Random, size=PAGE_SIZE):
        self.st, self.browser, self.rng, self.size = studio, browser, rng, size
        self.pages: list[tuple[Any, Any]] = [self._new_page() for _ in range(clients)]
        self.fig = SoakFigures(clients, 0)
        self._doing = ""  # the step of the edit under way, for the notes
        self._bad = Path(studio.scenes_dir) / ".soak-upload.json"  # hidden: not in the Open list
        self._bad.write_text(
            json.dumps({"bounds": {"min": [0, 0, 0], "max": [1, 1, 1]}, "start": [5, 0, 0]})
        )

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
        kind = self.rng.choices(list(KINDS), weights=list(KINDS.values()))[0]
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

    def _gui(self, act) -> bool:
        """Do ``act()`` in a page and wait until the studio handled its event."""
        n = self.st.handled.total("gui")
        act()
        return self.st.handled.wait_total(n, "gui", timeout=EVENT_DEADLINE_S)

    def _click(self, page, name: str) -> bool:
        # dispatched to the button itself: new plans re-flow the sidebar, a click by position may
        # miss
        self._doing = f"clicking {name!r}"
        return self._gui(
            lambda: page.get_by_role("button", name=name, exact=True).first.dispatch_event("click")
        )

    def _type(self, page, client, label: str, draw, handle, nth: int = 0) -> bool:
        """Type a value ``draw()`` into the field ``label`` (its ``nth`` input). Drawn again while
        it equals what the page shows or what the studio's ``handle`` holds: viser sends no event
        for an unchanged field and calls nothing for a value it has already."""
        from .browser import barrier

        # The studio may write the field (a pick, an undo, an edit in another page) while the value
        # is typed: that update would overwrite it on the page and nothing would be sent. A person
        # sees it land first: wait until every recorded change is drawn, then for this page.
        if not self.st.wait_synced(EVENT_DEADLINE_S):
            self._doing = f"typing into {label!r}; the studio never drew the edits before it"
            return False
        barrier(client)
        box = _input(page, label, nth)
        shown = box.input_value()
        held = handle.value[nth] if isinstance(handle.value, tuple) else handle.value
        text = draw()
        for _ in range(20):
            if text != shown and float(text) != held:
                break
            text = draw()
        self._doing = (
            f"typing {text} into {label!r} (input {nth}; the page showed {shown}, "
            f"the studio held {held})"
        )
        if self._gui(lambda: box.fill(text)):
            return True
        self._doing += f"; the page shows {box.input_value()} now"
        return False

    def _choose(self, page, client, label: str, option: str, handle, counted: bool) -> bool:
        """Pick ``option`` in the dropdown ``label`` of the page; wait until the studio's ``handle``
        holds it and, when the dropdown has a callback (``counted``), until that ran."""
        from .browser import barrier

        self._doing = f"choosing {option!r} in {label!r}"
        # An obstacle just added (in another page) is in the scene before the render thread puts
        # it in the dropdown's options, and those reach this page later still: a person picks
        # what the list shows, so wait for the studio's options, then for this page to have them.
        if not _until(lambda: option in tuple(handle.options)):
            self._doing += f"; never among the studio's options {tuple(handle.options)}"
            return False
        # The studio's pick and fields of an edit not drawn yet would land on the open list
        # (the search text reset, the option gone): the page must first have all of it.
        if not self.st.wait_synced(EVENT_DEADLINE_S):
            self._doing += "; the studio never drew the edits before it"
            return False
        barrier(client)
        # Only now: the edits before may have picked it (a removed obstacle's pick falls to the
        # first), and picking what the page already shows deselects it, with no event.
        if handle.value == option:
            return True
        box = _input(page, label)
        box.fill(option)  # the dropdown is searchable: the option is the one left

        def click() -> None:
            page.get_by_role("option", name=option, exact=True).first.dispatch_event("click")

        if counted:
            return self._gui(click) and handle.value == option
        click()
        return _until(lambda: handle.value == option)

    def _obstacle(self, page, client) -> str | None:
        name = self.rng.choice([o.name for o in self.st.scene.obstacles])
        return (
            name
            if self._choose(page, client, "Obstacle", name, self.st.gui.edit.obstacle, True)
            else None
        )

    def _move(self, page, client) -> bool | None:
        from .browser import barrier, gizmo_drag_points, mouse_drag
        from .editing import edit_names

        names = edit_names(self.st.scene)
        self.rng.shuffle(names)
        for name in names:
            g = self.st.gizmos.handle(name)
            pts = g and gizmo_drag_points(
                page,
                client,
                g,
                self.rng.randrange(3),
                self.rng.choice((-1, 1)) * self.rng.uniform(0.15, 0.5),
            )
            if pts:
                break
        else:
            return None  # nothing to grab on this page's canvas
        ends, pose = self.st.handled.total("drag_end"), _pose(client)
        self._doing = f"dragging {name!r}"
        start, end = pts  # page pixels where the drag starts and ends
        mouse_drag(page, start, end, steps=DRAG_STEPS)
        # A press that missed the arrows turns the camera instead (a gizmo being dragged holds it
        # still).
        turned = lambda: float(np.abs(_pose(client) - pose).max()) > 1e-3  # noqa: E731
        if not _until(lambda: self.st.handled.total("drag_end") > ends or turned()):
            return False
        if self.st.handled.total("drag_end") == ends:
            self.fig.missed_drags += 1
            ic = self.st.server.initial_camera
            client.camera.position, client.camera.look_at = ic.position, ic.look_at
            barrier(client)
            return None
        return True

    def _resize(self, page, client) -> bool:
        if self._obstacle(page, client) is None:
            return False
        return self._type(
            page,
            client,
            "Size [m]",
            lambda: _fmt(self.rng.uniform(0.1, 1.5), 2),
            self.st.gui.edit.size,
            self.rng.randrange(3),
        )

    def _yaw(self, page, client) -> bool:
        if self._obstacle(page, client) is None:
            return False
        r = self.rng
        draw = lambda: _fmt(r.choice((r.uniform(-180, 180), r.uniform(-1e6, 1e6))), 1)  # noqa: E731
        return self._type(page, client, "Yaw [deg]", draw, self.st.gui.edit.yaw)

    def _invalid(self, page, client) -> bool:
        room = [hi - lo for lo, hi in zip(self.st.scene.bounds.min, self.st.scene.bounds.max)]
        k = self.rng.randrange(4 if self.st.scene.obstacles else 2)
        if k == 0:
            return self._type(
                page,
                client,
                "base_v_max [m/s]",
                lambda: _fmt(10 ** self.rng.uniform(3, 9), 0),
                self.st.gui.params.fields["base_v_max"],
            )
        if (
            k == 1
        ):  # as the button does: the input emptied first, else the same file again uploads nothing
            self._doing = "uploading a bad file"
            up = page.locator("input[type=file]").first
            return self._gui(
                lambda: (
                    up.evaluate("el => { el.value = ''; }"),
                    up.set_input_files(str(self._bad)),
                )
            )
        if self._obstacle(page, client) is None:
            return False
        axis = self.rng.randrange(3)
        return self._type(
            page,
            client,
            "Size [m]",
            lambda: _fmt(room[axis] * self.rng.uniform(2.0, 100.0), 2),
            self.st.gui.edit.size,
            axis,
        )

    def _param(self, page, client) -> bool:
        name, lo, hi = self.rng.choice(
            (
                ("base_v_max", 0.3, 1.0),
                ("base_a_max", 0.5, 2.5),
                ("ee_v_max", 0.3, 0.8),
                ("ee_a_max", 1.0, 3.0),
            )
        )
        from .parameters import spec

        return self._type(
            page,
            client,
            spec(name).label,
            lambda: _fmt(self.rng.uniform(lo, hi), 2),
            self.st.gui.params.fields[name],
        )

    def _open(self, page, client) -> bool:
        from .files import bundled_scenes

        choice = f"bundled/{self.rng.choice(bundled_scenes()).name}"
        return self._choose(
            page, client, "File", choice, self.st.gui.files.file, False
        ) and self._click(page, "Open")

    def _undo(self, page, client) -> bool:
        return self._click(page, "Undo")  # noqa: E704

    def _redo(self, page, client) -> bool:
        return self._click(page, "Redo")  # noqa: E704

    def _add(self, page, client) -> bool:
        return self._click(page, "Add obstacle")  # noqa: E704

    def _duplicate(self, page, client) -> bool:
        return self._click(page, "Duplicate obstacle")  # noqa: E704

    def _remove(self, page, client) -> bool:
        return self._click(page, "Remove obstacle")  # noqa: E704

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
    st, fig = soak.st, soak.fig
    try:
        tries = 0
        while (
            fig.edits < edits and tries < 3 * edits and not stop.is_set()
        ):  # moves that grabbed nothing: again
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

    stop = (
        threading.Event()
    )  # Ctrl-C: no more edits; the pages converge and the figures are printed
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    fig = run_soak(args.clients, args.edits, args.scene, args.seed, progress=progress, stop=stop)
    print(json.dumps(asdict(fig), indent=2) if args.json else fig.table())
    return 0 if fig.clean else 1


if __name__ == "__main__":
    sys.exit(main())
