"""Compiled kernel of the corridor (numba, ``cache=True``): the cells of the ellipsoid
decomposition, and the overlap of consecutive cells.

``corridor.py`` holds the method, its guarantees and the overlap repair; this module does the
arithmetic with no Python per point, row or vertex. Conventions as there: a row ``(a, b)``
means ``a . x <= b`` with a unit ``a``; metres. Cells are packed: the rows of cell ``s`` are
``A[off[s]:off[s + 1]]``, ``b[off[s]:off[s + 1]]``.

- ``cells``: steps 1 to 3 of ``corridor.py`` for every segment, then the redundant rows
  dropped (``polytope_kernel.prune_rows``).
- ``overlap_radii``: the Chebyshev ball of each pair of consecutive cells
  (``polytope_kernel.chebyshev``), with a flag where the caller must ask HiGHS.

The obstacle points are sorted once per call into blocks (the cubes of a grid, about
``BLOCK_EDGE`` across, each with the bounding box of its points). A segment's steps then look
into a block only when a bound over its box says it may hold what is sought (the point that
limits an ellipsoid axis, the next point in cutting order), or when a cutting plane passes
through its box; a block wholly beyond a plane is dropped unopened. The cells are those of a
plain scan of every point, to the last bit: the bounds are padded beyond round-off, and ties
go to the point first in the input, as a scan finds them (``tests/test_corridor.py`` checks
against ``edge=inf``, one block). On the paper scenes a segment opens about 20 of 250 blocks,
some 900 of 11,000 points.

Call ``warm_up()`` once at start-up: it loads the compiled code from numba's cache. The first
run on a machine compiles it (about 10 s of CPU; ``polytope_kernel`` a few more), later
processes load it in a few tens of milliseconds.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from .point_blocks import Blocks, blocks, order, reach
from .polytope_kernel import chebyshev, prune_rows

__all__ = ["cells", "overlap_radii", "protected_closest", "warm_up"]

R_FLOOR = 1e-6  # smallest ellipsoid semi-axis [m]
BLOCK_EDGE = (
    0.4  # edge of the grid cubes the obstacle points are sorted into [m] (0.3 to 0.5 alike)
)


# --------------------------------------------------------------------------- small geometry
# Scalar code on 3-vectors (no array expressions or BLAS): compiles fast, runs as fast.
@njit(cache=True, error_model="numpy")
def _dot(a: NDArray[np.float64], b: NDArray[np.float64]) -> float:
    return float(a[0] * b[0] + a[1] * b[1] + a[2] * b[2])


@njit(cache=True, error_model="numpy")
def _comb(
    s: float, a: NDArray[np.float64], t: float, b: NDArray[np.float64]
) -> NDArray[np.float64]:
    """``s a + t b``."""
    out = np.empty(3)
    for c in range(3):
        out[c] = s * a[c] + t * b[c]
    return out


@njit(cache=True, error_model="numpy")
def _cross(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    out = np.empty(3)
    out[0], out[1], out[2] = (
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    )
    return out


@njit(cache=True, error_model="numpy")
def _perpendicular(u: NDArray[np.float64]) -> NDArray[np.float64]:
    """A unit vector perpendicular to unit ``u``, horizontal when ``u`` is not vertical."""
    w = np.empty(3)
    w[0], w[1], w[2] = -u[1], u[0], 0.0  # e_z x u
    if w[0] * w[0] + w[1] * w[1] < 0.01:
        w[0], w[1], w[2] = 0.0, -u[2], u[1]  # e_x x u
    return _comb(1.0 / math.sqrt(_dot(w, w)), w, 0.0, w)


@njit(cache=True, error_model="numpy")
def _closest_on_ball(
    q: NDArray[np.float64], centre: NDArray[np.float64], rad: float
) -> tuple[NDArray[np.float64], float]:
    diff = _comb(1.0, q, -1.0, centre)
    dist = math.sqrt(_dot(diff, diff))
    if dist <= rad:
        return _comb(1.0, q, 0.0, q), 0.0
    return _comb(1.0, centre, rad / dist, diff), dist - rad


@njit(cache=True, error_model="numpy")
def protected_closest(
    a: NDArray[np.float64], ra: float, b: NDArray[np.float64], rb: float, q: NDArray[np.float64]
) -> tuple[NDArray[np.float64], float]:
    """Closest point of ``K = conv(B(a, ra) ∪ B(b, rb))`` to ``q`` and the distance [m] (``q``
    itself and 0 when inside).

    Works in the plane through the axis and ``q``: the boundary there is an arc of each ball and
    the common tangent line between them, whose outward normal is ``m = (-c, sqrt(1-c^2))``
    with ``c = (rb - ra)/L`` (axial, radial coordinates).
    """
    ab = _comb(1.0, b, -1.0, a)
    L = math.sqrt(_dot(ab, ab))
    if L <= abs(ra - rb) + 1e-15:  # one ball holds the other
        if ra >= rb:
            return _closest_on_ball(q, a, ra)
        return _closest_on_ball(q, b, rb)
    u = _comb(1.0 / L, ab, 0.0, ab)
    rel = _comb(1.0, q, -1.0, a)
    s = _dot(rel, u)
    radial = _comb(1.0, rel, -s, u)
    w = math.sqrt(_dot(radial, radial))
    v = _comb(1.0 / w, radial, 0.0, radial) if w > 1e-15 else _perpendicular(u)
    c = (rb - ra) / L
    sq = math.sqrt(max(1.0 - c * c, 0.0))
    tau = s * sq + w * c  # coordinate along the tangent line, from the tangent point on ball a
    if tau < 0.0:
        return _closest_on_ball(q, a, ra)
    if tau > L * sq:
        return _closest_on_ball(q, b, rb)
    signed = -c * s + sq * w - ra
    if signed <= 0.0:
        return _comb(1.0, q, 0.0, q), 0.0
    return _comb(1.0, q, -signed, _comb(-c, u, sq, v)), signed


@njit(cache=True, error_model="numpy")
def _support(
    n: NDArray[np.float64], p1: NDArray[np.float64], ra: float, p2: NDArray[np.float64], rb: float
) -> float:
    """``max_{x in K} n . x`` for a unit ``n``, ``K = conv(B(p1, ra) ∪ B(p2, rb))``."""
    return max(_dot(n, p1) + ra, _dot(n, p2) + rb)


@njit(cache=True, error_model="numpy")
def _rows(
    a: NDArray[np.float64], b: NDArray[np.float64], c: NDArray[np.float64], e: NDArray[np.float64]
) -> NDArray[np.float64]:
    """The ``(4, 3)`` array of rows ``a, b, c, e``."""
    out = np.empty((4, 3))
    for k in range(3):
        out[0, k], out[1, k], out[2, k], out[3, k] = a[k], b[k], c[k], e[k]
    return out


# --------------------------------------------------------------------------- cutting
@njit(cache=True, error_model="numpy", inline="always")  # per point: no call
def _first(m1: float, i1: int, m2: float, i2: int) -> bool:
    """Whether ``(m1, i1)`` comes first: the smaller value, ties to the smaller index (the
    order of a scan of the points in their original order)."""
    return m1 < m2 or (m1 == m2 and i1 < i2)


@njit(cache=True, error_model="numpy", inline="always")  # per point: no call
def _local(
    P: NDArray[np.float64], t: int, fr: NDArray[np.float64], lim: NDArray[np.float64]
) -> tuple[float, float, float, bool]:
    """Point ``t`` of ``P`` in the box frame ``fr`` (rows: centre, u, eb, ec) and whether it
    lies in the box of half sizes ``lim``."""
    x0, x1, x2 = P[0, t] - fr[0, 0], P[1, t] - fr[0, 1], P[2, t] - fr[0, 2]
    tt = x0 * fr[1, 0] + x1 * fr[1, 1] + x2 * fr[1, 2]
    yb = x0 * fr[2, 0] + x1 * fr[2, 1] + x2 * fr[2, 2]
    zb = x0 * fr[3, 0] + x1 * fr[3, 1] + x2 * fr[3, 2]
    return tt, yb, zb, abs(tt) <= lim[0] and abs(yb) <= lim[1] and abs(zb) <= lim[2]


@njit(cache=True, error_model="numpy")
def _expand(
    j: int,
    blk: Blocks,
    fr: NDArray[np.float64],
    lim: NDArray[np.float64],
    ell: tuple[float, float, float, float, float],
    plane: tuple[float, float, float, float],
    S: NDArray[np.float64],
    idx: NDArray[np.int64],
    n: int,
    k: int,
) -> tuple[int, int]:
    """Append the points of block ``j`` inside the enlarged box (and strictly on the kept side
    of ``plane = (ct, cy, cz, bound)`` in the box frame) to the alive points ``S``, ``idx``
    (``n`` of them, the first in cutting order at ``k``) with their squared metric; returns the
    new ``(n, k)``. ``ell = (c2, c3, 1/r1^2, 1/r2^2, 1/r3^2)``: the ellipsoid in the box frame."""
    P, orig, start = blk[0], blk[1], blk[2]
    c2, c3, inv1, inv2, inv3 = ell
    for t in range(start[j], start[j + 1]):
        tt, yb, zb, inside = _local(P, t, fr, lim)
        if not inside or not plane[0] * tt + plane[1] * yb + plane[2] * zb < plane[3]:
            continue
        y = c2 * yb + c3 * zb
        z = -c3 * yb + c2 * zb  # e3 = u x e2 = c2 ec - c3 eb
        S[0, n], S[1, n], S[2, n] = tt, yb, zb
        S[3, n] = tt * tt * inv1 + y * y * inv2 + z * z * inv3
        idx[n] = orig[t]
        if k < 0 or _first(S[3, n], idx[n], S[3, k], idx[k]):
            k = n
        n += 1
    return n, k


@njit(cache=True, error_model="numpy")
def _short_axes(
    blk: Blocks,
    fr: NDArray[np.float64],
    lim: NDArray[np.float64],
    r1: float,
    cand: NDArray[np.int64],
    BT: NDArray[np.float64],
    BR: NDArray[np.float64],
    LB: NDArray[np.float64],
) -> tuple[NDArray[np.float64], float, float]:
    """Step 2 of ``corridor.py``: the ellipsoid's second axis ``e2`` and semi-axes ``r2``, ``r3``
    from the points of the blocks ``cand`` (those meeting the slab ``|t| < r1``).

    Both short axes first (a spheroid) against the point that limits them most, ``s^2 = (yb^2 +
    zb^2) / (1 - t^2/r1^2)`` (at least ``yb^2 + zb^2``: a block's bound), then the third axis
    alone, ``r3^2 = min z^2 / (1 - t^2/r1^2 - y^2/r2^2)`` (at least ``z^2``). Blocks are looked
    into by their bound, until none can do better."""
    P, orig, start, half = blk[0], blk[1], blk[2], blk[4]
    inv1 = 1.0 / (r1 * r1)
    nc = cand.size
    for w in range(nc):
        j = cand[w]
        LB[w] = (
            max(abs(BT[j, 1]) - BR[j, 1], 0.0) ** 2 + max(abs(BT[j, 2]) - BR[j, 2], 0.0) ** 2
        ) * (1.0 - 1e-9)
    best, bi, byb, bzb = np.inf, -1, 0.0, 0.0
    for w in order(LB, nc):
        if LB[w] > best:
            break
        for t in range(start[cand[w]], start[cand[w] + 1]):
            tt, yb, zb, inside = _local(P, t, fr, lim)
            along = tt * tt * inv1
            if inside and along < 1.0:
                s_req2 = (yb * yb + zb * zb) / (1.0 - along)
                if bi < 0 or _first(s_req2, orig[t], best, bi):
                    best, bi, byb, bzb = s_req2, orig[t], yb, zb
    r2, r3 = r1, r1
    e2 = _comb(1.0, fr[2], 0.0, fr[2])
    if best < r1 * r1:
        r2 = max(math.sqrt(best), R_FLOOR)
        rho = math.sqrt(byb * byb + bzb * bzb)
        if rho > 1e-12:
            e2 = _comb(byb / rho, fr[2], bzb / rho, fr[3])
    c2, c3 = _dot(e2, fr[2]), _dot(e2, fr[3])
    inv2 = 1.0 / (r2 * r2)
    e3 = _cross(fr[1], e2)
    for w in range(nc):
        j = cand[w]
        LB[w] = max(abs(-c3 * BT[j, 1] + c2 * BT[j, 2]) - reach(half, j, e3), 0.0) ** 2 * (
            1.0 - 1e-9
        )
    lim3 = np.inf
    for w in order(LB, nc):
        if LB[w] >= lim3:
            break
        for t in range(start[cand[w]], start[cand[w] + 1]):
            tt, yb, zb, inside = _local(P, t, fr, lim)
            y = c2 * yb + c3 * zb
            dd = 1.0 - tt * tt * inv1 - y * y * inv2
            if inside and tt * tt * inv1 < 1.0 and dd > 1e-12:
                z = -c3 * yb + c2 * zb
                lim3 = min(lim3, z * z / dd)
    if lim3 < np.inf:
        r3 = max(min(r1, math.sqrt(lim3)), R_FLOOR)
    return e2, r2, r3


@njit(cache=True, error_model="numpy")
def _plane(
    q: NDArray[np.float64],
    centre: NDArray[np.float64],
    axes: NDArray[np.float64],
    inv: NDArray[np.float64],
    p1: NDArray[np.float64],
    ra: float,
    p2: NDArray[np.float64],
    rb: float,
    d: float,
) -> tuple[NDArray[np.float64], float, float]:
    """Step 3's plane for the obstacle point ``q``: ``(n, b, clear)``, ``n . x <= b`` keeping
    ``clear`` (``d`` unless the protected set is nearer) from ``q``. ``axes`` rows: the
    ellipsoid's axes ``u, e2, e3``; ``inv``: their ``1/r^2``."""
    rel = _comb(1.0, q, -1.0, centre)
    nv = np.zeros(3)
    for i in range(3):
        s = _dot(rel, axes[i]) * inv[i]
        for c in range(3):
            nv[c] += s * axes[i, c]
    nn = math.sqrt(_dot(nv, nv))
    n = _comb(1.0 / nn, nv, 0.0, nv) if nn > 1e-15 else _comb(1.0, axes[1], 0.0, nv)
    b = _dot(n, q) - d
    clear = d
    if _support(n, p1, ra, p2, rb) > b + 1e-12:
        x_k, delta = protected_closest(p1, ra, p2, rb, q)
        if delta > 1e-12:
            n = _comb(1.0 / delta, q, -1.0 / delta, x_k)
            clear = min(d, delta)
            b = _dot(n, q) - clear
        else:  # the obstacle point lies in K: no plane can separate them
            b = _support(n, p1, ra, p2, rb)
            clear = _dot(n, q) - b
    return n, b, clear


@njit(cache=True, error_model="numpy")
def _cut_one(
    obs: NDArray[np.float64],
    blk: Blocks,
    p1: NDArray[np.float64],
    p2: NDArray[np.float64],
    ra: float,
    rb: float,
    local_box: float,
    d: float,
    room_A: NDArray[np.float64],
    room_b: NDArray[np.float64],
    S: NDArray[np.float64],
    idx: NDArray[np.int64],
    U: NDArray[np.int64],
    LB: NDArray[np.float64],
    out_A: NDArray[np.float64],
    out_b: NDArray[np.float64],
    o: int,
) -> tuple[int, float]:
    """One cell into ``out_A[o:]``, ``out_b[o:]`` (room enough); returns ``(rows, deficit)``.

    The same planes as a scan of every point would give, found with the blocks ``blk`` of
    ``point_blocks.blocks``: a block is looked into only when a bound on its points says it may
    hold the point sought (the limiting point of an axis, the next point in cutting order) or when a
    cutting plane passes through its ball; a block wholly beyond a plane is dropped at once.
    Ties go to the point first in the original order, as in a scan. ``S`` ``(4, N)``, ``idx``
    ``(N,)``, ``U`` and ``LB`` ``(nb,)`` are scratch.
    """
    bc, half = blk[3], blk[4]
    nb = bc.shape[0]
    centre = _comb(0.5, p1, 0.5, p2)
    seg = _comb(1.0, p2, -1.0, p1)
    length = math.sqrt(_dot(seg, seg))
    if length > 1e-12:
        u = _comb(1.0 / length, seg, 0.0, seg)
    else:
        u = np.zeros(3)
        u[0] = 1.0
    r1 = max(0.5 * length, R_FLOOR)
    eb = _perpendicular(u)
    fr = _rows(centre, u, eb, _cross(u, eb))  # the box frame: centre and axes u, eb, ec
    h, lim = np.empty(3), np.empty(3)
    for c in range(3):
        h[c] = local_box + (r1 if c == 0 else 0.0)
        lim[c] = h[c] + d

    # 1. local points: the blocks whose ball meets the enlarged box (their points are tested one
    # by one when looked into); block centres in the box frame
    BT = np.empty((nb, 3))  # block centres in the box frame
    BR = np.empty((nb, 3))  # and how far their points reach along u, eb, ec
    nU, nc = 0, 0
    for j in range(nb):
        for c in range(3):
            BT[j, c] = (
                (bc[j, 0] - centre[0]) * fr[c + 1, 0]
                + (bc[j, 1] - centre[1]) * fr[c + 1, 1]
                + (bc[j, 2] - centre[2]) * fr[c + 1, 2]
            )
            BR[j, c] = reach(half, j, fr[c + 1])
        if (
            abs(BT[j, 0]) - BR[j, 0] <= lim[0]
            and abs(BT[j, 1]) - BR[j, 1] <= lim[1]
            and abs(BT[j, 2]) - BR[j, 2] <= lim[2]
        ):
            U[nU] = j
            nU += 1
            nc += abs(BT[j, 0]) - BR[j, 0] < r1
    cand = np.empty(nc, np.int64)
    nc = 0
    for w in range(nU):
        if abs(BT[U[w], 0]) - BR[U[w], 0] < r1:  # the block meets the slab |t| < r1
            cand[nc] = U[w]
            nc += 1

    # 2. the ellipsoid, its long axis the segment
    e2, r2, r3 = _short_axes(blk, fr, lim, r1, cand, BT, BR, LB)
    axes = _rows(u, e2, _cross(u, e2), u)  # (the fourth row unused)
    inv = np.empty(3)
    inv[0], inv[1], inv[2] = 1.0 / (r1 * r1), 1.0 / (r2 * r2), 1.0 / (r3 * r3)
    c2, c3 = _dot(e2, fr[2]), _dot(e2, fr[3])
    ell = (c2, c3, inv[0], inv[1], inv[2])

    # bound on the squared metric of a block's points; the blocks in that order, which every
    # later step keeps
    for w in range(nU):
        j = U[w]
        y = c2 * BT[j, 1] + c3 * BT[j, 2]
        z = -c3 * BT[j, 1] + c2 * BT[j, 2]
        LB[w] = (
            max(abs(BT[j, 0]) - BR[j, 0], 0.0) ** 2 * inv[0]
            + max(abs(y) - reach(half, j, axes[1]), 0.0) ** 2 * inv[1]
            + max(abs(z) - reach(half, j, axes[2]), 0.0) ** 2 * inv[2]
        ) * (1.0 - 1e-9)
    srt = order(LB, nU)
    Us, LBs = np.empty(nU, np.int64), np.empty(nU)
    for w in range(nU):
        Us[w], LBs[w] = U[srt[w]], LB[srt[w]]
    for w in range(nU):
        U[w], LB[w] = Us[w], LBs[w]

    # 3. cutting: nearest remaining point, its tangent plane shrunk by d (or the plane facing it
    # from the protected set), drop every point the plane keeps d away
    no_plane = (0.0, 0.0, 0.0, 1.0)
    n, k = 0, -1
    m = 0
    deficit = 0.0
    head = 0  # U[head:nU]: the blocks not looked into, by their bound
    while True:
        while head < nU and (k < 0 or LB[head] <= S[3, k]):  # until none can hold a point first
            n, k = _expand(U[head], blk, fr, lim, ell, no_plane, S, idx, n, k)
            head += 1
        if k < 0:
            break
        nrm, bb, clear = _plane(obs[idx[k]], centre, axes, inv, p1, ra, p2, rb, d)
        for c in range(3):
            out_A[o + m, c] = nrm[c]
        out_b[o + m] = bb
        m += 1
        deficit = max(deficit, d - clear)
        # keep the points with n . x < bb + clear (less 1e-12), in the box frame
        ct, cy, cz = _dot(nrm, u), _dot(nrm, fr[2]), _dot(nrm, fr[3])
        bound = bb + clear - 1e-12 - _dot(nrm, centre)
        skip = k
        kept = 0
        k = -1
        for i in range(n):
            if i != skip and ct * S[0, i] + cy * S[1, i] + cz * S[2, i] < bound:
                S[0, kept], S[1, kept], S[2, kept], S[3, kept] = S[0, i], S[1, i], S[2, i], S[3, i]
                idx[kept] = idx[i]
                if k < 0 or _first(S[3, kept], idx[kept], S[3, k], idx[k]):
                    k = kept
                kept += 1
        n = kept
        plane = (ct, cy, cz, bound)
        v = head
        for w in range(head, nU):
            j = U[w]
            sj = ct * BT[j, 0] + cy * BT[j, 1] + cz * BT[j, 2]
            rj = reach(half, j, nrm)
            if sj - rj >= bound:
                continue  # wholly beyond the plane
            if sj + rj < bound:
                U[v], LB[v] = j, LB[w]  # wholly kept
                v += 1
            else:
                n, k = _expand(j, blk, fr, lim, ell, plane, S, idx, n, k)
        nU = v

    # the local box's faces (they hold K by construction: local_box > overlap_radius; guard
    # round-off only), then the room faces that cut the box, moved out to K where needed
    for j in range(6):
        ax = _comb(1.0 if j < 3 else -1.0, fr[j % 3 + 1], 0.0, u)
        for c in range(3):
            out_A[o + m, c] = ax[c]
        out_b[o + m] = max(_dot(ax, centre) + h[j % 3], _support(ax, p1, ra, p2, rb))
        m += 1
    for r in range(room_A.shape[0]):
        a = room_A[r]
        top = _dot(a, centre)  # max over the box
        for c in range(3):
            top += abs(_dot(a, fr[c + 1])) * h[c]
        if top <= room_b[r]:
            continue  # the whole local box is inside: redundant
        hk = _support(a, p1, ra, p2, rb)
        for c in range(3):
            out_A[o + m, c] = a[c]
        out_b[o + m] = max(room_b[r], hk)
        deficit = max(deficit, hk - room_b[r])
        m += 1
    return m, deficit


@njit(cache=True, error_model="numpy")
def cells(
    obs: NDArray[np.float64],
    P1: NDArray[np.float64],
    P2: NDArray[np.float64],
    RA: NDArray[np.float64],
    RB: NDArray[np.float64],
    local_box: float,
    d: float,
    room_lo: NDArray[np.float64],
    room_hi: NDArray[np.float64],
    prune: bool,
    edge: float = BLOCK_EDGE,
) -> tuple[
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.int64],
    NDArray[np.float64],
    NDArray[np.float64],
]:
    """Cells of the segments ``P1[s] P2[s]`` ``(k, 3)`` [m] among the points ``obs`` ``(N, 3)``
    (protected balls of radii ``RA[s]``, ``RB[s]`` at the ends) in the room ``room_lo <= x <=
    room_hi`` (already shrunk by the robot radius): returns ``(A, b, off, deficit, worst)``,
    cell ``s`` being ``A[off[s]:off[s+1]] x <= b[off[s]:off[s+1]]`` (only the rows that support
    a facet when ``prune``), with its clearance shortfall ``deficit[s]`` [m] (see
    ``corridor.py``) and ``worst[s]``, the smallest margin of its segment's ends [m]. ``edge``
    [m]: the blocks' grid (any value gives the same cells; ``inf``: one block, a plain scan)."""
    k = P1.shape[0]
    N = obs.shape[0]
    room_A = np.zeros((6, 3))  # the rows of Polytope.box: +e_x, +e_y, +e_z, -e_x, -e_y, -e_z
    room_b = np.empty(6)
    for c in range(3):
        room_A[c, c], room_A[c + 3, c] = 1.0, -1.0
        room_b[c], room_b[c + 3] = room_hi[c], -room_lo[c]
    blk = blocks(obs, room_lo, room_hi, edge)
    S = np.empty((4, N))
    idx = np.empty(N, np.int64)
    U = np.empty(blk[3].shape[0], np.int64)
    LB = np.empty(blk[3].shape[0])
    cap = k * 24 + 16
    A = np.empty((cap, 3))
    b = np.empty(cap)
    off = np.zeros(k + 1, np.int64)
    deficit = np.zeros(k)
    worst = np.zeros(k)
    keep = np.empty(N + 6 + room_A.shape[0], np.bool_)
    for s in range(k):
        o = off[s]
        need = o + N + 6 + room_A.shape[0]  # at most one row per point, the box, the room
        if need > cap:
            cap = max(2 * cap, need)
            A2 = np.empty((cap, 3))
            b2 = np.empty(cap)
            for r in range(o):
                A2[r, 0], A2[r, 1], A2[r, 2], b2[r] = A[r, 0], A[r, 1], A[r, 2], b[r]
            A, b = A2, b2
        m, deficit[s] = _cut_one(
            obs,
            blk,
            P1[s],
            P2[s],
            RA[s],
            RB[s],
            local_box,
            d,
            room_A,
            room_b,
            S,
            idx,
            U,
            LB,
            A,
            b,
            o,
        )
        for r in range(m):
            keep[r] = True
        if prune:
            prune_rows(A[o : o + m], b[o : o + m], 0, m, keep)
        kept = o
        for r in range(o, o + m):
            if keep[r - o]:
                A[kept, 0], A[kept, 1], A[kept, 2], b[kept] = A[r, 0], A[r, 1], A[r, 2], b[r]
                kept += 1
        off[s + 1] = kept
        w = np.inf
        for r in range(o, kept):
            w = min(w, b[r] - _dot(A[r], P1[s]), b[r] - _dot(A[r], P2[s]))
        worst[s] = w
    return A[: off[k]], b[: off[k]], off, deficit, worst


