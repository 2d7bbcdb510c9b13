"""Scene files of the studio: the bundled scenes (``scenes/*.json``, read-only), the user folder
(default ``scenes`` in the platform's data folder, ``planner_core.userdirs.user_data_dir``, where
an old ``~/.aerial-pnp`` is moved once; ``aerial-pnp studio --scenes-dir DIR`` or the environment
variable ``AERIAL_PNP_SCENES`` override it), the autosave of the working scene, and uploads.

Every write goes through ``planner_core.scene.save_scene`` (a temporary file, fsync, rename), so a
write that fails half-way leaves the old file as it was. A bundled scene is never overwritten:
saving it writes a file of the same name into the user folder.
"""

from __future__ import annotations

import json
import os
import re
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterator

from planner_core.bundled import bundled_scenes_dir
from planner_core.errors import SceneError
from planner_core.scene import Scene, load_scene, parse_scene, save_scene
from planner_core.userdirs import user_data_dir

BUNDLED_DIR = bundled_scenes_dir()  # scenes/ of the source tree, or the installed package data
SCENES_ENV = "AERIAL_PNP_SCENES"
AUTOSAVE_NAME = ".autosave.json"
UNTITLED = "untitled.json"


def user_scenes_dir(override: str | os.PathLike | None = None) -> Path:
    """The user folder: ``override``, else ``$AERIAL_PNP_SCENES``, else ``scenes`` in the platform's
    data folder."""
    if override:
        return Path(override).expanduser()
    env = os.environ.get(SCENES_ENV)
    if env:
        return Path(env).expanduser()
    return user_data_dir() / "scenes"  # the platform's data folder; moves ~/.aerial-pnp there once


def bundled_scenes() -> list[Path]:
    return sorted(BUNDLED_DIR.glob("*.json"))


def user_scenes(folder: Path) -> list[Path]:
    """Scene files of the user folder (not the autosaves or other hidden files)."""
    if not folder.is_dir():
        return []
    return sorted(p for p in folder.glob("*.json") if not p.name.startswith("."))


def is_bundled(path: str | os.PathLike | None) -> bool:
    if path is None:
        return False
    try:
        return Path(path).resolve().parent == BUNDLED_DIR
    except OSError:
        return False


def safe_file_name(name: str) -> str:
    """A file name for ``name`` typed by a person: letters, digits, ``-_.``; ``.json`` appended.
    ``ValueError`` when nothing usable is left."""
    stem = Path(str(name).strip()).name
    if stem.lower().endswith(".json"):
        stem = stem[:-5]
    stem = re.sub(r"[^A-Za-z0-9_.-]+", "_", stem).strip("._")
    if not stem:
        raise ValueError(f"{name!r} is not a usable file name (use letters, digits, '-', '_')")
    return stem + ".json"


def save_target(path: Path | None, folder: Path, save_as: str | None = None) -> Path:
    """Where Save (``save_as`` None) or Save as (``save_as`` a name) writes: a bundled scene or a
    scene without a file goes to the user folder, under its own name or ``untitled.json``."""
    if save_as is not None:
        return folder / safe_file_name(save_as)
    if path is None:
        return folder / UNTITLED
    if is_bundled(path):
        return folder / Path(path).name
    return Path(path)


NO_FILE = "(no file)"
"""The File list's entry for a scene that has no file (new, uploaded, a recorded plan's)."""


@dataclass(frozen=True)
class FileList:
    """What the File list shows: the names it offers (iterating gives them), ``current`` the entry
    of the open file (offered first, in brackets, when it is in neither folder or there is none),
    and ``moved``: whether the open file changed since the list was last made (only then is the
    list set to it, so that a file chosen but not yet opened is not taken back by an edit)."""

    names: tuple[str, ...]
    current: str
    moved: bool = True

    def __iter__(self) -> Iterator[str]:
        return iter(self.names)


def _same_file(a: Path, b: Path) -> bool:
    try:
        return a == b or a.resolve() == b.resolve()
    except OSError:
        return False


def open_entry(choices: dict[str, Path], path: Path | None, none_label: str = NO_FILE) -> str:
    """The File list's entry of the open file ``path``: its name in ``choices``, else its file
    name in brackets, else ``none_label`` when the scene has no file."""
    if path is None:
        return none_label
    for name, p in choices.items():
        if _same_file(p, Path(path)):
            return name
    return f"({Path(path).name})"


