"""The user's data folder: the platform's own, no longer ``~/.aerial-pnp``.

- Linux and other Unix: ``$XDG_DATA_HOME/aerial-pnp`` (an absolute ``XDG_DATA_HOME`` only, as the
  XDG spec says), else ``~/.local/share/aerial-pnp``;
- macOS: ``~/Library/Application Support/aerial-pnp``;
- Windows: ``%APPDATA%\\aerial-pnp`` (the roaming profile), else
  ``~\\AppData\\Roaming\\aerial-pnp``.

Earlier versions kept everything in ``~/.aerial-pnp``. ``user_data_dir()`` moves that folder to
the new place the first time it is asked (one rename: nothing copied, nothing half-moved) and logs
a warning saying so. When the rename cannot be done (another file system, no permission) the old
folder stays in use and a warning says why; when both exist the new one is used and a warning
names the old one, which is left untouched. Each warning is logged once per process.
"""

from __future__ import annotations

import logging
import os
import sys
from pathlib import Path
from typing import Mapping

APP_NAME = "aerial-pnp"
LEGACY_NAME = ".aerial-pnp"
log = logging.getLogger(__name__)
_said: set[str] = set()


def _once(message: str, *args: object) -> None:
    text = message % args
    if text not in _said:
        _said.add(text)
        log.warning(text)


def platform_data_dir(
    platform: str | None = None,
    env: Mapping[str, str] | None = None,
    home: str | os.PathLike[str] | None = None,
) -> Path:
    """Where the platform keeps an application's user data (see the module docstring); the
    arguments default to this machine's ``sys.platform``, ``os.environ`` and home folder."""
    return _platform_folder(
        platform,
        env,
        home,
        ("APPDATA", "AppData/Roaming"),
        "Library/Application Support",
        ("XDG_DATA_HOME", ".local/share"),
    )


def _platform_folder(
    platform: str | None,
    env: Mapping[str, str] | None,
    home: str | os.PathLike[str] | None,
    windows: tuple[str, str],
    mac: str,
    xdg: tuple[str, str],
) -> Path:
    """``APP_NAME`` in the platform's folder of one kind: on Windows the variable ``windows[0]`` or
    ``home/windows[1]``; on macOS ``home/mac``; elsewhere the XDG variable ``xdg[0]`` when absolute,
    or ``home/xdg[1]``."""
    platform = sys.platform if platform is None else platform
    env = os.environ if env is None else env
    home = Path.home() if home is None else Path(home)
    if platform.startswith(("win", "cygwin")):
        base = Path(env[windows[0]]) if env.get(windows[0]) else home / windows[1]
    elif platform == "darwin":
        base = home / mac
    else:
        value = env.get(xdg[0], "")
        base = Path(value) if value and os.path.isabs(value) else home / xdg[1]
    return base / APP_NAME


def legacy_data_dir(home: str | os.PathLike[str] | None = None) -> Path:
    """The folder of earlier versions, ``~/.aerial-pnp``."""
    return (Path.home() if home is None else Path(home)) / LEGACY_NAME


def user_data_dir(
    platform: str | None = None,
    env: Mapping[str, str] | None = None,
    home: str | os.PathLike[str] | None = None,
) -> Path:
    """The user's data folder, after moving an existing ``~/.aerial-pnp`` there once (see the
    module docstring). The folder itself is not created: the first write does that."""
    new = platform_data_dir(platform, env, home)
    old = legacy_data_dir(home)
    if not old.is_dir() or old.is_symlink():
        return new
    if new.exists():
        _once(
            "%s is no longer read: %s is used; move what you need from the old folder into it",
            old,
            new,
        )
        return new
    try:
        new.parent.mkdir(parents=True, exist_ok=True)
        os.rename(old, new)
    except OSError as e:
        if new.is_dir() and not old.exists():  # another process moved it just now
            return new
        _once(
            "reading %s: it could not be moved to %s (%s); move it there by hand",
            old,
            new,
            e.strerror or e,
        )
        return old
    _once("moved %s to %s (the platform's data folder)", old, new)
    return new


CACHE_ENV = "AERIAL_PNP_CACHE"
"""Environment variable: the folder for cached results (the revised workspace), or ``off``."""


def user_cache_dir(
    platform: str | None = None,
    env: Mapping[str, str] | None = None,
    home: str | os.PathLike[str] | None = None,
) -> Path | None:
    """Where results worth keeping between runs go (they can always be recomputed):
    ``$AERIAL_PNP_CACHE`` when set (``off`` or empty: no cache, ``None``), else the platform's cache
    folder (``$XDG_CACHE_HOME`` or ``~/.cache``; ``~/Library/Caches``; ``%LOCALAPPDATA%``)
    ``/aerial-pnp``."""
    env = os.environ if env is None else env
    if CACHE_ENV in env:
        value = env[CACHE_ENV].strip()
        return None if value.lower() in ("", "off", "0", "no", "false") else Path(value)
    return _platform_folder(
        platform,
        env,
        home,
        ("LOCALAPPDATA", "AppData/Local"),
        "Library/Caches",
        ("XDG_CACHE_HOME", ".cache"),
    )
