"""Writing the files the planner produces (plans, CSV tables, scenes) so that none is lost, none is
left half-written, and no leftover piles up.

- ``check_output_path(option, out, inputs)`` refuses, before any work, a path that cannot or must
  not be written: ``""``, a folder, a path under a missing folder or under a regular file, a folder
  we may not write in (found by creating and removing a temporary file there, which also answers
  for root, ACLs and read-only file systems), an existing device, pipe or socket, and the same file
  as one of the inputs (also through a symlink, a hard link or another spelling of the path).
  ``"-"`` (``STDOUT``) passes: the caller writes to standard output.
- ``atomic_write_text(path, text)`` (``atomic_write_bytes(path, data)`` for binary files) writes
  through a temporary file ``.NAME.XXXXXXXX.tmp`` in the target's folder: write, fsync, rename
  over the target, fsync the folder. A reader sees the old file or the new one, never a part. A
  symlink at ``path`` is written through: its target is replaced and the link kept. The new file
  keeps the mode (and, for root, the owner) of the file it replaces; a new file gets ``0o666``
  less the umask, like any file a program creates (never the ``0o600`` of ``tempfile.mkstemp``).
  The temporary file is removed on every exit path: an error, Ctrl-C, and SIGTERM (in the main
  thread a handler turns SIGTERM into ``Terminated`` for the duration, so that every ``finally``
  runs). What only SIGKILL or a power cut can leave is swept by the next write to the same
  target: files of exactly that pattern, ours, older than ``STALE_TEMPORARY_S``.
- ``terminate_cleanly()`` installs that SIGTERM handler around a longer piece of work (a plan and
  its write): the command line then exits with 143 after cleaning up.
"""

from __future__ import annotations

import os
import re
import secrets
import signal
import stat
import threading
import time
from contextlib import contextmanager
from pathlib import Path
from types import FrameType
from typing import Iterator, Sequence

from .errors import OutputError

STDOUT = "-"
"""The output path that means standard output."""
STALE_TEMPORARY_S = 60.0
"""Age [s] after which a temporary file of ours that nobody removed is swept (a write takes well
under a second; one that takes longer keeps touching its file)."""
TERMINATED_EXIT = 128 + signal.SIGTERM
"""Exit code after SIGTERM, as a shell reports it (143)."""


class Terminated(BaseException):
    """SIGTERM arrived while a file was being written (a ``BaseException``, like
    ``KeyboardInterrupt``: no ``except Exception`` in the planner swallows it)."""


def _raise_terminated(signum: int, frame: FrameType | None) -> None:
    raise Terminated(signum)


