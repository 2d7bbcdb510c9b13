"""The verifier's broad phase: which (sample, obstacle) pairs its collision check measures.

Part of the independent verifier (``verify.py``), and like it sharing no code with the planner's
stages (corridor, trajectories, collision loop): bounding boxes and signed distances to the boxes
of ``verify_distance``, in numpy.

Cost grows with the obstacles near the robot, not with all of them, and the result is the same as
over every pair. Per phase (flying, near-task), each sample's robot lies in a known axis-aligned
box: the base point grown by ``r_S`` for the sphere; for the real shape the rotor disk's exact
bounding box about the base (half width ``r_S sqrt(1 - n_a^2) + (thickness/2) |n_a|`` along world
axis ``a``) joined with the polyhedron's vertices'. The Euclidean gap ``g`` between that box and an
obstacle's world bounding box is at most their signed distance whenever ``g > 0``. The horizon is
``h = max(U, 0) + CULL_SLACK`` (1e-9 m, the rounding of the gaps), with ``U`` an upper bound of the
phase's minimum: the exact distance from the base (a point of every model) to the ``CULL_NEAREST``
obstacles nearest each group of ``CULL_GROUP`` consecutive samples by gap, less ``r_S`` for the
sphere. A pair with ``g > h`` (less ``r_S`` for the sphere) then has a distance above ``h``: above
the phase's minimum and above 0, so it changes neither ``min_clearance_by_phase``, nor the worst
pair, nor any contact, and is left out. Groups are culled first by the gap of their joint box (at
most every member's), then each sample. What stays is measured exactly, in chunks of at most
``PAIR_CHUNK`` pairs, so memory is bounded too. ``tests/test_verify_broad_phase.py`` checks the
report equals the one over every pair on random scenes and plans.
"""

from __future__ import annotations

import math
from typing import Iterable, Iterator

import numpy as np

from planner_core.verify_distance import Boxes, sdf_pairs

CULL_GROUP = 64
"""Consecutive samples of one phase whose joint bounding box the broad phase tests first."""
CULL_NEAREST = 3
"""Obstacles per group (the nearest by bounding box) whose exact distances give the broad phase's
horizon."""
CULL_SLACK = 1e-9
"""Allowance [m] on the horizon for the rounding of bounding-box gaps (about 1e-12 m at coordinates
of a few km)."""
BROAD_BLOCK = 4_000_000
"""Most (group, obstacle) gaps the broad phase holds at once."""
PAIR_CHUNK = 200_000
"""Most (sample, obstacle) pairs the exact distances hold at once (about 1 kB each at the peak):
memory stays bounded however many obstacles crowd the robot."""

_Blocks = Iterable[tuple[int, np.ndarray]]
"""Gaps of groups to obstacles, a block at a time: ``(first group, gaps (g, n) [m])``."""


def aabb_gaps(lo: np.ndarray, hi: np.ndarray, box_lo: np.ndarray, box_hi: np.ndarray) -> np.ndarray:
    """Euclidean gaps [m] between axis-aligned boxes ``lo``, ``hi`` (..., 3) and ``box_lo``,
    ``box_hi`` (..., 3) (broadcasting; 0 where they overlap): at most the distance of any shapes
    inside them."""
    s: np.ndarray | None = None
    for a in range(3):
        g = np.subtract(box_lo[..., a], hi[..., a])
        np.maximum(g, lo[..., a] - box_hi[..., a], out=g)
        np.maximum(g, 0.0, out=g)
        np.multiply(g, g, out=g)
        s = g if s is None else np.add(s, g, out=s)
    assert s is not None  # the sum over the three axes
    gaps: np.ndarray = np.sqrt(s, out=s)
    return gaps


def _pair_gaps(
    lo: np.ndarray, hi: np.ndarray, boxes: Boxes, k: np.ndarray, j: np.ndarray
) -> np.ndarray:
    """``aabb_gaps(lo[k], hi[k], boxes.lo[j], boxes.hi[j])`` [m] for the pairs ``(k, j)``, with
    ``lo``, ``hi`` axis-major (3, m): 1-D gathers per axis, the same operations in the same
    order, so the same bits."""
    s: np.ndarray | None = None
    for a in range(3):
        g = np.subtract(boxes.loT[a][j], hi[a][k])
        np.maximum(g, lo[a][k] - boxes.hiT[a][j], out=g)
        np.maximum(g, 0.0, out=g)
        np.multiply(g, g, out=g)
        s = g if s is None else np.add(s, g, out=s)
    assert s is not None  # the sum over the three axes
    gaps: np.ndarray = np.sqrt(s, out=s)
    return gaps


