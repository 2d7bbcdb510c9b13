"""The planning service of the studio: scenes in, plans out, latest wins.

``Planning.submit`` hands a scene to a ``worker.LatestWorker``, whose threads plan it with
``planner_core.pipeline.plan`` in a child process (``worker.PlannerProcess``; one per thread,
``worker.PlannerPool``, with ``planners`` above 1) or from the plan cache, and pass each result
to ``on_result`` (the renderer). ``Plans`` is what the renderer made of the results: the latest
plan, the last good one, the no-avoidance comparison.
"""

from __future__ import annotations

import collections
import json
import threading
from dataclasses import dataclass
from typing import Callable

from planner_core.pipeline import plan as plan_scene
from planner_core.plan import Plan
from planner_core.scene import Scene, scene_to_dict

from .worker import LatestWorker, PlannerPool, PlannerProcess, Result

PLAN_CACHE_SIZE = 64
"""Plans kept by scene (about 1 MB each; the final states of edits, not a drag's intermediate
states): undo and redo show the very plan of the restored scene."""

Planner = Callable[..., Plan]
"""``planner(scene, avoidance=True) -> Plan``, like ``planner_core.pipeline.plan``."""


@dataclass(frozen=True)
class PlanOutcome:
    plan: Plan
    no_avoidance: Plan | None  # the same scene planned without the collision loop, when asked for


@dataclass(frozen=True)
class PlanJob:
    """What the worker plans: the scene, whether to plan the no-avoidance comparison too, whether
    to skip the cache (Replan) and whether to keep the plan in it (not a drag's intermediate
    state)."""

    scene: Scene
    no_avoidance: bool
    force: bool
    keep: bool
    recorded: Plan | None = None
    """A plan read from a file (``studio.recorded``): delivered as it is, never planned."""
    opened: bool = False
    """The first plan of another document (an Open, a New, a recorded plan, an undo back across
    one): the ghost and the change line start afresh rather than compare two scenes."""


PlanResult = Result[PlanJob, PlanOutcome]


def scene_key(scene: Scene) -> str:
    return json.dumps(scene_to_dict(scene), sort_keys=True)


class Planning:
    """``planner`` defaults to ``planner_core.pipeline.plan`` (the command line's entry point), run
    in a child process unless ``in_process``; ``planners`` child processes plan at once (a new
    scene starts as soon as one is free). ``start(on_result)`` starts the worker."""

    def __init__(self, planner: Planner | None = None, in_process: bool = False, planners: int = 1):
        if planners < 1:
            raise ValueError(f"planners must be at least 1, not {planners}")
        self._planner = planner
        self._use_process = planner is None and not in_process
        self._planners = planners if self._use_process else 1
        self._process: PlannerProcess | PlannerPool | None = None
        self._cache: collections.OrderedDict[tuple[str, bool], PlanOutcome] = (
            collections.OrderedDict()
        )
        self._cache_lock = threading.Lock()
        self.worker: LatestWorker[PlanJob, PlanOutcome] | None = None

    def start(self, on_result: Callable[[PlanResult], None]) -> None:
        if self._planner is None:
            if self._use_process:
                n = self._planners
                self._process = PlannerPool(n) if n > 1 else PlannerProcess()
                self._planner = self._process
            else:
                self._planner = plan_scene
        self.worker = LatestWorker(self._plan, on_result, threads=self._planners)

    @property
    def child_pid(self) -> int | None:
        """The process id of the (first) planning process now (None when planning in this
        process)."""
        return self._process.pid if self._process is not None else None

    def stop(self) -> None:
        if self.worker is not None:
            self.worker.stop()
        if self._process is not None:
            self._process.close()

    @property
    def generation(self) -> int:
        """The newest generation submitted (0 before the first)."""
        return self.worker.generation if self.worker is not None else 0

    def submit(
        self,
        scene: Scene,
        no_avoidance: bool,
        submitted: float | None = None,
        force: bool = False,
        **meta,
    ) -> int:
        """Plan ``scene`` (latest wins). ``force``: never from the plan cache. Plans of a drag's
        intermediate states (``phase="update"``) are not kept in the cache, and the no-avoidance
        comparison waits for the drag's end: it is a second whole plan (40 to 50 ms on example
        1), and while dragging the page is better served by twice the plans of the scene itself
        (its layer is empty meanwhile, never a comparison of an earlier state)."""
        assert self.worker is not None, "start() first"
        phase = meta.get("phase")
        compare = bool(no_avoidance) and phase != "update"
        job = PlanJob(scene, compare, force, phase != "update", opened=phase == "open")
        return self.worker.submit(job, submitted=submitted, **meta)

    def show(self, recorded: Plan, no_avoidance: bool = False, **meta) -> int:
        """Deliver ``recorded`` (a plan read from a file, on its scene) as the newest result, by
        the way every plan takes (latest wins: an edit after it replaces it); ``no_avoidance``:
        with its scene planned without the collision loop, the only planning done."""
        assert self.worker is not None, "start() first"
        job = PlanJob(recorded.scene, bool(no_avoidance), False, True, recorded, opened=True)
        return self.worker.submit(job, **meta)

    def _plan(self, job: PlanJob) -> PlanOutcome:  # the worker thread
        if job.recorded is not None:
            assert self._planner is not None
            compare = job.no_avoidance and job.recorded.base is not None
            return PlanOutcome(
                job.recorded, self._planner(job.scene, avoidance=False) if compare else None
            )
        key = (scene_key(job.scene), job.no_avoidance)
        if not job.force:
            with self._cache_lock:
                hit = self._cache.get(key)
                if hit is not None:
                    self._cache.move_to_end(key)
                    return hit
        assert self._planner is not None
        p = self._planner(job.scene)
        na = None
        if job.no_avoidance and p.base is not None:
            na = self._planner(job.scene, avoidance=False)
        out = PlanOutcome(p, na)
        if not job.keep:  # an intermediate state of a drag: undo never comes back to it
            return out
        with self._cache_lock:
            self._cache[key] = out
            while len(self._cache) > PLAN_CACHE_SIZE:
                self._cache.popitem(last=False)
        return out


