"""Reading a JSON file a person gave us, within the limits of ``limits.py``.

A file is read only when it is a regular file (a folder, a device such as ``/dev/zero``, a named
pipe or a socket is refused before reading: they have no size, or block) of at most ``max_bytes``.
It must be UTF-8 JSON nested at most ``MAX_NESTING`` deep, with integers of at most
``MAX_INT_DIGITS`` digits, numbers a float64 holds (``1e999`` is refused, not read as infinity),
no string holding a lone UTF-16 surrogate (``"\\ud800"`` is no character, and cannot be printed)
and, when ``max_items`` is given, no array or object longer than that. Each refusal is one
``SceneError`` naming the file, the field path where there is one (``tasks[1].position``) and the
limit. ``decode_json`` decodes bytes already in memory (an upload) the same way.
"""

from __future__ import annotations

import json
import math
import os
import re
import stat
from typing import Any

from .errors import SceneError
from .limits import MAX_INT_DIGITS, MAX_NESTING

_SURROGATE = re.compile("[\ud800-\udfff]")


class _Refused:
    """A number the decoder met that is beyond the limits; the walk reports it with its path."""

    def __init__(self, problem: str):
        self.problem = problem


def _parse_int(s: str) -> Any:
    if len(s.lstrip("-")) > MAX_INT_DIGITS:
        return _Refused(
            f"an integer of {len(s.lstrip('-')):,} digits is beyond the limit of "
            f"{MAX_INT_DIGITS} digits"
        )
    return int(s)


def _parse_float(s: str) -> Any:
    x = float(s)
    if not math.isfinite(x):
        shown = s if len(s) <= 24 else s[:20] + "..."
        return _Refused(f"must be a finite number ({shown} is beyond the range of a float64)")
    return x


def field_key(key: str) -> str:
    """A key as a message shows it: printable (control characters and surrogates escaped, so a
    message stays one line), at most 60 characters."""
    key = str(key)
    if not key.isprintable():
        key = repr(key)[1:-1]
    return key if len(key) <= 60 else key[:57] + "..."


def field_path(parts: tuple[str | int, ...]) -> str:
    """``("tasks", 1, "position")`` -> ``tasks[1].position`` (keys as ``field_key`` shows them)."""
    out = ""
    for p in parts:
        if isinstance(p, int):
            out += f"[{p}]"
        else:
            out += ("." if out else "") + field_key(p)
    return out


def printable(s: str, limit: int = 60) -> str:
    """``s`` as ``repr`` shows it, at most ``limit`` characters: safe to print whatever it holds."""
    r = repr(s)
    return r if len(r) <= limit else r[: limit - 4] + "...'"


def check_decoded(data: Any, source: str, max_items: int | None = None) -> None:
    """Walk decoded JSON (iteratively: depth costs no stack) and raise ``SceneError`` at the first
    value beyond the limits: nesting, refused numbers, lone surrogates, too many items."""
    stack: list[tuple[Any, tuple[str | int, ...], int]] = [(data, (), 1)]
    while stack:
        value, path, depth = stack.pop()
        if isinstance(value, (dict, list)):
            if depth > MAX_NESTING:
                raise SceneError(
                    source,
                    field_path(path),
                    f"nested deeper than the limit of {MAX_NESTING} levels",
                )
            if max_items is not None and len(value) > max_items:
                kind = "an object of" if isinstance(value, dict) else "an array of"
                raise SceneError(
                    source,
                    field_path(path),
                    f"{kind} {len(value):,} entries is beyond the limit of {max_items:,}",
                )
            if isinstance(value, dict):
                for k, v in value.items():
                    if _SURROGATE.search(k):
                        raise SceneError(
                            source,
                            field_path(path + (k,)),
                            "the name holds a lone UTF-16 surrogate, which is no character",
                        )
                    stack.append((v, path + (k,), depth + 1))
            else:
                stack.extend((v, path + (i,), depth + 1) for i, v in enumerate(value))
        elif isinstance(value, str):
            if _SURROGATE.search(value):
                raise SceneError(
                    source,
                    field_path(path),
                    f"holds a lone UTF-16 surrogate, which is no character "
                    f"(got {printable(value)})",
                )
        elif isinstance(value, _Refused):
            raise SceneError(source, field_path(path), value.problem)


def read_text(path: str | os.PathLike[str], max_bytes: int, what: str = "file") -> str:
    """The UTF-8 text of the regular file at ``path``, at most ``max_bytes`` (see the module
    docstring)."""
    source = str(path)
    try:
        # O_NONBLOCK: opening a named pipe must not wait for a writer; fstat then refuses it.
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except OSError as e:
        raise SceneError(source, "", f"cannot read file: {e.strerror or e}") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            kind = (
                "a folder"
                if stat.S_ISDIR(st.st_mode)
                else "a named pipe"
                if stat.S_ISFIFO(st.st_mode)
                else "a device"
                if stat.S_ISCHR(st.st_mode) or stat.S_ISBLK(st.st_mode)
                else "a socket"
                if stat.S_ISSOCK(st.st_mode)
                else "something else"
            )
            raise SceneError(source, "", f"cannot read file: it is {kind}, not a regular file")
        if st.st_size > max_bytes:
            raise SceneError(
                source,
                "",
                f"the file has {st.st_size:,} bytes, beyond the limit of {max_bytes:,} "
                f"for a {what} file",
            )
        with os.fdopen(fd, "rb", closefd=True) as f:
            fd = -1
            raw = f.read(max_bytes + 1)  # a file that grew while we read is still capped
    except OSError as e:
        raise SceneError(source, "", f"cannot read file: {e.strerror or e}") from None
    finally:
        if fd >= 0:
            os.close(fd)
    return _text(raw, source, max_bytes, what)


def _text(raw: bytes, source: str, max_bytes: int, what: str) -> str:
    if len(raw) > max_bytes:
        raise SceneError(
            source, "", f"the file has more than {max_bytes:,} bytes, the limit for a {what} file"
        )
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError:
        raise SceneError(source, "", f"not UTF-8 text (a {what} file is JSON)") from None


def decode_json(
    raw: bytes | str,
    source: str,
    max_bytes: int,
    what: str = "file",
    max_items: int | None = None,
    check: bool = True,
) -> Any:
    """Bytes (or text) already in memory, an upload say, decoded as ``read_json`` decodes a file."""
    if isinstance(raw, str):
        if len(raw) > max_bytes:
            raise SceneError(
                source,
                "",
                f"the text has more than {max_bytes:,} characters, the limit for a {what} file",
            )
        text = raw
    else:
        text = _text(raw, source, max_bytes, what)
    try:
        data = json.loads(text, parse_int=_parse_int, parse_float=_parse_float)
    except json.JSONDecodeError as e:
        raise SceneError(
            source, "", f"not valid JSON: {e.msg} at line {e.lineno} column {e.colno}"
        ) from None
    except RecursionError:
        raise SceneError(
            source, "", f"nested deeper than the limit of {MAX_NESTING} levels"
        ) from None
    if check:
        check_decoded(data, source, max_items)
    return data


def read_json(
    path: str | os.PathLike[str],
    max_bytes: int,
    what: str = "file",
    max_items: int | None = None,
    check: bool = True,
) -> Any:
    """The decoded JSON of the file at ``path``, within the limits (see the module docstring);
    ``what`` names the kind of file in the messages ("scene", "plan"). ``check=False`` leaves the
    walk of ``check_decoded`` to the caller (who must then make it: refused numbers are left in)."""
    return decode_json(
        read_text(path, max_bytes, what), str(path), max_bytes, what, max_items, check
    )
