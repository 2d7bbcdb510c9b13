"""The timeline: the current time of the shown plan, play/pause, playback speed, and the phase
(flying, reaching, gripping, retracting) at a time. Pure functions of a ``Plan`` plus a small
clock object; the studio's player thread calls ``Timeline.tick``."""

from __future__ import annotations

import threading
import time

import numpy as np

PHASES = ("flying", "reaching", "gripping", "retracting")
SPEEDS = ("0.25", "0.5", "1", "2", "4", "8")


def sample_index(plan, t: float) -> int | None:
    """Index of the plan sample at or just before ``t`` [s]; None without samples."""
    s = getattr(plan, "samples", None)
    if s is None or len(s.t) == 0:
        return None
    i = int(np.searchsorted(s.t, t, side="right")) - 1
    return min(max(i, 0), len(s.t) - 1)


def phase_at(plan, t: float) -> str:
    """The phase at ``t`` [s]: from the samples when the plan has them, else from the
    manipulations' time windows (reach ``[t_B, t_G)``, grip, retract ``(.., t_retracted]``)."""
    if plan is None:
        return "flying"
    i = sample_index(plan, t)
    s = plan.samples
    if i is not None and s.phase and len(s.phase) == len(s.t):
        return str(s.phase[i])
    for m in getattr(plan, "manipulations", ()):
        if m.t_B <= t < m.t_G:
            return "reaching"
        if m.t_G <= t <= m.t_G + m.t_grip:
            return "gripping"
        if m.t_G + m.t_grip < t <= m.t_retracted:
            return "retracting"
    return "flying"


def duration_of(plan) -> float:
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
