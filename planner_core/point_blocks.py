"""Obstacle points sorted into blocks (numba, ``cache=True``): the cubes of a grid, each with the
bounding box of its points, so that a search over the points can pass over a whole block by a
bound on its box (``corridor_kernel`` does). Coordinates in [m].
"""

from __future__ import annotations

import math
from typing import TypeAlias

import numpy as np
from numba import njit
from numpy.typing import NDArray

__all__ = ["Blocks", "blocks", "reach", "order"]

Blocks: TypeAlias = tuple[
    NDArray[np.float64],
    NDArray[np.int64],
    NDArray[np.int64],
    NDArray[np.float64],
    NDArray[np.float64],
]
"""What ``blocks`` returns: ``(P, orig, start, centre, half)``."""


@njit(cache=True, error_model="numpy")
def blocks(
    obs: NDArray[np.float64], lo: NDArray[np.float64], hi: NDArray[np.float64], edge: float
) -> Blocks:
    """The points sorted into the cubes of a grid over the box ``lo``, ``hi`` [m] (points outside
    go to its border cubes), of edge about ``edge`` [m] (at most 64 per axis): returns ``(P (3,
    N) sorted coordinates, orig (N,) their indices in obs, start (nb + 1,), centre (nb, 3), half
    (nb, 3))``, block ``j`` holding ``P[:, start[j]:start[j + 1]]``, all inside the box ``|x -
    centre[j]| <= half[j]`` (per coordinate, padded by more than the round-off of coordinates).
    Two passes over the points."""
    N = obs.shape[0]
    g = max(edge, (hi[0] - lo[0]) / 63.5, (hi[1] - lo[1]) / 63.5, (hi[2] - lo[2]) / 63.5, 1e-9)
    n = np.empty(3, np.int64)
    for c in range(3):
        n[c] = int((hi[c] - lo[c]) / g) + 1
    key = np.empty(N, np.int64)
    count = np.zeros(n[0] * n[1] * n[2] + 1, np.int64)
    for i in range(N):
        q = 0
        for c in range(3):
            q = q * n[c] + min(max(int(math.floor((obs[i, c] - lo[c]) / g)), 0), n[c] - 1)
        key[i] = q
        count[q + 1] += 1
    nb = 0
    block = np.empty(count.size - 1, np.int64)  # block of each grid cube
    for q in range(count.size - 1):
        block[q] = nb
        nb += count[q + 1] > 0
        count[q + 1] += count[q]
    start = np.empty(nb + 1, np.int64)
    for q in range(count.size - 1):
        if count[q + 1] > count[q]:
            start[block[q]] = count[q]
    start[nb] = N
    P = np.empty((3, N))
    orig = np.empty(N, np.int64)
    fill = start.copy()
    bmin = np.full((nb, 3), np.inf)
    bmax = np.full((nb, 3), -np.inf)
    scale = 1.0
    for i in range(N):  # stable: a block keeps its points in their original order
        j = block[key[i]]
        t = fill[j]
        fill[j] = t + 1
        orig[t] = i
        for c in range(3):
            x = obs[i, c]
            P[c, t] = x
            bmin[j, c] = min(bmin[j, c], x)
            bmax[j, c] = max(bmax[j, c], x)
            scale = max(scale, abs(x))
    pad = 32.0 * 2.2e-16 * scale
    centre = np.empty((nb, 3))
    half = np.empty((nb, 3))
    for j in range(nb):
        for c in range(3):
            centre[j, c] = 0.5 * (bmin[j, c] + bmax[j, c])
            half[j, c] = 0.5 * (bmax[j, c] - bmin[j, c]) + pad
    return P, orig, start, centre, half


@njit(cache=True, error_model="numpy", inline="always")
def reach(half: NDArray[np.float64], j: int, v: NDArray[np.float64]) -> float:
    """``max |v . (x - centre[j])|`` over block ``j``'s box: how far its points reach along
    ``v``."""
    return float(abs(v[0]) * half[j, 0] + abs(v[1]) * half[j, 1] + abs(v[2]) * half[j, 2])


@njit(cache=True, error_model="numpy")
def order(vals: NDArray[np.float64], n: int) -> NDArray[np.int64]:
    """Indices that sort ``vals[:n]`` ascending (heap sort: a few lines that compile fast, where
    ``np.argsort`` takes seconds to compile)."""
    idx = np.arange(n)
    for end in range(n, 1, -1):
        if end == n:  # heapify once
            for root in range(n // 2 - 1, -1, -1):
                _sift(vals, idx, root, n)
        idx[0], idx[end - 1] = idx[end - 1], idx[0]
        _sift(vals, idx, 0, end - 1)
    return idx


@njit(cache=True, error_model="numpy")
def _sift(vals: NDArray[np.float64], idx: NDArray[np.int64], root: int, size: int) -> None:
    while True:
        child = 2 * root + 1
        if child >= size:
            return
        if child + 1 < size and vals[idx[child + 1]] > vals[idx[child]]:
            child += 1
        if vals[idx[child]] <= vals[idx[root]]:
            return
        idx[root], idx[child] = idx[child], idx[root]
        root = child
