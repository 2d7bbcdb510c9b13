"""Tests of planner_core.search: A* optimality, pruning, shortcuts, legs and their error
messages."""

from __future__ import annotations

import heapq
import math
import re
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner_core.errors import Margin, PlanningError
from planner_core.grid import build_grid
from planner_core.search import astar, path_cost, plan_legs, prune_path, shortcut, warm_up

OFFSETS = [
    (a, b, c) for a in (-1, 0, 1) for b in (-1, 0, 1) for c in (-1, 0, 1) if (a, b, c) != (0, 0, 0)
]


def box(name, center, size, yaw=0.0):
    return SimpleNamespace(name=name, center=tuple(center), size=tuple(size), yaw=yaw)


def _move_ok(free, p, d, corner_cutting):
    q = tuple(p[i] + d[i] for i in range(3))
    if not all(0 <= q[i] < free.shape[i] for i in range(3)) or not free[q]:
        return False
    if corner_cutting:
        return True
    for a in {0, d[0]}:
        for b in {0, d[1]}:
            for c in {0, d[2]}:
                if not free[p[0] + a, p[1] + b, p[2] + c]:
                    return False
    return True


def dijkstra(free, start, goal, corner_cutting):
    """Reference: plain Dijkstra over the same moves; the cost in cells, or None."""
    dist = {start: 0.0}
    heap = [(0.0, start)]
    while heap:
        d, p = heapq.heappop(heap)
        if p == goal:
            return d
        if d > dist[p]:
            continue
        for o in OFFSETS:
            if _move_ok(free, p, o, corner_cutting):
                q = (p[0] + o[0], p[1] + o[1], p[2] + o[2])
                nd = d + math.sqrt(o[0] ** 2 + o[1] ** 2 + o[2] ** 2)
                if nd < dist.get(q, math.inf):
                    dist[q] = nd
                    heapq.heappush(heap, (nd, q))
    return None


def _check_path(free, path, start, goal, corner_cutting):
    assert path.dtype == np.int64 and path.shape[1] == 3
    assert tuple(path[0]) == start and tuple(path[-1]) == goal
    for p, q in zip(path[:-1], path[1:]):
        d = tuple(int(x) for x in q - p)
        assert d in OFFSETS
        assert _move_ok(free, tuple(int(x) for x in p), d, corner_cutting)


def test_warm_up_runs():
    # The shortcut of a path around the blocked centre of a 3x3x3 grid keeps its ends and the corner
    # it needs.
    assert 2 <= warm_up() <= 4


def test_known_costs_in_empty_grid():
    free = np.ones((5, 5, 5), dtype=bool)
    p = astar(free, (0, 0, 0), (4, 4, 4))
    assert len(p) == 5 and path_cost(p) == pytest.approx(4 * math.sqrt(3))
    p = astar(free, (0, 0, 0), (4, 2, 0))
    assert path_cost(p) == pytest.approx(2 * math.sqrt(2) + 2)
    p = astar(free, (1, 2, 3), (1, 2, 3))
    assert p.tolist() == [[1, 2, 3]]


def test_corner_cutting_rule():
    free = np.ones((2, 2, 1), dtype=bool)
    free[1, 0, 0] = free[0, 1, 0] = False  # a diagonal pair of blocked cells
    assert astar(free, (0, 0, 0), (1, 1, 0)) is None
    assert astar(free, (0, 0, 0), (1, 1, 0), corner_cutting=True).tolist() == [[0, 0, 0], [1, 1, 0]]


def test_walled_off_and_blocked_ends_return_none():
    free = np.ones((8, 8, 8), dtype=bool)
    free[4] = False
    assert astar(free, (0, 0, 0), (7, 7, 7)) is None
    free[4, 3, 3] = True  # one hole
    p = astar(free, (0, 0, 0), (7, 7, 7))
    assert p is not None and [3, 3] in p[:, 1:].tolist()
    free[0, 0, 0] = False
    assert astar(free, (0, 0, 0), (7, 7, 7)) is None
    with pytest.raises(ValueError, match="outside the grid"):
        astar(free, (0, 0, 8), (7, 7, 7))