# --------------------------------------------------------------------------- overlap
@njit(cache=True, error_model="numpy")
def overlap_radii(
    A: NDArray[np.float64],
    b: NDArray[np.float64],
    off: NDArray[np.int64],
    pairs: NDArray[np.int64],
    points: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """For each ``i`` in ``pairs``: the Chebyshev ball of cell ``i`` ∩ cell ``i + 1``, started at
    ``points[i]``. Returns ``(radius (len,), ok (len,))``."""
    rad = np.empty(pairs.size)
    ok = np.empty(pairs.size, np.bool_)
    for t in range(pairs.size):
        i = pairs[t]
        _, rad[t], ok[t] = chebyshev(A[off[i] : off[i + 2]], b[off[i] : off[i + 2]], points[i])
    return rad, ok


# --------------------------------------------------------------------------- start-up
def warm_up() -> int:
    """Load (or compile) every kernel on a tiny two-cell corridor; returns its row count."""
    obs = np.array([[0.5, 0.6, 0.0], [1.5, -0.6, 0.2]])
    P = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.1, 0.0]])
    zero = np.zeros(2)
    A, b, off, _, _ = cells(
        obs, P[:-1], P[1:], zero, zero, 1.0, 0.2, np.full(3, -1.5), np.full(3, 1.5), True
    )
    overlap_radii(A, b, off, np.arange(1), P[1:])
    protected_closest(P[0], 0.1, P[1], 0.2, obs[0])
    return int(off[-1])