def _group_gaps(glo: np.ndarray, ghi: np.ndarray, boxes: Boxes) -> Iterator[tuple[int, np.ndarray]]:
    """The gaps (g, n) [m] of ``g`` group bounding boxes to every obstacle's, a block of groups at a
    time: yields ``(first group, gaps)`` with at most ``BROAD_BLOCK`` gaps each."""
    step = max(1, BROAD_BLOCK // max(len(boxes), 1))
    for g0 in range(0, len(glo), step):
        yield (
            g0,
            aabb_gaps(
                glo[g0 : g0 + step, None], ghi[g0 : g0 + step, None], boxes.lo[None], boxes.hi[None]
            ),
        )


def _members(starts: np.ndarray, sizes: np.ndarray) -> np.ndarray:
    """The samples of the groups that start at ``starts`` with ``sizes`` members, in order."""
    k: np.ndarray = (
        np.repeat(starts, sizes)
        + np.arange(int(sizes.sum()))
        - np.repeat(np.cumsum(sizes) - sizes, sizes)
    )
    return k


def _horizon_upper(
    p: np.ndarray,
    blocks: _Blocks,
    starts: np.ndarray,
    sizes: np.ndarray,
    reach: float,
    boxes: Boxes,
) -> float:
    """``U`` [m], an upper bound of the phase's minimum: the least signed distance of the base
    points ``p`` of each group (``starts``, ``sizes``) to its ``CULL_NEAREST`` nearest obstacles by
    gap (``blocks``), less ``reach``."""
    n = len(boxes)
    upper = math.inf
    near = min(CULL_NEAREST, n)
    for g0, gaps in blocks:
        js = (
            np.argpartition(gaps, near - 1, axis=1)[:, :near]
            if near < n
            else np.broadcast_to(np.arange(n), (len(gaps), n))
        )
        g = g0 + np.arange(len(gaps))
        k = _members(starts[g], sizes[g])  # every sample of the groups, against their nearest boxes
        jj = np.repeat(js, sizes[g], axis=0).T  # (near, samples): rows as long as the samples
        d = sdf_pairs(p[k], boxes, jj)
        upper = min(upper, float(d.min()) - reach)
    return upper


def _pairs_within(
    blocks: _Blocks,
    starts: np.ndarray,
    sizes: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    boxes: Boxes,
    limit: float,
) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """The (sample, obstacle) pairs whose bounding boxes (``lo``, ``hi``, axis-major (3, m); the
    obstacles') are at most ``limit`` [m] apart, their groups' (``blocks``) first: chunks
    ``(k, j)`` of at most about ``PAIR_CHUNK`` pairs."""
    pending_k: list[np.ndarray] = []
    pending_j: list[np.ndarray] = []
    count = 0
    for g0, gaps in blocks:
        gi, gj = np.nonzero(gaps <= limit)
        gi += g0
        # (group, obstacle) pairs into (sample, obstacle) pairs, at most about PAIR_CHUNK at once
        cut = np.searchsorted(
            np.cumsum(sizes[gi]), np.arange(PAIR_CHUNK, int(sizes[gi].sum()), PAIR_CHUNK)
        )
        for part_i, part_j in zip(np.split(gi, cut), np.split(gj, cut)):
            cnt = sizes[part_i]
            kk = _members(starts[part_i], cnt)
            jj = np.repeat(part_j, cnt)
            keep = _pair_gaps(lo, hi, boxes, kk, jj) <= limit
            pending_k.append(kk[keep])
            pending_j.append(jj[keep])
            count += int(keep.sum())
            if count >= PAIR_CHUNK:
                yield np.concatenate(pending_k), np.concatenate(pending_j)
                pending_k, pending_j, count = [], [], 0
    if count:
        yield np.concatenate(pending_k), np.concatenate(pending_j)


def candidate_pairs(
    p: np.ndarray, lo: np.ndarray, hi: np.ndarray, reach: float, boxes: Boxes, cull: bool
) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """The broad phase of one phase's samples: the robot of sample ``k`` lies within ``reach`` [m]
    of the box ``lo[k] .. hi[k]`` (a point and ``r_S`` for the sphere; the exact bounding box of
    rotor disk and shape polyhedron, and 0, near a task), and ``p[k]`` is a point of it (the base).

    The horizon ``h = max(U, 0) + CULL_SLACK`` with ``U`` an upper bound of the phase's minimum
    signed distance: the distance from the base to the nearest few obstacles of each group of
    ``CULL_GROUP`` consecutive samples (by bounding-box gap), less ``reach``. A pair whose gap,
    less ``reach``, exceeds ``h`` has a signed distance above ``h``, so above the phase's minimum
    and above 0 (no contact): it cannot change the minimum, its place or any collision, and is
    left out (groups first, by their joint bounding box, then samples). ``cull=False`` keeps every
    pair (``h`` infinite). Yields chunks ``(k, j)`` of at most about ``PAIR_CHUNK`` pairs."""
    m, n = len(p), len(boxes)
    starts = np.arange(0, m, CULL_GROUP)
    sizes = np.diff(np.append(starts, m))
    glo, ghi = np.minimum.reduceat(lo, starts, axis=0), np.maximum.reduceat(hi, starts, axis=0)
    blocks: _Blocks = _group_gaps(glo, ghi, boxes)
    if len(glo) * n <= BROAD_BLOCK:  # one block: computed once for both passes
        blocks = list(blocks)
    if cull:
        first = blocks if isinstance(blocks, list) else _group_gaps(glo, ghi, boxes)
        upper = _horizon_upper(p, first, starts, sizes, reach, boxes)
        limit = max(upper, 0.0) + CULL_SLACK + reach
    else:
        limit = math.inf
    lo_t, hi_t = np.ascontiguousarray(lo.T), np.ascontiguousarray(hi.T)  # for _pair_gaps
    yield from _pairs_within(blocks, starts, sizes, lo_t, hi_t, boxes, limit)
