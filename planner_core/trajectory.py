"""Piecewise Bezier trajectories in time (paper Sec. II-C, IV): the shape every planned curve
has.

Segment ``k`` covers ``[t_k, t_{k+1}]`` with duration ``s_k``; its position is
``p(t) = sum_i c_{k,i} b_{i,n}(tau)``, ``tau = (t - t_k) / s_k``, control points in metres.
A time derivative of order ``r`` is the tau-derivative divided by ``s_k^r``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import bezier


@dataclass(frozen=True)
class PiecewiseBezier:
    knots: NDArray[np.float64]
    """Segment boundary times, shape (K+1,), increasing [s]."""
    ctrl: NDArray[np.float64]
    """Control points, shape (K, n+1, 3) [m]."""

    def __post_init__(self) -> None:
        knots = np.asarray(self.knots, float)
        ctrl = np.asarray(self.ctrl, float)
        if ctrl.ndim != 3 or ctrl.shape[0] != knots.shape[0] - 1:
            raise ValueError(
                f"PiecewiseBezier: {ctrl.shape} control points for {knots.shape[0]} knots"
            )
        if np.any(np.diff(knots) <= 0):
            raise ValueError("PiecewiseBezier: knots must increase strictly")
        knots.setflags(write=False)
        ctrl.setflags(write=False)
        object.__setattr__(self, "knots", knots)
        object.__setattr__(self, "ctrl", ctrl)

    @property
    def degree(self) -> int:
        return int(self.ctrl.shape[1]) - 1

    @property
    def t_start(self) -> float:
        return float(self.knots[0])

    @property
    def t_end(self) -> float:
        return float(self.knots[-1])

    @property
    def durations(self) -> NDArray[np.float64]:
        return np.diff(self.knots)

    def segment_of(self, t: ArrayLike) -> NDArray[np.intp]:
        """Index of the segment holding each time (clamped to the ends)."""
        k = np.searchsorted(self.knots, np.asarray(t, float), side="right") - 1
        seg: NDArray[np.intp] = np.clip(k, 0, len(self.knots) - 2)
        return seg

    def evaluate(self, t: ArrayLike, order: int = 0) -> NDArray[np.float64]:
        """Position (order 0) or its ``order``-th time derivative at times ``t``, shape (m, 3)."""
        t = np.atleast_1d(np.asarray(t, float))
        n = self.degree
        out = np.zeros((t.size, 3))
        if order > n:
            return out
        seg = self.segment_of(t)
        s = self.durations
        D = bezier.derivative_matrix(n, order) if order else None
        for k in np.unique(seg):
            m = seg == k
            tau = np.clip((t[m] - self.knots[k]) / s[k], 0.0, 1.0)
            c = self.ctrl[k] if D is None else (D @ self.ctrl[k]) / s[k] ** order
            out[m] = bezier.bernstein(c.shape[0] - 1, tau) @ c
        return out

    def evaluate_many(
        self, t: ArrayLike, orders: Sequence[int] = (0, 1, 2)
    ) -> list[NDArray[np.float64]]:
        """``[evaluate(t, r) for r in orders]`` with one pass over the segments (the plan samples
        position, velocity and acceleration at thousands of times)."""
        t = np.atleast_1d(np.asarray(t, float))
        n = self.degree
        outs = [np.zeros((t.size, 3)) for _ in orders]
        seg = self.segment_of(t)
        s = self.durations
        mats = [bezier.derivative_matrix(n, r) if 0 < r <= n else None for r in orders]
        order_idx = np.argsort(seg, kind="stable")
        bounds = np.searchsorted(seg[order_idx], np.arange(len(s) + 1))
        for k in range(len(s)):
            idx = order_idx[bounds[k] : bounds[k + 1]]
            if idx.size == 0:
                continue
            tau = np.clip((t[idx] - self.knots[k]) / s[k], 0.0, 1.0)
            for out, r, D in zip(outs, orders, mats):
                if r > n:
                    continue
                c = self.ctrl[k] if D is None else (D @ self.ctrl[k]) / s[k] ** r
                out[idx] = bezier.bernstein(c.shape[0] - 1, tau) @ c
        return outs

    def shifted(self, dt: float) -> "PiecewiseBezier":
        """The same curve ``dt`` [s] later (knots ``+ dt``, control points shared)."""
        return PiecewiseBezier(self.knots + float(dt), self.ctrl)

    @staticmethod
    def concatenate(parts: list["PiecewiseBezier"]) -> "PiecewiseBezier":
        """Join trajectories that follow each other in time (each starts where the last ends)."""
        for a, b in zip(parts, parts[1:]):
            if abs(a.t_end - b.t_start) > 1e-9:
                raise ValueError(f"concatenate: gap between {a.t_end} and {b.t_start}")
        knots = np.concatenate([parts[0].knots] + [p.knots[1:] for p in parts[1:]])
        return PiecewiseBezier(knots, np.concatenate([p.ctrl for p in parts]))

    @staticmethod
    def hold(p: ArrayLike, t0: float, t1: float, degree: int) -> "PiecewiseBezier":
        """A segment that stays at ``p`` over ``[t0, t1]``."""
        return PiecewiseBezier(
            np.array([t0, t1]), np.tile(np.asarray(p, float), (1, degree + 1, 1))
        )
