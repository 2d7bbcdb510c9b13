"""The working scene, its edits, their undo history and its files: everything a person changes.

An edit builds a new scene (``editing``), validates it, makes it current, records what to redraw
(``changed(Change)``) and hands it to planning (``plan(scene, submitted, phase)``); a refused
edit keeps the scene and says why (``refusal``). Nothing here draws or plans. One edit at a time
(``_edit_lock``); the render thread only reads ``scene``, ``refusal`` and ``title()``.
"""

from __future__ import annotations

import logging
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from planner_core.errors import SceneError
from planner_core.scene import Scene

from . import editing, files
from .changes import Change
from .editing import EditError, History
from .edits_tasks import snap
from .selection import Selection, default_selection

log = logging.getLogger(__name__)

COALESCE_S = 1.5
"""Parameter edits of one field closer than this [s] are one undo step."""


@dataclass(frozen=True)
class Snapshot:
    """What undo and redo restore: the scene and the file it belongs to."""

    scene: Scene
    path: Path | None


Changed = Callable[[Change], None]
PlanHook = Callable[[Scene, float, str], None]
"""``(scene, perf_counter of the event, phase)``: plan this scene (the server submits it)."""


class Session:
    def __init__(
        self,
        scene: Scene,
        scene_path: str | Path | None,
        scenes_dir: str | Path | None,
        autosave: bool,
        changed: Changed,
        plan: PlanHook,
    ):
        self.scene: Scene = scene
        self.scene_path = Path(scene_path) if scene_path is not None else None
        self.scenes_dir = files.user_scenes_dir(scenes_dir)
        self.autosave = autosave
        # An autosave found at the start is moved aside first, so this session's own autosave
        # never overwrites it (files.set_aside_autosave); it is offered until restored or discarded.
        self._crashed: list[tuple[Path, Scene]] = self._find_crashed() if autosave else []
        self.history: History[Snapshot] = History()
        self.refusal: str | None = (
            None  # why the last edit was refused, until the next accepted edit
        )
        self.refusals = 0  # how many edits and files were refused (the soak reads it)
        # What each file known to this session holds on disk: unsaved changes differ from it.
        self._on_disk: dict[Path, Scene] = (
            {self.scene_path: scene} if self.scene_path is not None else {}
        )
        self._changed, self._plan = changed, plan
        self._edit_lock = threading.RLock()
        self._last_edit: tuple[str | None, float] = (None, 0.0)
        self._drag_before: dict[str, Scene] = {}
        # What the Edit panel edits and the gizmo sits on (every browser shares it); it follows
        # each accepted scene (``_accept``) and marks the gizmo and fields to redraw.
        self.selection = Selection(
            default_selection(scene), lambda: changed(Change.GIZMOS | Change.FIELDS)
        )
        self.snap_step = 0.0
        """Dragged and typed positions are rounded to this grid [m] (0: off; ``snap``)."""

    # ------------------------------------------------------------------ edits
    def drag(
        self, name: str, phase: str, position: np.ndarray, yaw_deg: float | None, _client
    ) -> bool:
        """A gizmo's event (``editing.GizmoCallback``, through the server), snapped to the grid;
        False when refused. At the release the gizmo is put on the position kept."""
        ok = self.apply_edit(name, snap(position, self.snap_step), yaw_deg, phase=phase)
        if phase == "end" and self.snap_step > 0:
            self._changed(Change.GIZMOS)
        return ok

    def apply_edit(
        self,
        name: str,
        xyz,
        yaw_deg: float | None = None,
        *,
        phase: str = "end",
        submitted: float | None = None,
    ) -> bool:
        """Move ``name`` (start, end, task-N or an obstacle) to ``xyz`` [m], turned to ``yaw_deg``.

        This is the code path of a gizmo drag: ``phase`` "start" remembers the scene for undo,
        "update" edits and replans (coalesced), "end" edits and always replans the final state.
        An invalid edit is refused (False): the current scene stays and the status says why."""
        t0 = time.perf_counter() if submitted is None else submitted
        with self._edit_lock:
            cur = self.scene
            if phase == "start":
                self._drag_before[name] = cur
                self.selection.select(cur, name)  # what is dragged (or edited) is selected
                return True
            try:
                new = editing.move(cur, name, xyz, yaw_deg)
            except (EditError, SceneError) as e:
                self.refuse(e)
                if phase == "end":  # keep the last valid state, put the gizmo back on it, replan it
                    self._end_drag(name, cur, cur)
                    self._changed(Change.GIZMOS)
                    self._plan(cur, t0, phase)
                return False
            if phase == "end":
                self._end_drag(name, cur, new)
                self._last_edit = (None, 0.0)  # a parameter typed after a drag is a step of its own
            else:
                self._drag_before.setdefault(name, cur)
                if new == cur:
                    return True
            self.selection.select(new, name)
            self._accept(new, t0, phase)
            return True

    def _end_drag(self, name: str, cur: Scene, new: Scene) -> None:
        before = self._drag_before.pop(name, cur)
        if before != new:
            self.history.push(Snapshot(before, self.scene_path))

    def edit(
        self, fn: Callable[[Scene], Scene], what: str = "edit", coalesce: str | None = None
    ) -> bool:
        """Apply a discrete edit ``fn(scene) -> scene`` (GUI buttons); refused edits keep the scene.

        ``coalesce``: edits with the same key less than ``COALESCE_S`` apart are one undo step
        (a number typed key by key into a parameter field)."""
        t0 = time.perf_counter()
        with self._edit_lock:
            cur = self.scene
            try:
                new = fn(cur)
            except (EditError, SceneError) as e:
                self.refuse(e)
                return False
            if new == cur:
                return True
            last_key, last_t = self._last_edit
            if (
                coalesce is None
                or coalesce != last_key
                or t0 - last_t > COALESCE_S
                or not self.history.can_undo
            ):
                self.history.push(self.snapshot())
            self._last_edit = (coalesce, t0)
            self._accept(new, t0, "end")
            return True

    def set_scene(self, scene: Scene, record: bool = True) -> None:
        """Replace the whole scene (tests; files are opened with ``open_scene``)."""
        with self._edit_lock:
            if record:
                self.history.push(self.snapshot())
            self._accept(scene, time.perf_counter(), "end")

    def snapshot(self) -> Snapshot:
        return Snapshot(self.scene, self.scene_path)

    def undo(self) -> bool:
        """Go back one edit (drag, button, parameter, opened file); False when there is none."""
        with self._edit_lock:
            return self._restore(self.history.undo(self.snapshot()))

    def redo(self) -> bool:
        with self._edit_lock:
            return self._restore(self.history.redo(self.snapshot()))

    def _restore(self, s: Snapshot | None) -> bool:
        if s is None:
            return False
        self._last_edit = (None, 0.0)
        path_changed = s.path != self.scene_path
        self.scene_path = s.path
        self._accept(s.scene, time.perf_counter(), "open" if path_changed else "end")
        if path_changed:
            self._changed(Change.TITLE)
        return True

    def _accept(self, new: Scene, t0: float, phase: str) -> None:
        """``phase``: a drag's "start"/"update"/"end", or "open" (final too: another document)."""
        final = phase in ("end", "open")
        obstacles_changed = [o.name for o in new.obstacles] != [
            o.name for o in self.scene.obstacles
        ]
        old, self.scene = self.scene, new
        self.selection.follow(old, new)
        self.refusal = None
        fields = Change.FIELDS if obstacles_changed or final else Change.NONE
        self._changed(Change.SCENE | Change.TITLE | fields)
        self._plan(new, t0, phase)
        if final:
            self._write_autosave()

    def refuse(self, e: Exception) -> None:
        """Say why an edit was refused. The field keeps what was typed (forcing it back would fight
        a person typing "0." on the way to "0.8"); the next accepted edit or an undo shows the
        values in force again."""
        if isinstance(e, SceneError):  # without the "<edit>:" source prefix
            self.refusal = f"{e.location}: {e.problem}" if e.location else e.problem
        else:
            self.refusal = str(e)
        self.refusals += 1
        self._changed(Change.STATUS)

    # ------------------------------------------------------------------ files
    @property
    def unsaved(self) -> bool:
        """True when the working scene differs from its file, or has no file."""
        return self.scene_path is None or self._on_disk.get(self.scene_path) != self.scene

    def title(self) -> str:
        name = self.scene_path.name if self.scene_path is not None else "(no file)"
        return (
            ("* " if self.unsaved else "")
            + name
            + (f": {self.scene.title}" if self.scene.title else "")
        )

    def file_choices(self) -> dict[str, Path]:
        """The files the Open list offers: bundled scenes, then the user folder's."""
        out = {f"bundled/{p.name}": p for p in files.bundled_scenes()}
        out.update({f"mine/{p.name}": p for p in files.user_scenes(self.scenes_dir)})
        return out

    def _write_autosave(self) -> bool:
        """Autosave the working scene when it has unsaved changes; False when the write failed."""
        if not self.autosave or not self.unsaved:
            return True
        try:
            files.write_autosave(self.scene, self.scenes_dir)
        except OSError as e:  # a full disk must not stop editing; the status says so
            self.refuse(RuntimeError(f"autosave failed: {e}"))
            return False
        return True

    def open_scene(self, scene: Scene, path: str | Path | None) -> None:
        """Make ``scene`` (read from ``path``, or None for a new or uploaded scene) the working
        scene; undo goes back to the scene before."""
        with self._edit_lock:
            if Snapshot(scene, Path(path) if path else None) == self.snapshot():
                return
            self.history.push(self.snapshot())
            self._last_edit = (None, 0.0)
            self.scene_path = Path(path) if path is not None else None
            if path is not None:
                self._on_disk[Path(path)] = scene
            self._accept(scene, time.perf_counter(), "open")
            self._changed(Change.TITLE | Change.PARAMS)

    def open_file(self, path: str | Path) -> bool:
        """Open a scene file; a file that fails validation is refused with its message (False)."""
        try:
            scene = files.read_scene(Path(path))
        except SceneError as e:
            self._refuse_file(e)
            return False
        self.open_scene(scene, path)
        return True

    def open_upload(self, name: str, content: bytes) -> bool:
        try:
            scene = files.parse_upload(name, content)
        except SceneError as e:
            self._refuse_file(e)
            return False
        self.open_scene(scene, None)
        return True

    def new_scene(self) -> None:
        self.open_scene(files.empty_scene(), None)

    def _refuse_file(self, e: SceneError) -> None:
        self.refusal = str(e)
        self.refusals += 1
        self._changed(Change.STATUS)

    # ------------------------------------------------------------------ recorded plans
    def open_recorded(self, scene: Scene, show: Callable[[], object]) -> None:
        """Make ``scene`` (a recorded plan's) the working scene without planning it: ``show()``
        delivers the recorded plan instead, inside the edit lock, so that an edit right after
        it is planned after it. The scene has no file (Save writes it into the user folder);
        undo goes back to the scene before, and the first edit plans the edited scene."""
        with self._edit_lock:
            if self.snapshot() != Snapshot(scene, None):
                self.history.push(self.snapshot())
            self._last_edit = (None, 0.0)
            self.scene_path = None
            self.scene = scene
            self.refusal = None
            self._changed(
                Change.SCENE | Change.TITLE | Change.FIELDS | Change.PARAMS | Change.FILES
            )
            show()
            self._write_autosave()

    def refuse_file(self, e: SceneError) -> None:
        """A file that could not be opened (a plan file): its message; the scene stays."""
        with self._edit_lock:
            self._refuse_file(e)

    # -------------------------------------------------------------- autosaves of earlier sessions
    def _find_crashed(self) -> list[tuple[Path, Scene]]:
        try:
            files.set_aside_autosave(self.scenes_dir)
        except (
            OSError
        ) as e:  # a folder we cannot write: this session's autosave will fail and say so
            log.warning("could not move the autosave in %s aside: %s", self.scenes_dir, e)
        out = []
        for p in files.crashed_autosaves(self.scenes_dir):
            scene = files.read_autosave(p)
            if scene is None:  # kept on disk (never delete what a person may want), not offered
                log.warning("autosave %s does not validate; it is left where it is", p)
            else:
                out.append((p, scene))
        return out

    @property
    def autosave_found(self) -> Scene | None:
        """The newest autosave an earlier session left and nobody restored or discarded yet."""
        return self._crashed[0][1] if self._crashed else None

    def restore_autosave(self) -> bool:
        """Open the newest earlier autosave (undo goes back). Its file is removed only once the
        working scene's own autosave holds it, so a crash right after loses nothing."""
        with self._edit_lock:
            if not self._crashed:
                return False
            path, scene = self._crashed[0]
            self.open_scene(scene, None)
            if self._write_autosave():
                self._crashed.pop(0)
                self._remove(path)
            self._changed(Change.FILES)
            return True

    def discard_autosave(self) -> bool:
        """Delete the newest earlier autosave without opening it; False when there is none."""
        with self._edit_lock:
            if not self._crashed:
                return False
            path, _ = self._crashed.pop(0)
            self._remove(path)
            self._changed(Change.FILES)
            return True

    def _remove(self, path: Path) -> None:
        try:
            files.remove_file(path)
        except (
            OSError
        ) as e:  # not offered again in this session; the file stays, and the status says so
            self.refuse(RuntimeError(f"could not delete {path}: {e}"))

    def save(self, save_as: str | None = None) -> str:
        """Save the working scene (atomically) and say where; a bundled scene or one without a
        file goes to the user folder. ``save_as``: a file name in the user folder. A failed write
        leaves every file as it was and the scene unsaved."""
        with self._edit_lock:
            try:
                target = files.save_target(self.scene_path, self.scenes_dir, save_as)
                files.write_scene(self.scene, target)
            except (OSError, ValueError) as e:
                msg = f"not saved: {e}"
                self.refuse(RuntimeError(msg))
                return msg
            self.scene_path = target
            self._on_disk[target] = self.scene
            if self.autosave:
                files.remove_autosave(self.scenes_dir)
            self._changed(Change.TITLE | Change.FILES)
            return f"saved {target}"
