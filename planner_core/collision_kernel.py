"""Compiled collision check of the shape polyhedron against boxes (numba, ``cache=True``): for each
(sample, box) pair whether they are apart, certainly overlap, or touch within ``eps``, so that GJK
(``collision.colliding``) only sees the last.

The separating-axis test of two convex polyhedra is exact with the full set of axes: the box's three
axes, the frustum's three side normals (its top and bottom are level: the box's z axis), and the
crosses of the frustum's six edge directions (three rim, three lateral) with the box's axes. On each
axis the signed gap ``g`` between the projections of the frustum's six vertices and the box's eight
corners is positive when they are apart, negative (minus the overlap) when they overlap. The pair is

- ``APART`` when the bounding boxes are apart, or some axis shows ``g > eps``: they are disjoint;
- ``OVERLAP`` when every axis shows ``g < -eps`` (and the frustum has height): no plane separates
  them, and each projection overlaps by more than ``eps``, so they meet with room to spare;
- ``TOUCH`` otherwise (the largest gap within ``eps`` of zero): GJK decides, as fcl would on every
  pair.

Scalar code on 3-vectors, as in ``corridor_kernel``: no Python per pair.

Call ``warm_up()`` at start-up (``pipeline.warm_up``): it loads the code from numba's cache.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

__all__ = ["APART", "OVERLAP", "TOUCH", "classify", "warm_up"]

APART, OVERLAP, TOUCH = 0, 1, 2
"""The three outcomes of ``classify`` per pair."""


@njit(cache=True, error_model="numpy")
def _gap(
    ax: float,
    ay: float,
    az: float,
    verts: NDArray[np.float64],
    corners: NDArray[np.float64],
) -> float:
    """The signed gap [m] between the projections on the axis ``(ax, ay, az)``: positive when they
    are apart, minus the overlap otherwise; ``-inf`` for a zero axis (a cross of parallel
    directions), which never separates."""
    n = math.sqrt(ax * ax + ay * ay + az * az)
    if n < 1e-12:
        return -math.inf
    ax, ay, az = ax / n, ay / n, az / n
    v_lo, v_hi = math.inf, -math.inf
    for q in range(verts.shape[0]):
        p = ax * verts[q, 0] + ay * verts[q, 1] + az * verts[q, 2]
        v_lo, v_hi = min(v_lo, p), max(v_hi, p)
    c_lo, c_hi = math.inf, -math.inf
    for q in range(corners.shape[0]):
        p = ax * corners[q, 0] + ay * corners[q, 1] + az * corners[q, 2]
        c_lo, c_hi = min(c_lo, p), max(c_hi, p)
    return max(c_lo - v_hi, v_lo - c_hi)


@njit(cache=True, error_model="numpy")
def _frustum_axes(
    v: NDArray[np.float64], edges: NDArray[np.float64], side: NDArray[np.float64]
) -> None:
    """The frustum's edge directions ``edges`` (6, 3: rim, then lateral) and side normals ``side``
    (3, 3) of vertices ``v`` (6, 3; upper triangle first), written in place."""
    for e in range(3):
        f = (e + 1) % 3
        for c in range(3):
            edges[e, c] = v[f, c] - v[e, c]  # rim
            edges[3 + e, c] = v[3 + e, c] - v[e, c]  # lateral
        r, s = edges[e], edges[3 + e]
        side[e, 0] = r[1] * s[2] - r[2] * s[1]
        side[e, 1] = r[2] * s[0] - r[0] * s[2]
        side[e, 2] = r[0] * s[1] - r[1] * s[0]


@njit(cache=True, error_model="numpy")
def _bounds(v: NDArray[np.float64], box: NDArray[np.float64]) -> None:
    """The frustum's bounding box (world axes) of vertices ``v`` (6, 3) into ``box`` (2, 3: lower,
    upper corner), in place."""
    for c in range(3):
        lo_v, hi_v = math.inf, -math.inf
        for q in range(6):
            lo_v, hi_v = min(lo_v, v[q, c]), max(hi_v, v[q, c])
        box[0, c], box[1, c] = lo_v, hi_v


@njit(cache=True, error_model="numpy")
def _largest_gap(
    v: NDArray[np.float64],
    C: NDArray[np.float64],
    A: NDArray[np.float64],
    edges: NDArray[np.float64],
    side: NDArray[np.float64],
    eps: float,
) -> float:
    """The largest signed gap over the separating axes of frustum ``v`` and the box of corners
    ``C`` and axes ``A`` (rows); stops at the first above ``eps`` (the pair is then apart)."""
    worst = -math.inf
    for a in range(3):
        worst = max(worst, _gap(A[a, 0], A[a, 1], A[a, 2], v, C))
        if worst > eps:
            return worst
    for e in range(3):
        worst = max(worst, _gap(side[e, 0], side[e, 1], side[e, 2], v, C))
        if worst > eps:
            return worst
    for e in range(6):
        d = edges[e]
        for a in range(3):
            b = A[a]
            worst = max(
                worst,
                _gap(
                    d[1] * b[2] - d[2] * b[1],
                    d[2] * b[0] - d[0] * b[2],
                    d[0] * b[1] - d[1] * b[0],
                    v,
                    C,
                ),
            )
            if worst > eps:
                return worst
    return worst


@njit(cache=True, error_model="numpy")
def classify(
    verts: NDArray[np.float64],
    lo: NDArray[np.float64],
    hi: NDArray[np.float64],
    corners: NDArray[np.float64],
    axes: NDArray[np.float64],
    eps: float,
) -> NDArray[np.int8]:
    """(m, k) int8: ``APART``, ``OVERLAP`` or ``TOUCH`` for frustum ``verts[j]`` (m, 6, 3; upper
    triangle first) and box ``i`` given by its bounding box ``lo[i]``, ``hi[i]`` (k, 3), its
    ``corners[i]`` (k, 8, 3) and its axes ``axes[i]`` (k, 3, 3, rows) [m]."""
    m, k = verts.shape[0], lo.shape[0]
    out = np.zeros((m, k), np.int8)
    edges = np.empty((6, 3))
    side = np.empty((3, 3))
    box = np.empty((2, 3))
    for j in range(m):
        v = verts[j]
        _bounds(v, box)
        solid = v[0, 2] - v[3, 2] > 1e-9  # the gripper's triangle below the rotor's
        axes_made = False
        for i in range(k):
            apart = False
            for c in range(3):
                if box[0, c] > hi[i, c] or box[1, c] < lo[i, c]:
                    apart = True
                    break
            if apart:
                continue
            if not axes_made:  # the frustum's own axes, once per sample that needs them
                _frustum_axes(v, edges, side)
                axes_made = True
            worst = _largest_gap(v, corners[i], axes[i], edges, side, eps)
            if worst > eps:
                continue
            out[j, i] = OVERLAP if solid and worst < -eps else TOUCH
    return out


def warm_up() -> None:
    """Load (or, the first time on a machine, compile) the kernel, for the arrays a plan passes:
    the obstacles' bounds are read-only (``grid.box_arrays``), and numba compiles another kernel
    for writable ones."""
    v = np.zeros((1, 6, 3))
    lo, hi = np.zeros((1, 3)), np.ones((1, 3))
    lo.flags.writeable = hi.flags.writeable = False
    classify(v, lo, hi, np.zeros((1, 8, 3)), np.eye(3)[None], 1e-6)