@settings(max_examples=40, deadline=None)
@given(
    shape=st.tuples(st.integers(2, 7), st.integers(2, 7), st.integers(1, 4)),
    density=st.floats(0.0, 0.45),
    seed=st.integers(0, 2**31 - 1),
    corner_cutting=st.booleans(),
)
def test_astar_cost_matches_dijkstra(shape, density, seed, corner_cutting):
    rng = np.random.default_rng(seed)
    free = rng.random(shape) >= density
    cells = np.argwhere(free)
    if len(cells) < 2:
        return
    s, t = (tuple(int(x) for x in cells[i]) for i in rng.choice(len(cells), 2, replace=False))
    ref = dijkstra(free, s, t, corner_cutting)
    path = astar(free, s, t, corner_cutting=corner_cutting)
    if ref is None:
        assert path is None
    else:
        assert path is not None
        _check_path(free, path, s, t, corner_cutting)
        assert path_cost(path) == pytest.approx(ref, abs=1e-9)


def test_prune_keeps_endpoints_and_corners_only():
    line = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 0, 0]], dtype=float)
    assert prune_path(line).tolist() == [[0, 0, 0], [3, 0, 0]]
    ell = np.array(
        [[0, 0, 0], [1, 0, 0], [2, 0, 0], [2, 1, 0], [2, 2, 0], [3, 3, 1], [4, 4, 2]], dtype=float
    )
    assert prune_path(ell).tolist() == [[0, 0, 0], [2, 0, 0], [2, 2, 0], [4, 4, 2]]
    dup = np.array([[0, 0, 0], [0, 0, 0], [1, 1, 1], [2, 2, 2], [2, 2, 2]], dtype=float)
    assert prune_path(dup).tolist() == [[0, 0, 0], [2, 2, 2]]
    back = np.array([[0, 0, 0], [2, 0, 0], [1, 0, 0]], dtype=float)  # a reversal is a corner
    assert prune_path(back).tolist() == back.tolist()
    assert prune_path(line[:2]).tolist() == line[:2].tolist()


def _segment_hits(free, a, b):
    """Dense check in cell coordinates: any sample of segment a-b in a blocked cell."""
    for t in np.linspace(0.0, 1.0, 400):
        p = np.floor((1 - t) * (a + 0.5) + t * (b + 0.5)).astype(int)
        if not free[tuple(p)]:
            return True
    return False


def test_shortcut_keeps_ends_and_stays_free():
    free = np.ones((30, 30, 6), dtype=bool)
    free[10:12, 0:22, :] = False
    free[18:20, 8:30, :] = False
    path = astar(free, (2, 2, 2), (27, 27, 3))
    short = shortcut(free, path)
    assert tuple(short[0]) == (2, 2, 2) and tuple(short[-1]) == (27, 27, 3)
    assert 2 < len(short) < len(prune_path(path.astype(float)))
    assert path_cost(short) <= path_cost(path) + 1e-9
    rows = {tuple(r) for r in path.tolist()}
    assert all(tuple(r) in rows for r in short.tolist())
    for a, b in zip(short[:-1], short[1:]):
        assert not _segment_hits(free, a, b)
    assert shortcut(
        np.ones((9, 9, 9), dtype=bool), astar(np.ones((9, 9, 9), dtype=bool), (0, 0, 0), (8, 3, 5))
    ).shape == (2, 3)


# --------------------------------------------------------------------------- plan_legs

R = 0.3  # robot radius of these tests [m]


@pytest.fixture(scope="module")
def room():
    """A 4 x 4 x 2 m room at 0.1 m: a wall across x = 2 with a door, a pillar, and a closed cage."""
    cage = [  # hollow box around (3.2, 3.2, 1.0): walls 0.1 m thick, inner space 0.8 m
        box("cage-floor", (3.2, 3.2, 0.45), (1.1, 1.1, 0.1)),
        box("cage-roof", (3.2, 3.2, 1.55), (1.1, 1.1, 0.1)),
        box("cage-w", (2.7, 3.2, 1.0), (0.1, 1.1, 1.2)),
        box("cage-e", (3.7, 3.2, 1.0), (0.1, 1.1, 1.2)),
        box("cage-s", (3.2, 2.7, 1.0), (1.1, 0.1, 1.2)),
        box("cage-n", (3.2, 3.7, 1.0), (1.1, 0.1, 1.2)),
    ]
    obstacles = [
        box("wall-a", (2.0, 0.9, 1.0), (0.1, 1.8, 2.0)),
        box("wall-b", (2.0, 3.3, 1.0), (0.1, 1.4, 2.0)),  # a door between y 1.8 and 2.6
        box("pillar", (1.0, 3.0, 1.0), (0.4, 0.4, 2.0), math.radians(20)),
        *cage,
    ]
    g = build_grid((0, 0, 0), (4, 4, 2), 0.1, obstacles)
    return g, ~g.inflate(R)


