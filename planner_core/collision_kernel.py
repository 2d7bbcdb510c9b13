"""Compiled broad phase of the collision check (numba, ``cache=True``): which (sample, box) pairs
the shape polyhedron may meet, so that GJK (``collision.colliding``) only sees those.

A pair is dropped when the projections of the frustum's six vertices and the box's eight corners
onto some axis lie more than ``eps`` apart. The axes are the full separating-axis set of two convex
polyhedra: the box's three axes, the frustum's three side normals (its top and bottom are level,
the box's z axis), and the crosses of the frustum's six edge directions (three rim, three lateral)
with the box's axes. Disjoint projections on any axis prove the two sets disjoint, so a dropped
pair never collides; with the full set, a kept pair is one that touches (to ``eps``), which GJK then
confirms. Scalar code on 3-vectors, as in ``corridor_kernel``: no Python per pair.

Call ``warm_up()`` at start-up (``pipeline.warm_up``): it loads the code from numba's cache.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

__all__ = ["may_meet", "warm_up"]


@njit(cache=True, error_model="numpy")
def _apart(
    ax: float,
    ay: float,
    az: float,
    verts: NDArray[np.float64],
    corners: NDArray[np.float64],
    eps: float,
) -> bool:
    """True when the projections on the axis ``(ax, ay, az)`` are more than ``eps`` [m] apart. A
    zero axis (a cross of parallel directions) never separates."""
    n = math.sqrt(ax * ax + ay * ay + az * az)
    if n < 1e-12:
        return False
    ax, ay, az = ax / n, ay / n, az / n
    v_lo, v_hi = math.inf, -math.inf
    for q in range(verts.shape[0]):
        p = ax * verts[q, 0] + ay * verts[q, 1] + az * verts[q, 2]
        v_lo, v_hi = min(v_lo, p), max(v_hi, p)
    c_lo, c_hi = math.inf, -math.inf
    for q in range(corners.shape[0]):
        p = ax * corners[q, 0] + ay * corners[q, 1] + az * corners[q, 2]
        c_lo, c_hi = min(c_lo, p), max(c_hi, p)
    return c_lo - v_hi > eps or v_lo - c_hi > eps


@njit(cache=True, error_model="numpy")
def may_meet(
    verts: NDArray[np.float64],
    lo: NDArray[np.float64],
    hi: NDArray[np.float64],
    corners: NDArray[np.float64],
    axes: NDArray[np.float64],
    eps: float,
) -> NDArray[np.bool_]:
    """(m, k) bool: frustum ``verts[j]`` (m, 6, 3; upper triangle first) may meet box ``i`` given by
    its bounding box ``lo[i]``, ``hi[i]`` (k, 3), its ``corners[i]`` (k, 8, 3) and its axes
    ``axes[i]`` (k, 3, 3, rows) [m]: no axis of the separating set shows a gap above ``eps``."""
    m, k = verts.shape[0], lo.shape[0]
    out = np.zeros((m, k), np.bool_)
    edges = np.empty((6, 3))
    side = np.empty((3, 3))
    for j in range(m):
        v = verts[j]
        for e in range(3):
            f = (e + 1) % 3
            for c in range(3):
                edges[e, c] = v[f, c] - v[e, c]  # rim
                edges[3 + e, c] = v[3 + e, c] - v[e, c]  # lateral
            r, s = edges[e], edges[3 + e]
            side[e, 0] = r[1] * s[2] - r[2] * s[1]
            side[e, 1] = r[2] * s[0] - r[0] * s[2]
            side[e, 2] = r[0] * s[1] - r[1] * s[0]
        for i in range(k):
            overlap = True
            for c in range(3):
                lo_v, hi_v = math.inf, -math.inf
                for q in range(6):
                    lo_v, hi_v = min(lo_v, v[q, c]), max(hi_v, v[q, c])
                if lo_v > hi[i, c] or hi_v < lo[i, c]:
                    overlap = False
                    break
            if not overlap:
                continue
            C, A = corners[i], axes[i]
            apart = False
            for a in range(3):
                if _apart(A[a, 0], A[a, 1], A[a, 2], v, C, eps):
                    apart = True
                    break
            if not apart:
                for e in range(3):
                    if _apart(side[e, 0], side[e, 1], side[e, 2], v, C, eps):
                        apart = True
                        break
            if not apart:
                for e in range(6):
                    d = edges[e]
                    for a in range(3):
                        b = A[a]
                        if _apart(
                            d[1] * b[2] - d[2] * b[1],
                            d[2] * b[0] - d[0] * b[2],
                            d[0] * b[1] - d[1] * b[0],
                            v,
                            C,
                            eps,
                        ):
                            apart = True
                            break
                    if apart:
                        break
            out[j, i] = not apart
    return out


def warm_up() -> None:
    """Load (or, the first time on a machine, compile) the kernel."""
    v = np.zeros((1, 6, 3))
    may_meet(v, np.zeros((1, 3)), np.ones((1, 3)), np.zeros((1, 8, 3)), np.eye(3)[None], 1e-6)
