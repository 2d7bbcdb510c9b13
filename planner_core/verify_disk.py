"""The verifier's distances of the rotor disk to box obstacles.

Part of the independent verifier (``verify.py``), and like it sharing no code with the planner's
stages (corridor, trajectories, collision loop): the disk is posed here again from the plan's
samples and measured against the boxes of ``verify_distance`` in numpy and python-fcl.

The rotor disk is a solid cylinder of radius ``r`` (``r_S``) and half thickness ``ht`` centred on
the base, its axis the thrust direction. Its signed distance to a box (negative = penetration) is
found in stages, each pruning with bounds ``L <= signed distance <= U``; ``best`` is the smallest
``U`` known so far over the near-task samples (a run of equal disks, as in a hover, is computed
once), in each box's frame:

D1. every (sample, obstacle) pair the broad phase keeps, numpy: ``U`` = signed distance of the
    disk's centre and of its closest point to the box's centre; ``L`` = the largest of the
    centre's distance minus ``sqrt(r_S^2 + (thickness/2)^2)``, the gap between the disk's exact
    bounding box in the box frame (half width ``r_S sqrt(1 - n_k^2) + (thickness/2) |n_k|`` along
    box axis ``k``, for the disk axis ``n``; tighter than the world bounding boxes for a yawed box)
    and the box, and the gap along ``n``;
D2. the pairs with ``L < max(best, -tol)``: alternating projections (the box's closest point to a
    disk point, then the disk's closest point to that, the disk being a circle times a segment):
    ``U`` = signed distance of each disk point and of the disk's support point towards the box,
    ``L`` = the gap along the line between the two closest points, which becomes the distance as
    they converge; bounds closer than ``DISK_EXACT_TOL`` settle the pair;
D3. python-fcl (``fcl.Cylinder`` posed by ``disk_rotation``, along its local z, against
    ``fcl.Box``), in batches of increasing ``L`` while ``L < best``, then for every pair still
    undecided with ``L < -tol <= U``: ``fcl.collide`` decides contact where the bounds leave it
    open, the signed distance (GJK / EPA) is clamped into ``[L, U]``, and its closest point starts
    more alternating projections that tighten ``[L, U]`` (fcl's GJK on a cylinder stopped up to
    1.5e-4 m off in trials; so bounded, distances agree with an independent optimisation to 1e-7 m
    and penetration depths to 1e-6 m).
"""

from __future__ import annotations

import math
from typing import Sequence

import fcl
import numpy as np

from planner_core.verify_distance import Boxes, box_sdf

DISK_EXACT_TOL = 1e-10
"""Bounds of a rotor disk's distance this close together [m] settle it without fcl."""
DISK_ITERATIONS = 8
"""Alternating projections between a rotor disk and a box, for the pairs that may matter."""
FCL_BATCH = 8
"""Rotor-disk pairs settled by fcl per round of the branch and bound."""


def disk_rotation(axis: np.ndarray) -> np.ndarray:
    """A rotation (3, 3) whose third column is the unit ``axis`` (3,): the smallest turn from
    ``e_z`` to it. fcl's ``Cylinder`` lies along its local z, so ``fcl.Transform(disk_rotation(n),
    p)`` poses a rotor disk about ``p`` normal to ``n``."""
    x, y, z = (float(v) for v in axis)
    if z <= -1.0 + 1e-12:
        return np.diag([1.0, -1.0, -1.0])
    k = 1.0 / (1.0 + z)
    return np.array(
        [[1.0 - k * x * x, -k * x * y, x], [-k * x * y, 1.0 - k * y * y, y], [-x, -y, z]]
    )


# Rotor disks against boxes, in each box's frame (the box centred at 0, half edges ``H``). Points
# and axes are triples of arrays (x, y, z components) that broadcast together: ``lc`` the disk's
# centre (the base), ``nb`` its unit axis, ``r`` its radius, ``ht`` its half thickness.
_Triple = Sequence[np.ndarray]
"""The x, y and z components of points or axes, arrays that broadcast together."""


def disk_half_width(cn: np.ndarray, r: float, ht: float) -> np.ndarray:
    """Half width [m] of a disk's projection onto a unit axis at cosine ``cn`` with its axis."""
    width: np.ndarray = r * np.sqrt(np.maximum(1.0 - cn * cn, 0.0)) + ht * np.abs(cn)
    return width


def _local_sdf(x: _Triple, H: _Triple) -> np.ndarray:
    """Signed distance [m] of the points ``x`` to the boxes."""
    return box_sdf(x[0], x[1], x[2], 1.0, 0.0, H[0], H[1], H[2])


