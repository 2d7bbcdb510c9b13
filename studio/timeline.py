"""The timeline: the current time of the shown plan, play/pause, playback speed, the phase
(flying, reaching, gripping, retracting) at a time, and which collision model the verifier uses
then. Pure functions of a ``Plan`` plus a small clock object; the studio's player thread calls
``Timeline.tick``.

The phase follows the arm (``[t_B, t_retracted]``); the collision model follows the wider
near-task window ``[t_approach, t_depart]`` of each manipulation (the base flies its straight
tube in and out): outside every window the robot is the flying sphere, inside it is its real
shape (rotor disk and shape polyhedron), as in ``planner_core.verify``."""

from __future__ import annotations

import threading
import time

import numpy as np

from planner_core.plan import Plan

NEAR_TASK_PHASES = frozenset({"reaching", "gripping", "retracting", "approaching", "departing"})
"""Sample phase labels the verifier checks with the real shape (``planner_core.verify``)."""
TIME_TOL = 1e-9
"""Tolerance on the ends of the near-task windows [s], the verifier's."""
SPEEDS = ("0.25", "0.5", "1", "2", "4", "8")


def sample_index(plan: Plan | None, t: float) -> int | None:
    """Index of the plan sample at or just before ``t`` [s]; None without samples."""
    s = getattr(plan, "samples", None)
    if s is None or len(s.t) == 0:
        return None
    i = int(np.searchsorted(s.t, t, side="right")) - 1
    return min(max(i, 0), len(s.t) - 1)


def phase_at(plan: Plan | None, t: float) -> str:
    """The phase at ``t`` [s]: from the samples when the plan has them, else from the
    manipulations' time windows (reach ``[t_B, t_G)``, grip, retract ``(.., t_retracted]``)."""
    if plan is None:
        return "flying"
    i = sample_index(plan, t)
    s = plan.samples
    if i is not None and s is not None and s.phase and len(s.phase) == len(s.t):
        return str(s.phase[i])
    for m in getattr(plan, "manipulations", ()):
        if m.t_B <= t < m.t_G:
            return "reaching"
        if m.t_G <= t <= m.t_G + m.t_grip:
            return "gripping"
        if m.t_G + m.t_grip < t <= m.t_retracted:
            return "retracting"
    return "flying"


def near_task_window(m) -> tuple[float, float]:
    """``[t_approach, t_depart]`` [s] of a manipulation; ``t_B`` and ``t_retracted`` stand in for a
    missing time, and the window is never shorter than the arm's (the verifier's rule)."""
    t0, t1 = getattr(m, "t_approach", None), getattr(m, "t_depart", None)
    return (
        m.t_B if t0 is None else min(float(t0), m.t_B),
        m.t_retracted if t1 is None else max(float(t1), m.t_retracted),
    )


def model_time(plan: Plan, t: float) -> float:
    """The time [s] whose robot is drawn at ``t``: the sample at or before it, else ``t``."""
    i = sample_index(plan, t)
    return float(plan.samples.t[i]) if i is not None and plan.samples is not None else float(t)


def near_task_at(plan: Plan | None, t: float):
    """The manipulation whose near-task window holds the drawn sample at ``t`` [s] (the first one,
    as the verifier assigns them), or None while flying."""
    if plan is None:
        return None
    ts = model_time(plan, t)
    for m in getattr(plan, "manipulations", ()):
        t0, t1 = near_task_window(m)
        if t0 - TIME_TOL <= ts <= t1 + TIME_TOL:
            return m
    return None


def model_at(plan: Plan | None, t: float) -> str:
    """``"shape"`` (rotor disk and shape polyhedron) when the drawn sample at ``t`` [s] is near a
    task (its window, or a near-task phase label), else ``"sphere"``."""
    if plan is None:
        return "sphere"
    if near_task_at(plan, t) is not None:
        return "shape"
    i = sample_index(plan, t)
    s = getattr(plan, "samples", None)
    if (
        i is not None
        and s is not None
        and s.phase
        and len(s.phase) == len(s.t)
        and s.phase[i] in NEAR_TASK_PHASES
    ):
        return "shape"
    return "sphere"


def duration_of(plan: Plan | None) -> float:
    if plan is None:
        return 0.0
    s = getattr(plan, "samples", None)
    if s is not None and len(s.t):
        return float(s.t[-1])
    return float(plan.duration) if getattr(plan, "base", None) is not None else 0.0


class Timeline:
    """Time ``t`` [s] in ``[0, duration]``, playing or paused, at ``speed`` times real time."""

    def __init__(self, duration: float = 0.0):
        self._lock = threading.Lock()
        self.duration = max(0.0, float(duration))
        self.t = 0.0
        self.playing = False
        self.speed = 1.0
        self.loop = True
        self._last = time.monotonic()

    def set_duration(self, duration: float) -> None:
        with self._lock:
            self.duration = max(0.0, float(duration))
            self.t = min(self.t, self.duration)

    def seek(self, t: float) -> float:
        with self._lock:
            self.t = float(min(max(t, 0.0), self.duration))
            return self.t

    def play(self) -> None:
        with self._lock:
            if self.duration > 0 and self.t >= self.duration:
                self.t = 0.0
            self.playing = True
            self._last = time.monotonic()

    def pause(self) -> None:
        with self._lock:
            self.playing = False

    def tick(self, now: float | None = None) -> bool:
        """Advance by the wall time since the last tick times ``speed``; True if ``t`` changed."""
        now = time.monotonic() if now is None else now
        with self._lock:
            dt, self._last = now - self._last, now
            if not self.playing or self.duration <= 0:
                return False
            t = self.t + dt * self.speed
            if t > self.duration:
                if self.loop:
                    t = t % self.duration
                else:
                    t, self.playing = self.duration, False
            self.t = t
            return True
