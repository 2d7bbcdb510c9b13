"""Piecewise Bezier trajectories in time (paper Sec. II-C, IV): the shape every planned curve
has.

Segment ``k`` covers ``[t_k, t_{k+1}]`` with duration ``s_k``; its position is
``p(t) = sum_i c_{k,i} b_{i,n}(tau)``, ``tau = (t - t_k) / s_k``, control points in metres.
A time derivative of order ``r`` is the tau-derivative divided by ``s_k^r``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import bezier


@dataclass(frozen=True)
class PiecewiseBezier:
    knots: NDArray[np.float64]
    """Segment boundary times, shape (K+1,), increasing [s]."""
    ctrl: NDArray[np.float64]
    """Control points, shape (K, n+1, 3) [m]."""
    _derivatives: dict[int, NDArray[np.float64]] = field(
        default_factory=dict, init=False, repr=False, compare=False
    )
    """The derivatives' control points by order, made on first use (``_derivative_ctrl``): the
    curve never changes, so neither do they."""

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

    def _derivative_ctrl(self, order: int) -> NDArray[np.float64]:
        """Control points of every segment's ``order``-th time derivative, (K, n - order + 1, 3),
        read-only: computed once per curve and order (every evaluation reads them)."""
        if not order:
            return self.ctrl
        c = self._derivatives.get(order)
        if c is None:
            D = bezier.derivative_matrix(self.degree, order)
            c = np.einsum("ij,kjd->kid", D, self.ctrl) / (self.durations**order)[:, None, None]
            c.setflags(write=False)
            self._derivatives[order] = c  # two threads at once store the same values
        return c

    def evaluate(self, t: ArrayLike, order: int = 0) -> NDArray[np.float64]:
        """Position (order 0) or its ``order``-th time derivative at times ``t``, shape (m, 3)."""
        return self.evaluate_many(t, (order,))[0]

    def evaluate_many(
        self, t: ArrayLike, orders: Sequence[int] = (0, 1, 2)
    ) -> list[NDArray[np.float64]]:
        """``[evaluate(t, r) for r in orders]``, each as one vectorised pass over all times (no loop
        over the segments: the plan samples thousands of times, the arm's search single ones). The
        powers of tau are computed once for every order (``bezier.bernstein_powers``) and, for times
        in order, each segment's control points repeated over its run of samples rather than
        gathered: the same values as a basis and a gather per order, bit for bit."""
        t = np.atleast_1d(np.asarray(t, float))
        n = self.degree
        seg = self.segment_of(t)
        tau = np.clip((t - self.knots[seg]) / self.durations[seg], 0.0, 1.0)
        top = max((n - r for r in orders if r <= n), default=0)
        powers = bezier.bernstein_powers(top, tau)  # once for every order
        spread = _spreader(seg, len(self.knots) - 1)
        outs = []
        for r in orders:
            if r > n:
                outs.append(np.zeros((t.size, 3)))
                continue
            B = bezier.bernstein_of_powers(n - r, powers)
            outs.append(np.einsum("mi,mid->md", B, spread(self._derivative_ctrl(r))))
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


def _spreader(
    seg: NDArray[np.intp], k: int
) -> Callable[[NDArray[np.float64]], NDArray[np.float64]]:
    """``x -> x[seg]`` for per-segment arrays ``x`` (k, ...) and the segments ``seg`` (m,) of the
    times: when ``seg`` does not decrease (times in order) each segment's row is repeated over its
    run of samples (``np.repeat``, about half the time of a gather), otherwise gathered."""
    if len(seg) < 2 or bool((seg[1:] >= seg[:-1]).all()):
        counts = np.bincount(seg, minlength=k)
        return lambda x: np.repeat(x, counts, axis=0)
    return lambda x: x[seg]


def evaluate_pieces(
    curves: Sequence[PiecewiseBezier],
    owner: NDArray[np.intp],
    t: ArrayLike,
    orders: Sequence[int] = (0, 1, 2),
) -> list[NDArray[np.float64]]:
    """``curves[owner[i]].evaluate(t[i], r)`` at every time ``t[i]`` (m,) [s] for each order ``r``,
    each (m, 3): curves of one degree in one pass (one basis and one product per order for all of
    them, not one per curve; the arm's pieces of a plan). Every value is the one its own curve's
    ``evaluate_many`` gives, bit for bit (the same segment, tau and products per sample). Curves
    of different degrees are evaluated one by one."""
    t = np.atleast_1d(np.asarray(t, float))
    owner = np.asarray(owner, dtype=np.intp).reshape(-1)
    if len(owner) != len(t) or (len(t) and not 0 <= owner.min() <= owner.max() < len(curves)):
        raise ValueError(
            f"evaluate_pieces: {len(t)} times need as many owners in [0, {len(curves)})"
        )
    if len({c.degree for c in curves}) > 1:
        return _evaluate_one_by_one(curves, owner, t, orders)
    n = curves[0].degree if curves else 0
    seg, tau = np.zeros(len(t), dtype=np.intp), np.zeros(len(t))
    offset = 0
    for i, c in enumerate(curves):
        mine = owner == i
        s = c.segment_of(t[mine])
        tau[mine] = np.clip((t[mine] - c.knots[s]) / c.durations[s], 0.0, 1.0)
        seg[mine] = s + offset
        offset += len(c.knots) - 1
    powers = bezier.bernstein_powers(max((n - r for r in orders if r <= n), default=0), tau)
    outs = []
    for r in orders:
        if r > n:
            outs.append(np.zeros((t.size, 3)))
            continue
        ctrl = np.concatenate([c._derivative_ctrl(r) for c in curves])
        B = bezier.bernstein_of_powers(n - r, powers)
        outs.append(np.einsum("mi,mid->md", B, ctrl[seg]))
    return outs


def _evaluate_one_by_one(
    curves: Sequence[PiecewiseBezier],
    owner: NDArray[np.intp],
    t: NDArray[np.float64],
    orders: Sequence[int],
) -> list[NDArray[np.float64]]:
    """``evaluate_pieces`` a curve at a time (``evaluate_many`` on each curve's own times)."""
    outs = [np.zeros((t.size, 3)) for _ in orders]
    for i, c in enumerate(curves):
        mine = owner == i
        for out, values in zip(outs, c.evaluate_many(t[mine], orders)):
            out[mine] = values
    return outs
