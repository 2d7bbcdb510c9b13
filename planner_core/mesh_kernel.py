"""The compiled kernels of a mesh's cover of boxes (``meshes.cover``): the surface cells a
triangle meets, the inside cells by winding number, the greedy merge into boxes.

Apart from ``meshes`` so that importing it (every scene does) does not import numba (0.2 s):
only a scene with a mesh obstacle loads these.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

__all__ = ["fill_inside", "merge_boxes", "surface_cells"]


@njit(cache=True)
def _tri_box(
    c0: float,
    c1: float,
    c2: float,
    hb: float,
    a0: float,
    a1: float,
    a2: float,
    b0: float,
    b1: float,
    b2: float,
    d0: float,
    d1: float,
    d2: float,
) -> bool:
    """Whether the triangle (a, b, d) meets the cube of centre c and half edge ``hb`` (closed:
    touching counts), by the 13 separating axes of Akenine-Moeller."""
    a0, a1, a2 = a0 - c0, a1 - c1, a2 - c2
    b0, b1, b2 = b0 - c0, b1 - c1, b2 - c2
    d0, d1, d2 = d0 - c0, d1 - c1, d2 - c2
    # the box's axes: the triangle's bounding box against the cube
    if min(a0, b0, d0) > hb or max(a0, b0, d0) < -hb:
        return False
    if min(a1, b1, d1) > hb or max(a1, b1, d1) < -hb:
        return False
    if min(a2, b2, d2) > hb or max(a2, b2, d2) < -hb:
        return False
    # the nine cross products of the box's axes and the triangle's edges
    for e in range(3):
        if e == 0:
            e0, e1, e2 = b0 - a0, b1 - a1, b2 - a2
        elif e == 1:
            e0, e1, e2 = d0 - b0, d1 - b1, d2 - b2
        else:
            e0, e1, e2 = a0 - d0, a1 - d1, a2 - d2
        # x cross e = (0, -e2, e1)
        p, q, w = -e2 * a1 + e1 * a2, -e2 * b1 + e1 * b2, -e2 * d1 + e1 * d2
        r = hb * (abs(e2) + abs(e1))
        if min(p, q, w) > r or max(p, q, w) < -r:
            return False
        # y cross e = (e2, 0, -e0)
        p, q, w = e2 * a0 - e0 * a2, e2 * b0 - e0 * b2, e2 * d0 - e0 * d2
        r = hb * (abs(e2) + abs(e0))
        if min(p, q, w) > r or max(p, q, w) < -r:
            return False
        # z cross e = (-e1, e0, 0)
        p, q, w = -e1 * a0 + e0 * a1, -e1 * b0 + e0 * b1, -e1 * d0 + e0 * d1
        r = hb * (abs(e1) + abs(e0))
        if min(p, q, w) > r or max(p, q, w) < -r:
            return False
    # the triangle's normal: its plane against the cube
    u0, u1, u2 = b0 - a0, b1 - a1, b2 - a2
    v0, v1, v2 = d0 - a0, d1 - a1, d2 - a2
    n0, n1, n2 = u1 * v2 - u2 * v1, u2 * v0 - u0 * v2, u0 * v1 - u1 * v0
    return abs(n0 * a0 + n1 * a1 + n2 * a2) <= hb * (abs(n0) + abs(n1) + abs(n2))


@njit(cache=True)
def surface_cells(
    V: NDArray[np.float64],
    F: NDArray[np.int64],
    origin: NDArray[np.float64],
    h: float,
    hb: float,
    occ: NDArray[np.bool_],
) -> None:
    """Set ``occ`` at every cell (centre ``origin + (i + 1/2) h``) the cube of half edge ``hb``
    about whose centre meets a triangle; only the cells of each triangle's bounding block are
    tried."""
    n = occ.shape
    g = abs(hb - 0.5 * h)
    for t in range(F.shape[0]):
        a, b, d = F[t, 0], F[t, 1], F[t, 2]
        i0 = np.empty(3, np.int64)
        i1 = np.empty(3, np.int64)
        for k in range(3):
            lo = min(V[a, k], V[b, k], V[d, k])
            hi = max(V[a, k], V[b, k], V[d, k])
            i0[k] = max(int(math.floor((lo - g - origin[k]) / h)), 0)
            i1[k] = min(int(math.floor((hi + g - origin[k]) / h)), n[k] - 1)
        for i in range(i0[0], i1[0] + 1):
            cx = origin[0] + (i + 0.5) * h
            for j in range(i0[1], i1[1] + 1):
                cy = origin[1] + (j + 0.5) * h
                for k in range(i0[2], i1[2] + 1):
                    if occ[i, j, k]:
                        continue
                    cz = origin[2] + (k + 0.5) * h
                    if _tri_box(
                        cx,
                        cy,
                        cz,
                        hb,
                        V[a, 0],
                        V[a, 1],
                        V[a, 2],
                        V[b, 0],
                        V[b, 1],
                        V[b, 2],
                        V[d, 0],
                        V[d, 1],
                        V[d, 2],
                    ):
                        occ[i, j, k] = True


# The columns' rays pass this far [cells] from the cell centres, off any grid-aligned edge: a ray
# through a projected edge or vertex would count a crossing twice or not at all. A centre that
# close to the surface is in a cell the surface meets, which the surface test selects anyway.
_RAY_OFFSET = (0.41421356e-6, 0.73205081e-6)


@njit(cache=True)
def _column_hits(
    V: NDArray[np.float64],
    F: NDArray[np.int64],
    origin: NDArray[np.float64],
    h: float,
    n0: int,
    n1: int,
    count: NDArray[np.int64],
    zs: NDArray[np.float64],
    signs: NDArray[np.int64],
    start: NDArray[np.int64],
) -> None:
    """One pass over the triangles: for each column ``(i, j)`` whose ray (x, y) lies in a
    triangle's projection, the crossing's height and sign (+1 for a face whose normal points up).
    ``count`` only counts them when ``zs`` is empty; otherwise fills from ``start``."""
    fill = zs.shape[0] > 0
    ox = origin[0] + _RAY_OFFSET[0] * h
    oy = origin[1] + _RAY_OFFSET[1] * h
    for t in range(F.shape[0]):
        a, b, d = F[t, 0], F[t, 1], F[t, 2]
        ax, ay, bx, by, dx, dy = V[a, 0], V[a, 1], V[b, 0], V[b, 1], V[d, 0], V[d, 1]
        area = (bx - ax) * (dy - ay) - (by - ay) * (dx - ax)  # twice the signed projected area
        if area == 0.0:
            continue  # a vertical face: the rays run along it
        sgn = 1 if area > 0.0 else -1
        i0 = max(int(math.ceil((min(ax, bx, dx) - ox) / h - 0.5)), 0)
        i1 = min(int(math.floor((max(ax, bx, dx) - ox) / h - 0.5)), n0 - 1)
        j0 = max(int(math.ceil((min(ay, by, dy) - oy) / h - 0.5)), 0)
        j1 = min(int(math.floor((max(ay, by, dy) - oy) / h - 0.5)), n1 - 1)
        for i in range(i0, i1 + 1):
            x = ox + (i + 0.5) * h
            for j in range(j0, j1 + 1):
                y = oy + (j + 0.5) * h
                w0 = ((bx - x) * (dy - y) - (by - y) * (dx - x)) * sgn
                w1 = ((dx - x) * (ay - y) - (dy - y) * (ax - x)) * sgn
                w2 = ((ax - x) * (by - y) - (ay - y) * (bx - x)) * sgn
                if w0 < 0.0 or w1 < 0.0 or w2 < 0.0:
                    continue
                c = i * n1 + j
                if fill:
                    s = w0 + w1 + w2
                    z = (w0 * V[a, 2] + w1 * V[b, 2] + w2 * V[d, 2]) / s
                    zs[start[c] + count[c]] = z
                    signs[start[c] + count[c]] = sgn
                count[c] += 1


@njit(cache=True)
def fill_inside(
    V: NDArray[np.float64],
    F: NDArray[np.int64],
    origin: NDArray[np.float64],
    h: float,
    occ: NDArray[np.bool_],
) -> None:
    """Set ``occ`` at every cell whose centre has a non-zero winding number: the signed crossings
    of the column's vertical ray above it (the faces' outward normals up +1, down -1)."""
    n0, n1, n2 = occ.shape
    count = np.zeros(n0 * n1, np.int64)
    _column_hits(V, F, origin, h, n0, n1, count, np.empty(0), np.empty(0, np.int64), count)
    start = np.zeros(n0 * n1 + 1, np.int64)
    for c in range(n0 * n1):
        start[c + 1] = start[c] + count[c]
    zs = np.empty(start[-1])
    signs = np.empty(start[-1], np.int64)
    count[:] = 0
    if start[-1] == 0:
        return
    _column_hits(V, F, origin, h, n0, n1, count, zs, signs, start)
    for c in range(n0 * n1):
        m = count[c]
        if m == 0:
            continue
        z = zs[start[c] : start[c] + m]
        s = signs[start[c] : start[c] + m]
        order = np.argsort(z)
        above = 0  # the winding number at the bottom of the column: every crossing is above
        for q in range(m):
            above += s[order[q]]
        i, j = c // n1, c % n1
        q = 0
        for k in range(n2):
            zc = origin[2] + (k + 0.5) * h
            while q < m and z[order[q]] <= zc:
                above -= s[order[q]]
                q += 1
            if above != 0:
                occ[i, j, k] = True


@njit(cache=True)
def merge_boxes(occ: NDArray[np.bool_], cap: int) -> tuple[NDArray[np.int64], int]:
    """Greedy boxes over ``occ``: from each cell not yet covered, the run along x, then as many
    rows along y, then as many layers along z as are wholly occupied and not yet covered. Returns
    ``(boxes (cap, 6) int64 [i0, j0, k0, i1, j1, k1) half-open, count)``; stops at ``cap``."""
    n0, n1, n2 = occ.shape
    used = np.zeros(occ.shape, np.bool_)
    boxes = np.zeros((cap, 6), np.int64)
    count = 0
    for k in range(n2):
        for j in range(n1):
            for i in range(n0):
                if not occ[i, j, k] or used[i, j, k]:
                    continue
                if count == cap:
                    return boxes, count
                i1 = i + 1
                while i1 < n0 and occ[i1, j, k] and not used[i1, j, k]:
                    i1 += 1
                j1 = j + 1
                while j1 < n1:
                    ok = True
                    for x in range(i, i1):
                        if not occ[x, j1, k] or used[x, j1, k]:
                            ok = False
                            break
                    if not ok:
                        break
                    j1 += 1
                k1 = k + 1
                while k1 < n2:
                    ok = True
                    for y in range(j, j1):
                        for x in range(i, i1):
                            if not occ[x, y, k1] or used[x, y, k1]:
                                ok = False
                                break
                        if not ok:
                            break
                    if not ok:
                        break
                    k1 += 1
                used[i:i1, j:j1, k:k1] = True
                boxes[count, 0], boxes[count, 1], boxes[count, 2] = i, j, k
                boxes[count, 3], boxes[count, 4], boxes[count, 5] = i1, j1, k1
                count += 1
    return boxes, count