@contextmanager
def terminate_cleanly() -> Iterator[None]:
    """Within the block, SIGTERM raises ``Terminated`` (main thread only, and only where nobody
    else handles SIGTERM: an application's own handler stays)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.getsignal(signal.SIGTERM)
    if old is _raise_terminated or old not in (signal.SIG_DFL,):
        yield
        return
    signal.signal(signal.SIGTERM, _raise_terminated)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


@contextmanager
def _signals_blocked() -> Iterator[None]:
    """SIGTERM and SIGINT held back (they arrive after the block) while a temporary file is
    created and its name remembered, so that no signal can fall between the two."""
    sigs = {signal.SIGTERM, signal.SIGINT}
    old = signal.pthread_sigmask(signal.SIG_BLOCK, sigs)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def _temporary_pattern(name: str) -> re.Pattern[str]:
    # Our own names (8 random characters), and those of ``tempfile.mkstemp`` that earlier versions
    # used.
    return re.compile(r"\." + re.escape(name) + r"\.[a-z0-9_]{8}\.tmp")


def _create_temporary(folder: Path, name: str) -> tuple[int, Path]:
    """A new file ``.NAME.XXXXXXXX.tmp`` in ``folder``, mode ``0o666`` less the umask."""
    for _ in range(100):
        tmp = folder / f".{name}.{secrets.token_hex(4)}.tmp"
        try:
            return os.open(
                tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0), 0o666
            ), tmp
        except FileExistsError:
            continue
    raise FileExistsError(f"no free temporary name in {folder}")


def sweep_stale_temporaries(target: Path) -> int:
    """Remove the temporary files of ``target`` (our pattern, our own, older than
    ``STALE_TEMPORARY_S``) that a killed writer left in its folder; returns how many."""
    pattern, now, removed = _temporary_pattern(target.name), time.time(), 0
    try:
        entries = list(os.scandir(target.parent))
    except OSError:
        return 0
    for e in entries:
        if not pattern.fullmatch(e.name):
            continue
        try:
            st = e.stat(follow_symlinks=False)
            if (
                stat.S_ISREG(st.st_mode)
                and st.st_uid == os.getuid()
                and now - st.st_mtime > STALE_TEMPORARY_S
            ):
                os.unlink(e.path)
                removed += 1
        except OSError:
            pass
    return removed


def _shown(path: str) -> str:
    return path if path and path.isprintable() and path.strip() == path else repr(path)


def check_output_path(option: str, out: str, inputs: Sequence[str | os.PathLike[str]] = ()) -> str:
    """``out`` if the command may write there (see the module docstring), else ``OutputError``
    naming ``option`` (``--out``), the path and the problem."""
    if out == STDOUT:
        return out

    def refuse(problem: str) -> OutputError:
        return OutputError(option, _shown(out), problem)

    if out == "":
        raise refuse("the path is empty")
    if out.endswith(os.sep) or os.path.isdir(out):
        raise refuse("is a folder; give a file name")
    try:
        st = os.stat(out)
    except FileNotFoundError:
        st = None
    except NotADirectoryError:
        st = None
    except OSError as e:
        raise refuse(f"cannot be written: {e.strerror or e}") from None
    if st is not None:
        if not stat.S_ISREG(st.st_mode):
            raise refuse(
                "exists and is not a regular file (a device, a pipe or a socket); "
                "it is not replaced"
            )
        for src in inputs:
            try:
                ist = os.stat(src)
            except OSError:
                continue
            if (st.st_dev, st.st_ino) == (ist.st_dev, ist.st_ino):
                raise refuse(
                    f"is the input file {_shown(str(src))}; writing it would replace the input"
                )
    target = Path(os.path.realpath(out))
    folder = target.parent
    probe = folder
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    if probe != folder:
        what = (
            "does not exist"
            if probe.is_dir()
            else f"cannot be made: {_shown(str(probe))} is a file, not a folder"
        )
        raise refuse(f"its folder {_shown(str(folder))} {what}")
    if not folder.is_dir():
        raise refuse(f"{_shown(str(folder))} is a file, not a folder")
    sweep_stale_temporaries(target)
    try:
        with _signals_blocked():
            fd, tmp = _create_temporary(folder, target.name)
        os.close(fd)
        os.unlink(tmp)
    except OSError as e:
        raise refuse(
            f"cannot write in the folder {_shown(str(folder))}: {e.strerror or e}"
        ) from None
    return out


def atomic_write_text(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically, through a symlink, with the old file's mode
    (or ``0o666`` less the umask); creates missing folders. See the module docstring."""
    # as a file opened in text mode writes it: "\n" becomes the platform's line separator
    atomic_write_bytes(path, text.replace("\n", os.linesep).encode("utf-8"))


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    """``atomic_write_text`` for binary files (an MCAP log): ``data`` as it is."""
    link = Path(path)
    target = Path(os.path.realpath(link))
    target.parent.mkdir(parents=True, exist_ok=True)
    sweep_stale_temporaries(target)
    if link.name != target.name or link.parent != target.parent:
        sweep_stale_temporaries(link)  # earlier versions wrote next to the link, replacing it
    try:
        old = os.stat(target)
    except OSError:
        old = None
    with terminate_cleanly():
        tmp: Path | None = None
        try:
            with _signals_blocked():
                fd, tmp = _create_temporary(target.parent, target.name)
            with os.fdopen(fd, "wb") as f:
                if old is not None and stat.S_ISREG(old.st_mode):
                    os.fchmod(f.fileno(), stat.S_IMODE(old.st_mode))
                    if os.getuid() == 0 and (old.st_uid, old.st_gid) != (0, 0):
                        try:
                            os.fchown(f.fileno(), old.st_uid, old.st_gid)
                        except OSError:
                            pass
                f.write(data)
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, target)
            tmp = None
        finally:
            if tmp is not None:
                try:
                    os.unlink(tmp)
                except OSError:
                    pass
    _fsync_folder(target.parent)


def _fsync_folder(folder: Path) -> None:
    """Make the rename itself durable (best effort: not every file system lets a folder be
    synced)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)
