"""The scenes that ship with the package (the paper's experiments and the clutter picks).

In the source tree they are ``scenes/`` at the top; in an installed wheel they are package data,
``planner_core/scenes/`` (``pyproject.toml`` maps that package folder onto ``scenes/``). Either is
found relative to this package, so the commands work from any folder. A zipped install is not
supported: the studio lists and reads the scenes as ordinary files.
"""

from __future__ import annotations

import os
from pathlib import Path

SCENE_SUFFIX = ".json"
_PACKAGE = Path(__file__).resolve().parent


def bundled_scenes_dir() -> Path:
    """The folder of the bundled scenes (absolute, resolved): the installed package data, else
    the source tree's ``scenes/``."""
    installed = _PACKAGE / "scenes"
    return installed if installed.is_dir() else _PACKAGE.parent / "scenes"


def bundled_scene(name: str) -> Path | None:
    """The bundled scene called ``name`` (``aerial_transport`` or ``aerial_transport.json``), or
    None when there is none of that name."""
    if not name or os.sep in name or (os.altsep and os.altsep in name) or name.startswith("."):
        return None
    stem = name[: -len(SCENE_SUFFIX)] if name.endswith(SCENE_SUFFIX) else name
    path = bundled_scenes_dir() / (stem + SCENE_SUFFIX)
    return path if path.is_file() else None


def resolve_scene(arg: str | os.PathLike[str]) -> Path:
    """What a scene argument of the command line means: the file ``arg`` when it exists, else the
    bundled scene of that name (a bare name, no folder), else ``arg`` as given (the loader then
    names it as unreadable)."""
    path = Path(arg)
    if path.exists():
        return path
    return bundled_scene(str(arg)) or path