def _job(result: PlanResult) -> object:
    return getattr(getattr(result, "job", None), "payload", None)


def _final(result: PlanResult) -> bool:
    """Whether ``result`` is of an edit's final state (not a drag's intermediate one)."""
    return bool(getattr(_job(result), "keep", True))


def _opened(result: PlanResult) -> bool:
    """Whether ``result`` is the first plan of another document (``PlanJob.opened``)."""
    return bool(getattr(_job(result), "opened", False))


class Plans:
    """The plans drawn so far (written by the render thread, read by anyone)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self.latest: Plan | None = None  # latest plan delivered (ok or failed)
        self.good: Plan | None = None  # latest ok plan
        self.no_avoidance: Plan | None = None
        self.error: str | None = None  # the planner raised (the message), until the next plan
        self.counter = 0  # number of plans drawn
        self.previous: Plan | None = None  # the ok plan shown before ``good`` (the ghost)
        self._settled: Plan | None = None  # the last ok plan of an edit's final state

    def take(self, result: PlanResult) -> None:
        with self._lock:
            if result.error is not None or result.value is None:
                self.error = result.error
            else:
                self.error = None
                p = result.value.plan
                self.latest = p
                if p.ok:
                    self.good = p
                    self._settle(p, _final(result), _opened(result))
                self.no_avoidance = result.value.no_avoidance
            self.counter += 1

    def _settle(self, p: Plan, final: bool, opened: bool = False) -> None:
        """``previous`` is the ok plan of the last edit's final state before ``p``: during a drag
        (``final`` False) it stays the plan from before the drag began; the same plan drawn again
        (from the cache) changes nothing; the first plan of another document (``opened``) has
        none."""
        if opened:
            self.previous, self._settled = None, p
            return
        if p is self._settled:
            return
        if self._settled is not None:
            self.previous = self._settled
        if final:
            self._settled = p

    def shown(self) -> Plan | None:
        """The plan on screen: the latest one, or the last good one when the latest failed."""
        with self._lock:
            return self._shown()

    def _shown(self) -> Plan | None:
        if self.latest is not None and not self.latest.ok and self.good is not None:
            return self.good
        return self.latest

    def snapshot(self) -> tuple[Plan | None, Plan | None, str | None, int, Plan | None]:
        """``(latest, shown, error, counter, no_avoidance)`` at one instant."""
        with self._lock:
            return self.latest, self._shown(), self.error, self.counter, self.no_avoidance

    def exported(self) -> Plan | None:
        """The plan the Export folder writes: the one on screen, or the latest one when it failed
        (and has samples)."""
        p = self.latest
        return p if p is not None and p.samples is not None else self.shown()