def _disk_gap(lc: _Triple, nb: _Triple, H: _Triple, u: _Triple, r: float, ht: float) -> np.ndarray:
    """Gap [m] between the projections of disk and box onto the unit axis ``u`` (negative: their
    overlap): a lower bound on the signed distance (a translation by it along ``u`` separates)."""
    centre = u[0] * lc[0] + u[1] * lc[1] + u[2] * lc[2]
    cn = u[0] * nb[0] + u[1] * nb[1] + u[2] * nb[2]
    gap: np.ndarray = (
        np.abs(centre)
        - disk_half_width(cn, r, ht)
        - (np.abs(u[0]) * H[0] + np.abs(u[1]) * H[1] + np.abs(u[2]) * H[2])
    )
    return gap


def _disk_closest(
    lc: _Triple, nb: _Triple, y: _Triple, r: float, ht: float
) -> tuple[np.ndarray, ...]:
    """The disk's closest points to the points ``y``: the disk is a product of a circle and a
    segment along the axis, so it is clamped radially to ``r`` and axially to ``ht``."""
    w = (y[0] - lc[0], y[1] - lc[1], y[2] - lc[2])
    z = w[0] * nb[0] + w[1] * nb[1] + w[2] * nb[2]
    q = (w[0] - z * nb[0], w[1] - z * nb[1], w[2] - z * nb[2])
    rho = np.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2])
    f = np.minimum(1.0, r / np.maximum(rho, 1e-300))
    zc = np.minimum(np.maximum(z, -ht), ht)
    return tuple(lc[a] + f * q[a] + zc * nb[a] for a in range(3))


def _disk_support(
    lc: _Triple, nb: _Triple, v: _Triple, r: float, ht: float
) -> tuple[np.ndarray, ...]:
    """The disk's points furthest along the directions ``v``."""
    cn = v[0] * nb[0] + v[1] * nb[1] + v[2] * nb[2]
    q = (v[0] - cn * nb[0], v[1] - cn * nb[1], v[2] - cn * nb[2])
    qn = np.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2])
    f = np.where(qn > 1e-12, r / np.maximum(qn, 1e-300), 0.0)
    e = ht * np.sign(cn)
    return tuple(lc[a] + f * q[a] + e * nb[a] for a in range(3))


def _disk_initial_bounds(
    lc: _Triple, nb: _Triple, H: _Triple, r: float, ht: float
) -> tuple[np.ndarray, np.ndarray]:
    """Bounds ``lower <= signed distance <= upper`` [m] of disks and boxes. ``upper``: the signed
    distance of the disk's centre and of its closest point to the box's centre (points of the
    disk; the second finds most contacts). ``lower``: the largest of the centre's distance minus
    the disk's radius about it, ``sqrt(r^2 + ht^2)``; the gaps along the box's axes (the disk's
    exact bounding box in the box frame: half width ``r sqrt(1 - n_k^2) + ht |n_k|`` on axis
    ``k``), combined into their Euclidean norm when one is positive; and the gap along the disk's
    axis."""
    centre = _local_sdf(lc, H)
    g = [np.abs(lc[a]) - H[a] - disk_half_width(nb[a], r, ht) for a in range(3)]
    sep = (g[0] > 0.0) | (g[1] > 0.0) | (g[2] > 0.0)
    box_gap = np.where(
        sep,
        np.sqrt(sum(np.maximum(x, 0.0) ** 2 for x in g)),
        np.maximum(np.maximum(g[0], g[1]), g[2]),
    )
    axis_gap = _disk_gap(lc, nb, H, nb, r, ht)
    zero = np.zeros_like(centre)
    inner = _local_sdf(_disk_closest(lc, nb, (zero, zero, zero), r, ht), H)
    return np.maximum(np.maximum(centre - math.hypot(r, ht), box_gap), axis_gap), np.minimum(
        centre, inner
    )


def _disk_alternate(
    lc: _Triple, nb: _Triple, H: _Triple, x: _Triple, r: float, ht: float, iterations: int
) -> tuple[np.ndarray, np.ndarray]:
    """Bounds ``(lower, upper)`` [m] of disks and boxes by alternating projections from the
    points ``x``: each round takes the box's closest point ``y`` to ``x`` and the disk's closest
    point to ``y`` as the new ``x``. ``upper``: the signed distance of ``x`` and of the disk's
    support point towards the box (both points of the disk); ``lower``: the gap along ``x - y``,
    which tends to the distance as the rounds converge to the closest points."""
    lower = np.full(np.broadcast(lc[0], H[0]).shape, -np.inf)
    upper = np.full_like(lower, np.inf)
    for _ in range(iterations):
        y = tuple(np.minimum(np.maximum(x[a], -H[a]), H[a]) for a in range(3))
        x = _disk_closest(lc, nb, y, r, ht)
        y = tuple(np.minimum(np.maximum(x[a], -H[a]), H[a]) for a in range(3))
        d = (x[0] - y[0], x[1] - y[1], x[2] - y[2])
        norm = np.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
        outside = norm > 1e-12
        inv = 1.0 / np.where(outside, norm, 1.0)
        u = (d[0] * inv, d[1] * inv, d[2] * inv)
        s = _disk_support(lc, nb, (-u[0], -u[1], -u[2]), r, ht)
        upper = np.minimum(
            upper, np.minimum(_local_sdf(x, H), np.where(outside, _local_sdf(s, H), np.inf))
        )
        lower = np.maximum(lower, np.where(outside, _disk_gap(lc, nb, H, u, r, ht), -np.inf))
        if (upper - lower <= DISK_EXACT_TOL).all():
            break
    return lower, upper