def test_plan_legs_paths_start_and_end_at_the_waypoints(room):
    g, free = room
    wps = [(0.5, 0.5, 1.0), (3.0, 0.8, 0.9), (0.43, 1.27, 1.31)]
    legs = plan_legs(
        g, free, wps, ["start", "the pick at [3.00, 0.80, 0.90]", "end"], robot_radius=R
    )
    assert len(legs) == 2
    for leg, a, b in zip(legs, wps[:-1], wps[1:]):
        assert leg.shape[1] == 3 and len(leg) >= 3  # the wall forces a detour through the door
        assert np.array_equal(leg[0], a) and np.array_equal(leg[-1], b)
        for p in leg[1:-1]:
            assert free[g.index_of(p)]
        # Every piece stays in free cells (dense check).
        for p, q in zip(leg[:-1], leg[1:]):
            for t in np.linspace(0, 1, 200):
                assert free[g.index_of((1 - t) * p + t * q)]
    plain = plan_legs(g, free, wps[:2], ["start", "x"], use_shortcut=False)[0]
    assert np.array_equal(plain[0], wps[0]) and len(plain) >= len(legs[0])


def _fail(room, wps, labels=("start", "the pick at [0.00, 2.00, 1.72]"), radius=R):
    g, free = room
    with pytest.raises(PlanningError) as e:
        plan_legs(g, free, wps, list(labels), robot_radius=radius)
    assert e.value.failure.stage == "path"
    return e.value.failure


def test_error_goal_inside_an_obstacle(room):
    f = _fail(room, [(0.5, 0.5, 1.0), (1.0, 3.0, 1.0)])
    assert f.reason == (
        "no path from start to the pick at [0.00, 2.00, 1.72]: the pick at [0.00, 2.00, 1.72] is "
        'inside obstacle "pillar" (0.200 m deep)'
    )
    assert f.obstacle == "pillar" and f.point == (1.0, 3.0, 1.0)


def test_error_goal_within_the_robot_radius(room):
    f = _fail(room, [(0.5, 0.5, 1.0), (1.0, 2.6, 1.0)])
    assert f.obstacle == "pillar"
    c = f.details["clearance"]
    assert 0.0 < c < R and f.details["required"] == R
    assert (
        f'is {c:.3f} m from obstacle "pillar", closer than the robot radius 0.300 m, '
        f"{R - c:.3f} m short" in f.reason
    )
    assert f.reason.startswith("no path from start to the pick at")


def test_error_walled_off_goal(room):
    f = _fail(
        room, [(0.5, 0.5, 1.0), (3.2, 3.2, 1.0)], labels=("the place at [0.50, 0.50, 1.00]", "end")
    )
    assert f.reason.startswith(
        "no path from the place at [0.50, 0.50, 1.00] to end: end [3.20, 3.20, 1.00] is enclosed "
        "by obstacles "
    )
    assert "keeping the robot radius 0.300 m: its free region" in f.reason
    assert "not connected to the place at [0.50, 0.50, 1.00]" in f.reason
    assert re.search(r"cells, from \[[-0-9., ]+\] to \[[-0-9., ]+\]\)", f.reason), f.reason
    assert set(f.details["enclosing_obstacles"]) == {
        "cage-floor",
        "cage-roof",
        "cage-w",
        "cage-e",
        "cage-s",
        "cage-n",
    }
    assert '"cage-s"' in f.reason and '"cage-n"' in f.reason
    assert f.obstacle.startswith("cage-") and f.point == (3.2, 3.2, 1.0)
    # The same leg the other way round names the enclosed end again.
    f = _fail(room, [(3.2, 3.2, 1.0), (0.5, 0.5, 1.0)])
    assert "start [3.20, 3.20, 1.00] is enclosed" in f.reason


def test_error_outside_the_bounds(room):
    f = _fail(
        room, [(0.5, 0.5, 1.0), (0.5, 0.5, 1.0), (4.5, 1.0, 1.0)], labels=("start", "a", "end")
    )
    assert f.reason == (
        "no path from a to end: end [4.50, 1.00, 1.00] is outside the room [0.00, 0.00, 0.00] .. "
        "[4.00, 4.00, 2.00] (by 0.500 m)"
    )
    assert f.point == (4.5, 1.0, 1.0) and f.details["leg"] == 1


def test_error_start_inside_an_obstacle_and_bad_arguments(room):
    g, free = room
    f = _fail(room, [(2.0, 0.5, 1.0), (0.5, 0.5, 1.0)])
    assert 'start [2.00, 0.50, 1.00] is inside obstacle "wall-a" (0.050 m deep)' in f.reason
    with pytest.raises(ValueError):
        plan_legs(g, free, [(0.5, 0.5, 1.0)] * 2, ["start"])