class OpenFiles:
    """Makes the ``FileList`` of the File list each time it is called (the render thread): the
    ``choices()`` of the session, the open file ``open_path()``, and ``none_label()`` for a scene
    with no file."""

    def __init__(
        self,
        choices: Callable[[], dict[str, Path]],
        open_path: Callable[[], Path | None],
        none_label: Callable[[], str] = lambda: NO_FILE,
    ):
        self._choices, self._open_path, self._none_label = choices, open_path, none_label
        self._last: str | None = None

    def __call__(self) -> FileList:
        choices = self._choices()
        current = open_entry(choices, self._open_path(), self._none_label())
        names = tuple(choices) if current in choices else (current, *choices)
        moved, self._last = current != self._last, current
        return FileList(names, current, moved)


def write_scene(scene: Scene, path: Path) -> None:
    """Save atomically (raises ``OSError`` with the old file intact)."""
    save_scene(scene, path)


def read_scene(path: Path) -> Scene:
    return load_scene(path)


def parse_upload(name: str, content: bytes) -> Scene:
    """A scene from an uploaded file's bytes; ``SceneError`` naming the file otherwise."""
    source = f"<upload {name}>"
    try:
        data = json.loads(content.decode("utf-8"))
    except UnicodeDecodeError:
        raise SceneError(source, "", "not UTF-8 text (a scene file is JSON)") from None
    except json.JSONDecodeError as e:
        raise SceneError(
            source, "", f"not valid JSON: {e.msg} at line {e.lineno} column {e.colno}"
        ) from None
    return parse_scene(data, source)


def empty_scene() -> Scene:
    """A new scene: a 6 x 6 x 3 m room, the robot in the middle, no task and no obstacle."""
    return parse_scene(
        {
            "title": "new scene",
            "bounds": {"min": [-3.0, -3.0, 0.0], "max": [3.0, 3.0, 3.0]},
            "resolution": 0.1,
            "start": [-1.5, 0.0, 1.5],
            "end": [1.5, 0.0, 1.5],
            "tasks": [],
            "obstacles": [],
            "params": {},
        },
        "<new scene>",
    )


# ----------------------------------------------------------------------------- autosave
# The working scene is autosaved to AUTOSAVE_NAME after each edit. A studio that starts and finds
# that file (the last one stopped with unsaved changes, or died) first moves it aside to a file of
# its own, CRASHED_PREFIX + the time it was written, which nothing overwrites: it stays until the
# person restores or discards it, however many edits, stops and crashes come in between.
CRASHED_PREFIX = ".autosave-"


def autosave_path(folder: Path) -> Path:
    return folder / AUTOSAVE_NAME


def write_autosave(scene: Scene, folder: Path) -> None:
    save_scene(scene, autosave_path(folder))


def read_autosave(path: Path) -> Scene | None:
    """The scene of an autosave file, or None when it is gone or does not validate."""
    if not path.is_file():
        return None
    try:
        return load_scene(path)
    except SceneError:
        return None


def set_aside_autosave(folder: Path) -> Path | None:
    """Move the autosave a previous studio left into a file of its own (named by when it was
    written) and return that file; None when there was none. The same content as the newest
    file already set aside is not kept twice."""
    live = autosave_path(folder)
    try:
        st = live.stat()
    except OSError:
        return None
    older = crashed_autosaves(folder)
    if older and _same_bytes(older[0], live):
        live.unlink()
        return older[0]
    stamp = time.strftime("%Y%m%d-%H%M%S", time.localtime(st.st_mtime))
    target, k = folder / f"{CRASHED_PREFIX}{stamp}.json", 1
    while target.exists():
        k += 1
        target = folder / f"{CRASHED_PREFIX}{stamp}-{k}.json"
    os.replace(live, target)
    return target


def crashed_autosaves(folder: Path) -> list[Path]:
    """The autosaves set aside, newest first."""
    if not folder.is_dir():
        return []
    found = []
    for p in folder.glob(f"{CRASHED_PREFIX}*.json"):
        try:
            found.append((p.stat().st_mtime, p.name, p))
        except OSError:  # removed meanwhile (another studio restored it)
            continue
    return [p for *_, p in sorted(found, reverse=True)]


def _same_bytes(a: Path, b: Path) -> bool:
    try:
        return a.read_bytes() == b.read_bytes()
    except OSError:
        return False


def remove_file(path: Path) -> None:
    try:
        path.unlink()
    except FileNotFoundError:
        pass


def remove_autosave(folder: Path) -> None:
    remove_file(autosave_path(folder))