def _distinct_pairs(
    P: np.ndarray, N: np.ndarray, pk: np.ndarray, pj: np.ndarray, n: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A hover repeats one disk many times: a run of equal disks (centres ``P``, axes ``N``) once,
    and each of its pairs with the ``n`` boxes once. Returns ``(uk, uj, inverse)``: a sample of
    each distinct pair, its box, and the distinct pair of each pair ``(pk, pj)``."""
    key = np.round(np.hstack([P, N]), 12)
    change = key[1:] != key[:-1]
    new_disk = (
        change[:, 0] | change[:, 1] | change[:, 2] | change[:, 3] | change[:, 4] | change[:, 5]
    )
    disk = np.cumsum(np.concatenate([[True], new_disk])) - 1
    pair, inverse = np.unique(disk[pk] * n + pj, return_inverse=True)
    first = (
        np.searchsorted(disk, np.arange(disk[-1] + 1)) if len(disk) else disk
    )  # a sample of each disk
    return first[pair // n], pair % n, inverse


def _box_frames(
    P: np.ndarray, N: np.ndarray, boxes: Boxes, uk: np.ndarray, uj: np.ndarray
) -> tuple[_Triple, _Triple, _Triple]:
    """The disks ``uk`` (centres ``P``, axes ``N``) in the frames of the boxes ``uj``: centres
    ``lc``, axes ``nb`` and the boxes' half edges, as triples."""
    # 1-D gathers per axis (the same differences as ``P[uk] - C[uj]``)
    d = [np.take(P[:, a], uk) - boxes.CT[a][uj] for a in range(3)]
    n = [np.take(N[:, a], uk) for a in range(3)]
    c, s = boxes.cos[uj], boxes.sin[uj]
    lc = (c * d[0] + s * d[1], c * d[1] - s * d[0], d[2])
    nb = (c * n[0] + s * n[1], c * n[1] - s * n[0], n[2])
    return lc, nb, (boxes.HT[0][uj], boxes.HT[1][uj], boxes.HT[2][uj])


class _Refinement:
    """Stages D2 and D3 for the pairs in play ``(ks, js)`` (disks of centres ``P``, axes ``N``;
    in the box frames ``lc``, ``nb``, ``H``): their bounds ``lower``, ``upper`` [m], the distance
    ``value`` [m] (the upper bound until settled) and which are ``known``."""

    def __init__(
        self,
        P: np.ndarray,
        N: np.ndarray,
        boxes: Boxes,
        pairs: tuple[np.ndarray, np.ndarray],
        frames: tuple[_Triple, _Triple, _Triple],
        bounds: tuple[np.ndarray, np.ndarray],
        r: float,
        ht: float,
        stats: dict[str, int],
    ) -> None:
        self.P, self.N, self.boxes, self.r, self.ht, self.stats = P, N, boxes, r, ht, stats
        self.ks, self.js = pairs
        self.lc, self.nb, self.H = frames
        lo, up = _disk_alternate(self.lc, self.nb, self.H, self.lc, r, ht, DISK_ITERATIONS)
        self.lower, self.upper = np.maximum(bounds[0], lo), np.minimum(bounds[1], up)
        self.value = self.upper.copy()
        self.known = self.upper - self.lower <= DISK_EXACT_TOL  # settled: upper is the distance
        self.request = fcl.DistanceRequest(enable_nearest_points=True, enable_signed_distance=True)
        self.disks: dict[int, fcl.CollisionObject] = {}

    def run(self, best: float, tol: float) -> float:
        """Settle what may lower ``best`` (branch and bound, a batch at a time in increasing lower
        bound), then every pair that may touch; returns the new ``best``."""
        best = min(best, float(self.upper.min()))
        while True:
            open_ = np.flatnonzero(~self.known & (self.lower < best))
            if not len(open_):
                break
            batch = open_[np.argsort(self.lower[open_], kind="stable")[:FCL_BATCH]]
            self.settle(batch)
            best = min(best, float(self.value[batch].min()))
        open_ = np.flatnonzero(~self.known & (self.lower < -tol) & (self.upper >= -tol))
        if len(open_):
            self.settle(open_)
        return best

    def settle(self, batch: np.ndarray) -> None:
        """Stage D3 for the pairs ``batch``: fcl's contact and distance, then alternating
        projections from its closest point, the distance clamped to the tightened bounds."""
        lo_b, hi_b, found, points = self._fcl(batch)
        j = self.js[batch]
        cos, sin = self.boxes.cos[j], self.boxes.sin[j]
        q = points - self.boxes.C[j]
        x = (cos * q[:, 0] + sin * q[:, 1], cos * q[:, 1] - sin * q[:, 0], q[:, 2])
        lo, up = _disk_alternate(
            tuple(c[batch] for c in self.lc),
            tuple(c[batch] for c in self.nb),
            tuple(c[batch] for c in self.H),
            x,
            self.r,
            self.ht,
            DISK_ITERATIONS,
        )
        lo_b, hi_b = np.maximum(lo_b, lo), np.minimum(hi_b, up)
        self.lower[batch], self.upper[batch] = lo_b, hi_b
        # (Should rounding cross the bounds, the upper one wins: a distance the disk reaches.)
        self.value[batch] = np.minimum(np.maximum(found, lo_b), hi_b)
        self.known[batch] = True

    def _fcl(self, batch: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """fcl on the pairs ``batch``: ``collide`` where the bounds leave contact open, then the
        signed distance (GJK / EPA). Returns the bounds so narrowed, the distances and the disk's
        closest points (world frame)."""
        lo_b, hi_b = self.lower[batch].copy(), self.upper[batch].copy()
        found, points = np.empty(len(batch)), np.empty((len(batch), 3))
        for b, i in enumerate(batch):
            k, j = int(self.ks[i]), int(self.js[i])
            obj = self.disks.get(k)
            if obj is None:
                obj = fcl.CollisionObject(
                    fcl.Cylinder(self.r, 2.0 * self.ht),
                    fcl.Transform(disk_rotation(self.N[k]), self.P[k]),
                )
                self.disks[k] = obj
            box = self.boxes.fcl(j)
            if lo_b[b] < 0.0 <= hi_b[b]:
                hit = fcl.collide(obj, box, fcl.CollisionRequest(), fcl.CollisionResult()) > 0
                self.stats["fcl_collide"] += 1
                lo_b[b], hi_b[b] = (lo_b[b], min(hi_b[b], 0.0)) if hit else (0.0, hi_b[b])
            result = fcl.DistanceResult()
            found[b] = fcl.distance(obj, box, self.request, result)
            points[b] = result.nearest_points[0]
            self.stats["fcl_queries"] += 1
        return lo_b, hi_b, found, points


def disk_distances(
    P: np.ndarray,
    N: np.ndarray,
    boxes: Boxes,
    pk: np.ndarray,
    pj: np.ndarray,
    r: float,
    ht: float,
    best: float,
    tol: float,
    stats: dict[str, int],
) -> tuple[np.ndarray, float]:
    """Signed distances (c,) [m] of the pairs ``(pk, pj)`` of rotor disks (centres ``P`` (k, 3),
    unit axes ``N`` (k, 3), radius ``r``, half thickness ``ht``) and boxes, exact wherever they may
    be below ``best`` or below ``-tol`` (upper bounds elsewhere), and the new ``best``: stages D1 to
    D3 of the module docstring."""
    uk, uj, inverse = _distinct_pairs(P, N, pk, pj, len(boxes))
    # Stage D1, every pair, in each box's frame.
    lc, nb, H = _box_frames(P, N, boxes, uk, uj)
    lower0, upper0 = _disk_initial_bounds(lc, nb, H, r, ht)
    best = min(best, float(upper0.min(initial=math.inf)))
    dd = upper0.copy()
    stats["disk_pairs"] += int(upper0.size)
    # Stages D2 and D3, the pairs that may matter.
    sel = np.flatnonzero(lower0 < max(best, -tol))
    stats["disk_refined"] += int(len(sel))
    if len(sel):
        frames = (tuple(x[sel] for x in lc), tuple(x[sel] for x in nb), tuple(x[sel] for x in H))
        pairs = (uk[sel], uj[sel])
        refined = _Refinement(P, N, boxes, pairs, frames, (lower0[sel], upper0[sel]), r, ht, stats)
        best = refined.run(best, tol)
        dd[sel] = refined.value
    return dd[inverse], best