def test_error_blocked_by_the_cell_centre_inflation_beyond_the_radius():
    # The box reaches 2 cm into cell 10 (centre 1.05 m); cell 13 (centre 1.35 m) is inflated by
    # r = 0.3 m, although the point 1.39 m lies 0.37 m from the box: the message must not claim
    # "within".
    g = build_grid((0, 0, 0), (2, 1, 1), 0.1, [box("slab", (0.51, 0.5, 0.5), (1.02, 1.0, 1.0))])
    with pytest.raises(PlanningError) as e:
        plan_legs(
            g,
            ~g.inflate(0.3),
            [(1.8, 0.5, 0.5), (1.39, 0.5, 0.5)],
            ["start", "end"],
            robot_radius=0.3,
        )
    assert (
        'end [1.39, 0.50, 0.50] is 0.370 m from obstacle "slab", clear of the robot radius '
        "0.300 m, but the centre of its 0.1 m grid cell is not"
    ) in str(e.value)


def test_a_margin_says_what_it_is_made_of():
    """Issue 17: the pipeline's search keeps r_S plus the corridor's margins, and a message that
    called that sum "the robot radius 0.570711 m" contradicted the documented 0.50 m. Given a
    ``Margin``, the message names each part and the number that failed."""
    g = build_grid((0, 0, 0), (4, 2, 2), 0.2, [box("crate", (2.0, 1.0, 1.0), (0.4, 0.4, 0.4))])
    margin = Margin(
        (
            ("the robot's sphere r_S", 0.5),
            ("half the diagonal of the 0.1 m face-point lattice", 0.1 / math.sqrt(2.0)),
            ("the corridor overlap radius", 0.05),
        )
    )
    assert margin.total == pytest.approx(0.620711, abs=1e-6) and float(margin) == margin.total
    free = ~g.inflate_exact(margin.total)
    with pytest.raises(PlanningError) as e:
        plan_legs(
            g,
            free,
            [(0.5, 1.0, 1.0), (2.0, 1.0, 1.55)],
            ["start", "the hover point above the pick"],
            robot_radius=margin,
        )
    f = e.value.failure
    reason = f.reason
    assert "0.570711" not in reason and "0.620711" not in reason
    assert (
        'the hover point above the pick [2.00, 1.00, 1.55] is 0.350 m from obstacle "crate", '
        "closer than the clearance of 0.621 m the path keeps (the robot's sphere r_S 0.500 m + "
        "half the diagonal of the 0.1 m face-point lattice 0.071 m + the corridor overlap radius "
        "0.050 m), 0.271 m short"
    ) in reason, reason
    assert f.obstacle == "crate" and f.details["required"] == pytest.approx(margin.total)


# --------------------------------------------------------------------------- the kernel's order


def _reference_astar(free, s, t, corner_cutting):
    """The search the kernel implements, in plain python: the indexed binary heap keyed on
    ``(g + h, h)`` with decrease-key, the moves in ``OFFSETS`` order, the Euclidean heuristic.
    Returns ``(path or None, expanded nodes)``; equal-cost paths are many on a 26-connected grid,
    so agreeing with it cell for cell pins the kernel's order of expansion and its ties."""
    hn, hf, hh, pos, g, parent = [], [], [], {}, {s: 0.0}, {}

    def before(a, b):
        return hf[a] < hf[b] or (hf[a] == hf[b] and hh[a] < hh[b])

    def swap(a, b):
        hn[a], hn[b], hf[a], hf[b], hh[a], hh[b] = hn[b], hn[a], hf[b], hf[a], hh[b], hh[a]
        pos[hn[a]], pos[hn[b]] = a, b

    def sift(i, down):
        while True:
            if down:
                c = 2 * i + 1
                if c >= len(hn):
                    return
                c += int(c + 1 < len(hn) and before(c + 1, c))
                a, b = c, i
            else:
                if i == 0:
                    return
                a, b = i, (i - 1) >> 1
            if not before(a, b):
                return
            swap(a, b)
            i = a if down else b

    def h(c):
        return math.sqrt(float(sum((c[i] - t[i]) ** 2 for i in range(3))))

    hn, hf, hh, pos[s] = [s], [h(s)], [h(s)], 0
    expanded = 0
    while hn:
        node = hn[0]
        pos[node] = -2
        last = (hn.pop(), hf.pop(), hh.pop())
        if hn:
            hn[0], hf[0], hh[0] = last
            pos[last[0]] = 0
            sift(0, True)
        expanded += 1
        if node == t:
            path = [t]
            while path[-1] != s:
                path.append(parent[path[-1]])
            return np.array(path[::-1]), expanded
        for d in OFFSETS:
            q = tuple(node[i] + d[i] for i in range(3))
            if pos.get(q, -1) == -2 or not _move_ok(free, node, d, corner_cutting):
                continue
            ng = g[node] + math.sqrt(float(d[0] ** 2 + d[1] ** 2 + d[2] ** 2))
            if ng >= g.get(q, math.inf):
                continue
            g[q], parent[q] = ng, node
            i = pos.get(q, -1)
            if i < 0:
                i, pos[q] = len(hn), len(hn)
                hn.append(q), hf.append(0.0), hh.append(0.0)
            hf[i], hh[i] = ng + h(q), h(q)
            sift(i, False)
    return None, expanded


