"""Incremental replanning: an exact memo of the per-leg and per-task results of ``pipeline.plan``.

An edit in the studio (a task dragged, an undo, the no-avoidance comparison of the same scene, the
base-helps step trying other grasps for one task) changes the inputs of some legs and tasks and
not others. ``PlanCache`` keeps, for each leg, its A* path, its corridor cells and its base
trajectory, and for each task phase (reach, retract) its end-effector result, each under a key
made of exactly the inputs that stage reads (arrays by their bytes, numbers to the last bit, the
parameters whole). A hit returns what a plan from scratch would compute, bit for bit; the
pipeline goes through the same code with or without a cache (``tests/test_plan_cache.py`` compares
plans field by field over random edit sequences).

What a key holds, stage by stage (``pipeline`` builds them):

- ``path``: the free-space mask the A* runs on (its digest), the grid's geometry, the leg's two
  ends, their labels (they appear in messages) and the robot radius quoted;
- ``corridor``: the leg's path, the obstacle face points (digest), the room, the radii, the local
  box;
- ``leg``: the leg as given to ``base_trajectory.solve_leg`` (ends, cells, polyline, minimum
  durations, via points) and the parameters; the leg is solved from ``t = 0`` and shifted to its
  start, so a leg flown later than before is still a hit;
- ``arm``: the base curve's segments and the yaw pieces that meet the phase's window, the
  manipulation's times, pose and approach sweeps, the local obstacles, the parameters and the
  revised workspace.

Only results are kept; a stage that raises is not. Entries are evicted least recently used, at
most ``max_entries`` per stage, so memory stays bounded over any number of edits.
"""

from __future__ import annotations

import hashlib
import struct
from collections import OrderedDict
from dataclasses import dataclass, field
from typing import Any, Callable, TypeVar

import numpy as np

T = TypeVar("T")

CACHED_STAGES = ("path", "corridor", "leg", "arm")


def _feed(h: hashlib.blake2b, x: Any) -> None:
    """Feed ``x`` into the hash ``h`` unambiguously (type tags and lengths before contents)."""
    if isinstance(x, np.ndarray):
        a = np.ascontiguousarray(x)
        h.update(b"A" + str(a.dtype).encode() + str(a.shape).encode())
        h.update(a.tobytes() if a.dtype != object else repr(a.tolist()).encode())
    elif isinstance(x, bool) or x is None:
        h.update(b"B" + repr(x).encode())
    elif isinstance(x, int):
        h.update(b"I" + str(x).encode() + b";")
    elif isinstance(x, float):
        h.update(b"F" + struct.pack("<d", x))
    elif isinstance(x, str):
        b = x.encode("utf-8", "surrogatepass")
        h.update(b"S" + str(len(b)).encode() + b":" + b)
    elif isinstance(x, bytes):
        h.update(b"Y" + str(len(x)).encode() + b":" + x)
    elif isinstance(x, (tuple, list)):
        h.update(b"T" + str(len(x)).encode() + b"(")
        for y in x:
            _feed(h, y)
        h.update(b")")
    elif isinstance(x, dict):
        h.update(b"D" + str(len(x)).encode() + b"{")
        for k in sorted(x, key=repr):
            _feed(h, k)
            _feed(h, x[k])
        h.update(b"}")
    elif hasattr(x, "model_dump_json"):  # pydantic models: Params, Obstacle
        _feed(h, type(x).__name__)
        _feed(h, x.model_dump_json())
    elif isinstance(x, (np.floating, np.integer, np.bool_)):
        _feed(h, x.item())
    else:
        raise TypeError(f"plan_cache.digest: no exact encoding for {type(x).__name__}")


def digest(*parts: Any) -> bytes:
    """A 32-byte digest of ``parts``: equal digests mean equal inputs (BLAKE2b)."""
    h = hashlib.blake2b(digest_size=32)
    _feed(h, parts)
    return h.digest()


@dataclass
class PlanCache:
    """Per-stage memo (see the module docstring). ``max_entries = 0`` keeps nothing: every call
    computes, which is how ``pipeline.plan`` runs without a cache."""

    max_entries: int = 64
    hits: dict[str, int] = field(default_factory=lambda: dict.fromkeys(CACHED_STAGES, 0))
    misses: dict[str, int] = field(default_factory=lambda: dict.fromkeys(CACHED_STAGES, 0))
    _store: dict[str, OrderedDict[bytes, Any]] = field(
        default_factory=lambda: {s: OrderedDict() for s in CACHED_STAGES}
    )

    def get(self, stage: str, key: bytes, compute: Callable[[], T]) -> T:
        """The result stored under ``key`` for ``stage``, else ``compute()`` (stored when it
        returns)."""
        store = self._store[stage]
        if key in store:
            store.move_to_end(key)
            self.hits[stage] += 1
            hit: T = store[key]  # stored by ``compute`` of the same stage and key
            return hit
        self.misses[stage] += 1
        value = compute()
        if self.max_entries > 0:
            store[key] = value
            while len(store) > self.max_entries:
                store.popitem(last=False)
        return value

    def __len__(self) -> int:
        return sum(len(s) for s in self._store.values())

    def stats(self) -> dict[str, dict[str, int]]:
        """Hits, misses and entries per stage."""
        return {
            s: {"hits": self.hits[s], "misses": self.misses[s], "entries": len(self._store[s])}
            for s in CACHED_STAGES
        }


NO_CACHE = PlanCache(max_entries=0)
"""A cache that keeps nothing (its counters still count)."""


def frozen(a: np.ndarray) -> np.ndarray:
    """A read-only copy of ``a``: cached arrays are shared between plans."""
    a = np.array(a, copy=True)
    a.setflags(write=False)
    return a
