"""The edits of a studio soak (``studio.soak``), made in one browser page as a person makes them:
gizmo drags with the mouse, typed sizes, yaws and parameters, invalid values, a bad upload,
dropdown picks and button clicks (Undo, Redo, Open, add, duplicate and remove an obstacle; what
the Edit folder edits is chosen in its Selected dropdown first). Each
waits until the studio has handled its event (``StudioServer.handled``), never for its plan, and
never longer than ``EVENT_DEADLINE_S``."""

from __future__ import annotations

import random
import time
from pathlib import Path
from typing import Any

import numpy as np

from .soak_figures import SoakFigures

EVENT_DEADLINE_S = 60.0
"""Longest wait for the studio to handle one browser event [s] (a deadline: waits end at once)."""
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
BAD_UPLOAD = {"bounds": {"min": [0, 0, 0], "max": [1, 1, 1]}, "start": [5, 0, 0]}
"""The bad file the invalid edits upload: its start lies outside its room."""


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


CLICK_UNLESS_DISABLED_JS = "(b) => { if (b.disabled) return false; b.click(); return true; }"


def _fmt(v: float, decimals: int) -> str:
    """A number as a person types it (never an exponent: the page's fields do not take one)."""
    return f"{v:.{decimals}f}".rstrip("0").rstrip(".") if decimals else f"{v:.0f}"


class Edits:
    """The edits of ``KINDS`` on the studio ``st`` (a started ``StudioServer``): ``_<kind>(page,
    client)`` makes one in ``page`` (its viser ``client``) and returns True once the studio handled
    its event, False when it never did (``_doing`` says at which step), None when there was nothing
    to do; a page that never let it be made raises (Playwright). ``soak.Soak`` holds the pages,
    draws the edits and counts them, exceptions too."""

    st: Any
    rng: random.Random
    fig: SoakFigures
    _doing: str  # the step of the edit under way, for the notes
    _bad: Path  # the file of ``BAD_UPLOAD``

    def _gui(self, act) -> bool:
        """Do ``act()`` in a page and wait until the studio handled its event."""
        n = self.st.handled.total("gui")
        act()
        return self.st.handled.wait_total(n, "gui", timeout=EVENT_DEADLINE_S)

    def _click(self, page, name: str) -> bool | None:
        """Click the button ``name``; None when the page shows it disabled (the selection is
        shared: another page may have selected what the button does not apply to, and a person
        sees a disabled button and clicks nothing)."""
        # clicked in the page itself: new plans re-flow the sidebar, a click by position may miss;
        # the disabled test and the click in one step, so that no update comes between them
        self._doing = f"clicking {name!r}"
        button = page.get_by_role("button", name=name, exact=True).first
        n = self.st.handled.total("gui")
        if not button.evaluate(CLICK_UNLESS_DISABLED_JS):
            return None
        return self.st.handled.wait_total(n, "gui", timeout=EVENT_DEADLINE_S)

    def _type(self, page, client, label: str, draw, handle, nth: int = 0) -> bool:
        """Type a value ``draw()`` into the field ``label`` (its ``nth`` input). Drawn again while
        it equals what the page shows or what the studio's ``handle`` holds: viser sends no event
        for an unchanged field and calls nothing for a value it has already."""
        from .browser import panel_barrier

        # The studio may write the field (a pick, an undo, an edit in another page) while the value
        # is typed: that update would overwrite it on the page and nothing would be sent. A person
        # sees it land first: wait until every recorded change is drawn, then for this page.
        if not self.st.wait_synced(EVENT_DEADLINE_S):
            self._doing = f"typing into {label!r}; the studio never drew the edits before it"
            return False
        panel_barrier(page, client, timeout=EVENT_DEADLINE_S)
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
        from .browser import panel_barrier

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
        panel_barrier(page, client, timeout=EVENT_DEADLINE_S)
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

    def _select(self, page, client, name: str) -> bool:
        """Select ``name`` in the Edit folder's Selected dropdown (only the selection has a gizmo,
        and the fields and buttons edit it)."""
        return self._choose(page, client, "Selected", name, self.st.gui.edit.selected, True)

    def _obstacle(self, page, client) -> str | None:
        names = [o.name for o in self.st.scene.obstacles]
        if not names:
            return None
        name = self.rng.choice(names)
        return name if self._select(page, client, name) else None

    def _move(self, page, client) -> bool | None:
        from .browser import barrier, gizmo_drag_points, mouse_drag
        from .editing import edit_names

        name = self.rng.choice(edit_names(self.st.scene))
        if not self._select(page, client, name):
            return False
        g = self.st.gizmos.handle(name)
        pts = g and gizmo_drag_points(
            page,
            client,
            g,
            self.rng.randrange(3),
            self.rng.choice((-1, 1)) * self.rng.uniform(0.15, 0.5),
        )
        if not pts:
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
            barrier(client, timeout=EVENT_DEADLINE_S)  # a software-WebGL frame: slow when busy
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
        if k == 1:
            # as the button does: the input emptied first, else the same file again uploads nothing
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

    def _open(self, page, client) -> bool | None:
        from .files import bundled_scenes

        choice = f"bundled/{self.rng.choice(bundled_scenes()).name}"
        return self._choose(
            page, client, "File", choice, self.st.gui.files.file, False
        ) and self._click(page, "Open")

    def _undo(self, page, client) -> bool | None:
        return self._click(page, "Undo")

    def _redo(self, page, client) -> bool | None:
        return self._click(page, "Redo")

    def _add(self, page, client) -> bool | None:
        return self._click(page, "Add obstacle")

    def _duplicate(self, page, client) -> bool | None:
        if self._obstacle(page, client) is None:
            return None if not self.st.scene.obstacles else False
        return self._click(page, "Duplicate obstacle")

    def _remove(self, page, client) -> bool | None:
        if self._obstacle(page, client) is None:
            return None if not self.st.scene.obstacles else False
        return self._click(page, "Remove obstacle")