@settings(max_examples=60, deadline=None)
@given(
    shape=st.tuples(st.integers(1, 9), st.integers(1, 9), st.integers(1, 6)),
    density=st.floats(0.0, 0.5),
    seed=st.integers(0, 2**31 - 1),
    corner_cutting=st.booleans(),
)
def test_astar_expands_as_the_reference_search(shape, density, seed, corner_cutting):
    """The compiled kernel (reused work arrays, inlined heap) returns the reference search's path,
    cell for cell, after as many expansions; searches on other grids in between change nothing."""
    rng = np.random.default_rng(seed)
    free = rng.random(shape) >= density
    cells = np.argwhere(free)
    if len(cells) < 1:
        return
    s, t = (tuple(int(x) for x in cells[i]) for i in rng.integers(0, len(cells), 2))
    astar(rng.random((4, 5, 3)) > 0.3, (0, 0, 0), (3, 4, 2))  # other work arrays in between
    ref, expanded = _reference_astar(free, s, t, corner_cutting)
    got, n = astar(free, s, t, corner_cutting=corner_cutting, return_expanded=True)
    assert n == expanded
    assert (got is None) if ref is None else np.array_equal(got, ref)


def _room_free():
    grid = build_grid(
        (0.0, 0.0, 0.0),
        (4.0, 3.6, 2.0),
        0.1,
        [
            box("wall", (2.0, 1.0, 1.0), (0.2, 2.0, 2.0)),
            box("pillar", (1.0, 2.5, 1.0), (0.4, 0.4, 2.0), yaw=0.4),
            box("shelf", (3.0, 2.4, 1.2), (1.0, 0.3, 0.1)),
        ],
    )
    return ~grid.inflate(0.25)


def test_astar_matches_the_reference_on_a_room_and_restarts_a_full_heap():
    """On a room-sized grid (thousands of expansions) the kernel agrees with the reference search;
    a heap too small for the open list makes the search start again with a larger one, and it
    returns the same path after as many expansions, leaving the work arrays clean (every cost
    infinite, every heap position -1) for the next search."""
    from planner_core.search import _search, _Work

    free = _room_free()
    s, t = (2, 2, 10), (37, 33, 9)
    assert free[s] and free[t]
    ref, expanded = _reference_astar(free, s, t, False)
    assert ref is not None and expanded > 1000
    got, n = astar(free, s, t, return_expanded=True)
    assert n == expanded and np.array_equal(got, ref)
    small = _Work(free.size, 2)
    path, n_small = _search(np.ascontiguousarray(free), s, t, False, small)
    assert len(small.hf) > 2  # it grew
    assert n_small == expanded and np.array_equal(path, ref)
    assert np.isinf(small.g).all() and (small.work[1] == -1).all()


def test_the_work_arrays_are_kept_per_thread_for_grids_up_to_the_limit():
    """A thread's searches on grids of one size share their work arrays (one size kept at a time);
    a grid above ``_KEEP_CELLS`` gets its own, not kept; another thread has its own."""
    import threading

    from planner_core.search import _KEEP_CELLS, _work_arrays

    w = _work_arrays(1000)
    assert _work_arrays(1000) is w
    big = _work_arrays(_KEEP_CELLS + 1)
    assert _work_arrays(_KEEP_CELLS + 1) is not big
    assert _work_arrays(1000) is w  # the big grid's arrays did not displace the kept ones
    w2 = _work_arrays(2000)
    assert _work_arrays(2000) is w2 and _work_arrays(1000) is not w  # one size kept at a time
    here = _work_arrays(1000)
    there: list[object] = []
    worker = threading.Thread(target=lambda: there.append(_work_arrays(1000)))
    worker.start()
    worker.join()
    assert there[0] is not here and _work_arrays(1000) is here
