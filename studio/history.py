"""The studio's undo history: bounded undo and redo stacks of states (the studio keeps
snapshots, a scene and its file). Re-exported by ``editing``."""

from __future__ import annotations

import threading
from typing import Generic, TypeVar

T = TypeVar("T")


class History(Generic[T]):
    """Undo/redo stacks of states (bounded; the studio keeps snapshots: a scene and its file). A
    drag counts as one step: the caller pushes the state from before the gesture once, at its
    start."""

    def __init__(self, limit: int = 200):
        self._undo: list[T] = []
        self._redo: list[T] = []
        self._limit = limit
        self._lock = threading.Lock()

    def push(self, before: T) -> None:
        with self._lock:
            if self._undo and self._undo[-1] == before:
                return
            self._undo.append(before)
            del self._undo[: -self._limit]
            self._redo.clear()

    def undo(self, current: T) -> T | None:
        with self._lock:
            if not self._undo:
                return None
            self._redo.append(current)
            return self._undo.pop()

    def redo(self, current: T) -> T | None:
        with self._lock:
            if not self._redo:
                return None
            self._undo.append(current)
            return self._redo.pop()

    @property
    def can_undo(self) -> bool:
        return bool(self._undo)

    @property
    def can_redo(self) -> bool:
        return bool(self._redo)
