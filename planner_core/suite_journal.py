"""The suite's files that outlive a run: the journal (resumable, one record a line) and
``results.json`` (the summary and every record), each checked before it is trusted.

The journal ``DIR/journal.jsonl`` is the only source a rerun reads. Its first line is a header
naming the suite it belongs to (``identity``: the generator, the seed, its options, the planner's
version); each later line is one finished record, ``{"key", "record", "sha256"}``, appended and
fsync'd as soon as the record exists, so a kill (SIGTERM, SIGKILL, a power cut) loses at most the
record being written. The checksum is SHA-256 over the canonical JSON (sorted keys, no spaces) of
the key and the record. On opening:

- a file that is not a journal (not JSON lines, no header of this format) or a journal of another
  suite (another seed, generator option or planner version) is refused (``SuiteError``, exit 2):
  nothing is read from it and nothing is written over it;
- a last line without its newline is what a kill in the middle of a write leaves: it is dropped
  (the file truncated to the last whole line), with a warning;
- any other line that does not parse or whose checksum fails is corruption: the file is moved
  aside to ``journal.jsonl.corrupt-N`` (kept for a person to look at), a new journal gets the
  header and the records that verify, and the others are computed again; a warning says which
  line and why.

``results.json`` carries a checksum over the rest of its content. A ``results.json`` that is not
one of ours is refused (never replaced); one of ours whose checksum fails is moved aside to
``results.json.corrupt-N`` and rewritten from the journal; one of another suite is refused.
A lock (``DIR/.suite.lock``, ``flock``) keeps two suites from writing one folder at once.
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import logging
import os
from pathlib import Path
from typing import Any

from .errors import SceneError
from .output import atomic_write_text

log = logging.getLogger(__name__)

JOURNAL_FORMAT = "aerial-pnp/suite-journal@1"
RESULTS_FORMAT = "aerial-pnp/suite-results@1"
JOURNAL_NAME, RESULTS_NAME, LOCK_NAME = "journal.jsonl", "results.json", ".suite.lock"


class SuiteError(SceneError):
    """Bad input to the suite (an option, a foreign or unreadable file in ``--out``): exit 2,
    one line ``source: problem``."""

    def __init__(self, source: str, problem: str):
        super().__init__(source, "", problem)


def canonical(obj: Any) -> str:
    """The JSON text checksums are taken over: sorted keys, no spaces, no NaN."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False)


def checksum(obj: Any) -> str:
    return hashlib.sha256(canonical(obj).encode("utf-8")).hexdigest()


def _aside(path: Path) -> Path:
    """A free name ``NAME.corrupt-N`` beside ``path``."""
    n = 1
    while path.with_name(f"{path.name}.corrupt-{n}").exists():
        n += 1
    return path.with_name(f"{path.name}.corrupt-{n}")


def _identity_difference(theirs: dict[str, Any], ours: dict[str, Any]) -> str:
    keys = sorted(set(theirs) | set(ours))
    return ", ".join(
        f"{k} {theirs.get(k)!r} (this run: {ours.get(k)!r})"
        for k in keys
        if theirs.get(k) != ours.get(k)
    )


class Journal:
    """The open journal of one suite folder. ``records`` maps each key to its verified record;
    ``append(key, record)`` adds one line and fsyncs it. Use as a context manager (the lock)."""

    def __init__(self, folder: Path, identity: dict[str, Any]):
        self.folder, self.identity = Path(folder), identity
        self.path = self.folder / JOURNAL_NAME
        self.records: dict[str, dict[str, Any]] = {}
        self.notes: list[str] = []
        self._fd: int | None = None
        self._lock: int | None = None

    # ---------------------------------------------------------------- opening
    def __enter__(self) -> "Journal":
        self._lock = os.open(self.folder / LOCK_NAME, os.O_RDWR | os.O_CREAT, 0o666)
        try:
            fcntl.flock(self._lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(self._lock)
            self._lock = None
            raise SuiteError(
                str(self.folder),
                "another aerial-pnp suite is writing in this folder; wait for it or "
                "choose another --out",
            ) from None
        try:
            self._load()
            self._fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | getattr(os, "O_CLOEXEC", 0))
        except BaseException:
            self.__exit__()
            raise
        return self

    def __exit__(self, *exc: object) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None
        if self._lock is not None:
            os.close(self._lock)  # closing releases the flock
            self._lock = None

    def _header(self) -> dict[str, Any]:
        body = {"format": JOURNAL_FORMAT, "identity": self.identity}
        return {**body, "sha256": checksum(body)}

    def _load(self) -> None:
        if not self.path.exists():
            atomic_write_text(self.path, canonical(self._header()) + "\n")
            return
        if not self.path.is_file():
            raise SuiteError(
                str(self.path), "is not a regular file; move it away or choose another --out"
            )
        data = self.path.read_bytes()
        lines = data.split(b"\n")
        tail = lines.pop()  # after the last newline: empty unless a write was cut short
        header = self._read_header(lines[0] if lines else tail)
        if tail and lines:
            self.notes.append(
                f"{self.path}: dropped an unfinished last line ({len(tail)} bytes, a run killed "
                "while writing it); that record is computed again"
            )
            with open(self.path, "r+b") as f:
                f.truncate(len(data) - len(tail))
                f.flush()
                os.fsync(f.fileno())
        if header != self.identity:
            raise SuiteError(
                str(self.path),
                "belongs to another suite ("
                + _identity_difference(header, self.identity)
                + "); use another --out, or remove the folder's journal.jsonl and results.json",
            )
        bad: list[str] = []
        for number, raw in enumerate(lines[1:], start=2):
            problem = self._read_record(raw)
            if problem:
                bad.append(f"line {number}: {problem}")
        if bad:
            aside = _aside(self.path)
            os.replace(self.path, aside)
            kept = self.records
            self.records = {}
            atomic_write_text(
                self.path,
                canonical(self._header())
                + "\n"
                + "".join(
                    canonical({"key": k, "record": r, "sha256": checksum({"key": k, "record": r})})
                    + "\n"
                    for k, r in kept.items()
                ),
            )
            self.records = kept
            self.notes.append(
                f"{self.path}: {len(bad)} corrupted line(s), not trusted ({'; '.join(bad[:3])}"
                f"{'; ...' if len(bad) > 3 else ''}): the file is kept as {aside.name}; the "
                f"{len(kept)} record(s) that verify are kept, the rest computed again"
            )

    def _read_header(self, raw: bytes) -> dict[str, Any]:
        where = str(self.path)
        try:
            head = json.loads(raw.decode("utf-8"))
        except (UnicodeDecodeError, ValueError):
            raise SuiteError(
                where,
                "is not a suite journal (its first line is not JSON); it is not read or "
                "replaced: move it away or choose another --out",
            ) from None
        if not isinstance(head, dict) or head.get("format") != JOURNAL_FORMAT:
            raise SuiteError(
                where,
                f"is not a suite journal (no {JOURNAL_FORMAT!r} header); it is not read or "
                "replaced: move it away or choose another --out",
            )
        body = {k: v for k, v in head.items() if k != "sha256"}
        if head.get("sha256") != checksum(body) or not isinstance(head.get("identity"), dict):
            raise SuiteError(
                where,
                "its header fails its checksum (corrupted): nothing in it is trusted; move it "
                "away (the suite then starts afresh) or choose another --out",
            )
        identity: dict[str, Any] = head["identity"]
        return identity

    def _read_record(self, raw: bytes) -> str | None:
        """Keep the record on line ``raw`` if it verifies; else say why not."""
        if not raw.strip():
            return "an empty line"
        try:
            line = json.loads(raw.decode("utf-8"))
        except (UnicodeDecodeError, ValueError) as e:
            return f"not JSON ({type(e).__name__})"
        if not (
            isinstance(line, dict)
            and isinstance(line.get("key"), str)
            and isinstance(line.get("record"), dict)
        ):
            return "not a record"
        if line.get("sha256") != checksum({"key": line["key"], "record": line["record"]}):
            return f"checksum mismatch for record {line['key']}"
        if line["record"].get("key") != line["key"]:
            return f"record {line['key']} holds another key"
        old = self.records.get(line["key"])
        if old is not None and old != line["record"]:
            return f"record {line['key']} appears twice with different content"
        self.records[line["key"]] = line["record"]
        return None

    # ---------------------------------------------------------------- writing
    def append(self, key: str, record: dict[str, Any]) -> None:
        """One line, written in one ``write`` and fsync'd: after this returns the record survives a
        crash."""
        line = (
            canonical(
                {"key": key, "record": record, "sha256": checksum({"key": key, "record": record})}
            )
            + "\n"
        ).encode("utf-8")
        assert self._fd is not None, "the journal is not open"
        view = memoryview(line)
        while view:
            view = view[os.write(self._fd, view) :]
        os.fsync(self._fd)
        self.records[key] = record


def check_results_file(folder: Path, identity: dict[str, Any], move: bool = True) -> str | None:
    """Refuse (``SuiteError``) a ``results.json`` in ``folder`` that is not ours or is another
    suite's; move ours aside when its checksum fails (unless ``move`` is False: a first look
    before anything is written). Returns a note for the user, or None."""
    path = Path(folder) / RESULTS_NAME
    if not path.exists():
        return None
    where = str(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError):
        data = None
    if not isinstance(data, dict) or data.get("format") != RESULTS_FORMAT:
        raise SuiteError(
            where,
            f"is not a suite results file ({RESULTS_FORMAT!r}); it is not replaced: move it away "
            "or choose another --out",
        )
    body = {k: v for k, v in data.items() if k != "sha256"}
    if data.get("sha256") != checksum(body):
        if not move:
            return None
        aside = _aside(path)
        os.replace(path, aside)
        return (
            f"{where}: fails its checksum (corrupted or edited), not trusted: kept as "
            f"{aside.name}, rewritten from the journal"
        )
    if data.get("identity") != identity:
        raise SuiteError(
            where,
            "belongs to another suite ("
            + _identity_difference(data.get("identity") or {}, identity)
            + "); use another --out",
        )
    return None


def write_results(folder: Path, content: dict[str, Any]) -> Path:
    """``results.json`` with its checksum, atomically."""
    body = {"format": RESULTS_FORMAT, **content}
    path = Path(folder) / RESULTS_NAME
    atomic_write_text(
        path, json.dumps({**body, "sha256": checksum(body)}, indent=1, allow_nan=False) + "\n"
    )
    return path
