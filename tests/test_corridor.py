"""Tests of planner_core.corridor: the ellipsoid decomposition with robot radius, overlap check
and repair, deficits, and the manipulation polytope."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import cKDTree

from planner_core.corridor import (
    CorridorCell,
    clearance_certificate,
    decompose,
    manipulation_polytope,
    surface_points,
)
from planner_core.corridor_kernel import cells, protected_closest, warm_up
from planner_core.errors import PlanningError
from planner_core.polytope import Polytope

VOXEL = 0.1
HALF_DIAG = math.sqrt(3.0) / 2.0 * VOXEL


# --------------------------------------------------------------------------- helpers
def raster_box(lo, hi, voxel=VOXEL) -> np.ndarray:
    """Centres of the cells of the grid anchored at the origin that overlap the box."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    i0 = np.floor(lo / voxel + 1e-9).astype(int)
    i1 = np.ceil(hi / voxel - 1e-9).astype(int)
    axes = [(np.arange(i0[k], i1[k]) + 0.5) * voxel for k in range(3)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)


def box_distance(p: np.ndarray, lo, hi) -> np.ndarray:
    gap = np.maximum(np.maximum(np.asarray(lo) - p, p - np.asarray(hi)), 0.0)
    return np.linalg.norm(gap, axis=1)


def segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ab = b - a
    t = np.clip(((p - a) @ ab) / max(float(ab @ ab), 1e-300), 0.0, 1.0)
    return np.linalg.norm(p - (a + t[:, None] * ab), axis=1)


def sample_inside(P: Polytope, n: int, rng: np.random.Generator, hint=None) -> np.ndarray:
    """Rejection sampling from the polytope's bounding box (vertices included)."""
    v = P.vertices(hint)
    lo, hi = v.min(axis=0), v.max(axis=0)
    s = rng.uniform(lo, hi, size=(n, 3))
    return np.vstack([s[P.contains(s)], v])


def assert_cell_safe(cell: CorridorCell, tree: cKDTree, boxes, robot_radius, rng, n=4000):
    """Sampled points of the cell keep the promised clearance from voxel centres and boxes."""
    d = robot_radius + HALF_DIAG
    pts = sample_inside(cell.polytope, n, rng, cell.segment.mean(axis=0))
    assert len(pts) >= 20
    dist, _ = tree.query(pts)
    assert dist.min() >= d - cell.deficit - 1e-7
    for lo, hi in boxes:
        assert box_distance(pts, lo, hi).min() >= robot_radius - cell.deficit - 1e-7


def assert_corridor_invariants(cells, path, overlap_radius):
    assert len(cells) == len(path) - 1
    for i, cell in enumerate(cells):
        np.testing.assert_allclose(cell.segment, path[i : i + 2])
        assert np.all(cell.polytope.contains(cell.segment, tol=1e-9)), f"cell {i} lost its segment"
        np.testing.assert_allclose(cell.polytope.row_norms, 1.0, atol=1e-12)
        if i < len(cells) - 1:
            assert cell.overlap_radius_next >= overlap_radius - 1e-9
            # the reported radius is the Chebyshev radius of the intersection (HiGHS check)
            inter = cell.polytope.intersect(cells[i + 1].polytope)
            assert inter.chebyshev_ball()[1] == pytest.approx(cell.overlap_radius_next, abs=1e-7)
        else:
            assert cell.overlap_radius_next is None


# --------------------------------------------------------------------------- scenes
ROOM_LO = np.array([-1.0, -2.5, 0.0])
ROOM_HI = np.array([6.0, 4.5, 3.0])
ROOM_BOXES = [
    ((1.0, -2.0, 0.0), (1.4, 0.6, 2.5)),
    ((2.6, 0.9, 0.0), (3.0, 4.0, 2.5)),
    ((3.8, -0.5, 0.0), (4.6, 0.3, 0.9)),
    ((0.0, 1.5, 0.0), (0.6, 2.5, 1.5)),
    ((4.4, 2.0, 1.6), (5.4, 3.0, 2.5)),
]
ROOM_PATH = np.array(
    [
        [0.2, 0.0, 1.2],
        [0.7, 1.0, 1.3],
        [2.0, 1.3, 1.4],
        [2.2, 0.5, 1.5],
        [3.4, 0.6, 1.6],
        [4.0, 1.0, 1.4],
        [5.0, 0.8, 1.2],
    ]
)


@pytest.fixture(scope="module")
def room_points() -> np.ndarray:
    return np.vstack([raster_box(lo, hi) for lo, hi in ROOM_BOXES])


# --------------------------------------------------------------------------- decomposition
def test_room_corridor_is_safe_and_connected(room_points):
    rr = 0.3
    cells = decompose(ROOM_PATH, room_points, ROOM_LO, ROOM_HI, robot_radius=rr, voxel=VOXEL)
    assert_corridor_invariants(cells, ROOM_PATH, 0.05)
    tree = cKDTree(room_points)
    rng = np.random.default_rng(0)
    for cell in cells:
        assert cell.deficit <= 2e-4  # one voxel centre is 0.15 mm inside d of segment 3
        assert_cell_safe(cell, tree, ROOM_BOXES, rr, rng)
        # the robot stays in the room
        v = cell.polytope.vertices(cell.segment.mean(axis=0))
        assert np.all(v >= ROOM_LO + rr - 1e-9) and np.all(v <= ROOM_HI - rr + 1e-9)
    assert any(c.repaired for c in cells)  # this path has one thin overlap (see the next tests)


def test_every_row_generated_by_the_cut_is_certified(room_points):
    cells = decompose(ROOM_PATH, room_points, ROOM_LO, ROOM_HI, 0.3, VOXEL, prune=False)
    for cell in cells:
        cert = clearance_certificate(cell.polytope, room_points)
        assert cert >= 0.3 + HALF_DIAG - cell.deficit - 1e-9


def test_pruning_keeps_the_set(room_points):
    full = decompose(ROOM_PATH, room_points, ROOM_LO, ROOM_HI, 0.3, VOXEL, prune=False)
    pruned = decompose(ROOM_PATH, room_points, ROOM_LO, ROOM_HI, 0.3, VOXEL, prune=True)
    rng = np.random.default_rng(1)
    for a, b in zip(full, pruned):
        assert b.polytope.n_rows < a.polytope.n_rows
        v = a.polytope.vertices(a.segment.mean(axis=0))
        s = rng.uniform(v.min(axis=0) - 0.1, v.max(axis=0) + 0.1, size=(3000, 3))
        m1, m2 = a.polytope.margin(s), b.polytope.margin(s)
        clear = np.abs(m1) > 1e-7  # away from the boundary, membership must agree
        np.testing.assert_array_equal((m1 >= 0)[clear], (m2 >= 0)[clear])


def _random_scene(seed: int):
    rng = np.random.default_rng(seed)
    lo, hi = np.zeros(3), np.array([6.0, 4.0, 3.0])
    rr = float(rng.uniform(0.15, 0.5))
    k = int(rng.integers(3, 8))
    path = rng.uniform(lo + rr + 0.3, hi - rr - 0.3, size=(k, 3))
    d = rr + HALF_DIAG
    boxes, chunks = [], []
    for _ in range(int(rng.integers(4, 14))):
        c = rng.uniform(lo, hi)
        half = rng.uniform(0.1, 0.6, size=3)
        bl, bh = np.maximum(c - half, lo), np.minimum(c + half, hi)
        pts = raster_box(bl, bh)
        if len(pts) == 0:
            continue
        # keep the path planable: every voxel centre at least d + 0.06 from every segment
        near = min(segment_distance(pts, path[i], path[i + 1]).min() for i in range(k - 1))
        if near >= d + 0.06:
            boxes.append((bl, bh))
            chunks.append(pts)
    pts = np.vstack(chunks) if chunks else np.zeros((0, 3))
    return path, pts, boxes, lo, hi, rr


@settings(max_examples=12, deadline=None)
@given(st.integers(min_value=0, max_value=2**31 - 1))
def test_random_scenes_are_safe(seed):
    path, pts, boxes, lo, hi, rr = _random_scene(seed)
    cells = decompose(path, pts, lo, hi, robot_radius=rr, voxel=VOXEL)
    assert_corridor_invariants(cells, path, 0.05)
    if len(pts) == 0:
        return
    tree = cKDTree(pts)
    rng = np.random.default_rng(seed)
    for cell in cells:
        assert cell.deficit == 0.0
        assert_cell_safe(cell, tree, boxes, rr, rng, n=2000)


THIN_BOXES = [((1.0, -2.0, 0.0), (1.4, 0.6, 2.5)), ((0.0, 1.5, 0.0), (0.6, 2.5, 1.5))]
THIN_PATH = np.array([[0.2, 0.0, 1.2], [0.7, 1.0, 1.3], [2.0, 1.3, 1.4]])


def test_thin_overlap_is_repaired():
    pts = np.vstack([raster_box(lo, hi) for lo, hi in THIN_BOXES])
    args = (THIN_PATH, pts, [-1.0, -2.5, 0.0], [3.0, 3.0, 3.0], 0.3, VOXEL)
    raw = decompose(*args, overlap_radius=0.0)
    assert raw[0].overlap_radius_next < 0.05  # the cells only just overlap near the corner
    assert not any(c.repaired for c in raw)
    cells = decompose(*args, overlap_radius=0.05)
    assert cells[0].repaired and cells[1].repaired
    assert cells[0].overlap_radius_next >= 0.05
    # the ball about the shared path point is in both cells
    ball = THIN_PATH[1] + 0.05 * np.vstack([np.eye(3), -np.eye(3)])
    assert np.all(cells[0].polytope.contains(ball)) and np.all(cells[1].polytope.contains(ball))
    assert_corridor_invariants(cells, THIN_PATH, 0.05)
    tree = cKDTree(pts)
    rng = np.random.default_rng(2)
    for cell in cells:
        assert cell.deficit == 0.0
        assert_cell_safe(cell, tree, THIN_BOXES, 0.3, rng)


def _window(hole_radius: float):
    """A one-voxel wall x in [0, 0.1] with a round hole about (0.05, 0.05, 1.55)."""
    wall = raster_box((0.0, -2.0, 0.0), (0.1, 2.0, 3.0))
    c = np.array([0.05, 0.05, 1.55])
    keep = np.hypot(wall[:, 1] - c[1], wall[:, 2] - c[2]) > hole_radius
    return wall[keep], np.array([c - [1.5, 0, 0], c, c + [1.5, 0, 0]])


def test_window_passage_overlaps():
    pts, path = _window(0.45)
    cells = decompose(path, pts, [-3, -3, 0], [3, 3, 3], 0.2, VOXEL)
    assert_corridor_invariants(cells, path, 0.05)
    tree = cKDTree(pts)
    rng = np.random.default_rng(3)
    for cell in cells:
        assert cell.deficit == 0.0
        dist, _ = tree.query(sample_inside(cell.polytope, 4000, rng, cell.segment.mean(axis=0)))
        assert dist.min() >= 0.2 + HALF_DIAG - 1e-7


def test_unrepairable_overlap_names_the_path_point():
    # hole radius 0.30: the path point is 0.30 from the wall voxels, clearance d = 0.287 m, so a
    # ball of 0.05 m there cannot keep d from the wall
    pts, path = _window(0.30)
    with pytest.raises(PlanningError) as info:
        decompose(path, pts, [-3, -3, 0], [3, 3, 3], 0.2, VOXEL, overlap_radius=0.05)
    f = info.value.failure
    assert f.stage == "corridor"
    np.testing.assert_allclose(f.point, path[1])
    assert "path point 1" in f.reason
    # issue 17: the place in metres, the numbers and what the clearance is made of; without owners
    # the obstacle points that bound it
    assert f.reason.startswith(
        "the corridor is too narrow at [0.05, 0.05, 1.55] (path point 1, where cells 0 and 1 "
        "meet): they share a ball of radius "
    )
    assert "not the 0.050 m (corridor_overlap_radius)" in f.reason
    clearance = (
        f"the clearance {0.2 + HALF_DIAG:.3f} m (robot radius 0.200 m + {HALF_DIAG:.3f} m for "
        "the spacing"
    )
    assert clearance in f.reason
    assert "an obstacle point 0.300 m away (at [" in f.reason and f.obstacle is None
    # a smaller required ball is fine
    cells = decompose(path, pts, [-3, -3, 0], [3, 3, 3], 0.2, VOXEL, overlap_radius=0.005)
    assert cells[0].overlap_radius_next >= 0.005


def test_unrepairable_overlap_names_the_obstacles_that_bound_it():
    """Given each point's obstacle, the failure names the obstacles nearest the narrow place,
    nearest first, each with its distance and nearest point, and sets ``obstacle``."""
    pts, path = _window(0.30)
    above = pts[:, 2] > 1.55  # the wall in two named halves, and a post farther off
    post = raster_box((0.5, 0.45, 1.45), (0.6, 0.55, 1.65))
    owner = np.concatenate([np.where(above, 0, 1), np.full(len(post), 2)]).astype(np.int32)
    pts = np.vstack([pts, post])
    with pytest.raises(PlanningError) as info:
        decompose(
            path,
            pts,
            [-3, -3, 0],
            [3, 3, 3],
            0.2,
            VOXEL,
            overlap_radius=0.05,
            point_owner=owner,
            obstacle_names=["lintel", "sill", "post"],
        )
    f = info.value.failure
    assert f.obstacle in ("lintel", "sill") and set(f.details["obstacles"][:2]) == {
        "lintel",
        "sill",
    }
    assert f.details["obstacles"][2] == "post"
    assert re.search(
        r'"(lintel|sill)" 0\.300 m away \(at \[0\.05, [-0-9.]+, [0-9.]+\]\)', f.reason
    ), f.reason
    assert '"post" ' in f.reason and "the point needs about 0.337 m" in f.reason
    with pytest.raises(ValueError, match="point_owner"):
        decompose(path, pts, [-3, -3, 0], [3, 3, 3], 0.2, VOXEL, point_owner=owner[:-1])


def test_a_room_narrower_than_the_robot_is_named():
    with pytest.raises(PlanningError) as info:
        decompose(np.full((2, 3), 0.5), np.zeros((0, 3)), [0, 0, 0], [1, 2, 2], 0.6, VOXEL)
    assert info.value.failure.reason == (
        "the room [0.00, 0.00, 0.00] .. [1.00, 2.00, 2.00] is 1.000 m wide along x, "
        "no wider than the robot's 1.200 m (twice its radius 0.600 m)"
    )


def test_deficit_when_the_segment_passes_too_close():
    # one voxel column 0.25 m from the segment; clearance d = 0.3 + 0.0866 = 0.387 m
    pts = raster_box((0.9, 0.2, 0.0), (1.0, 0.3, 3.0))  # centres at x = 0.95, y = 0.25
    path = np.array([[0.0, 0.0, 1.55], [2.0, 0.0, 1.55]])
    cells = decompose(path, pts, [-2, -2, 0], [4, 2, 3], 0.3, VOXEL)
    cell = cells[0]
    closest = segment_distance(pts, path[0], path[1]).min()
    assert closest == pytest.approx(0.25)
    assert cell.deficit == pytest.approx(0.3 + HALF_DIAG - closest, abs=1e-9)
    assert np.all(cell.polytope.contains(path))
    # what is guaranteed is d - deficit, i.e. the distance the segment has
    rng = np.random.default_rng(4)
    dist, _ = cKDTree(pts).query(sample_inside(cell.polytope, 4000, rng))
    assert dist.min() >= 0.3 + HALF_DIAG - cell.deficit - 1e-7


def test_room_face_deficit():
    path = np.array([[0.1, 1.0, 1.0], [2.0, 1.0, 1.0]])  # starts 0.1 m from the wall x = 0
    cells = decompose(path, np.zeros((0, 3)), [0, 0, 0], [4, 2, 2], 0.3, VOXEL)
    assert cells[0].deficit == pytest.approx(0.2)
    assert cells[0].polytope.contains(path[0])
    assert cells[0].polytope.margin(np.array([0.1, 1.0, 1.0])) == pytest.approx(0.0, abs=1e-12)


def test_no_obstacles_gives_local_box_in_room():
    path = np.array([[1.0, 1.0, 1.0], [3.0, 1.0, 1.0], [3.0, 3.0, 1.5]])
    cells = decompose(path, np.zeros((0, 3)), [0, 0, 0], [10, 10, 3], 0.3, VOXEL, local_box=1.0)
    assert_corridor_invariants(cells, path, 0.05)
    lo, hi = cells[0].polytope.bounding_box()
    np.testing.assert_allclose(lo, [0.3, 0.3, 0.3], atol=1e-9)  # the room shrunk by the radius
    np.testing.assert_allclose(hi, [4.0, 2.0, 2.0], atol=1e-9)  # the local box
    assert cells[0].deficit == 0.0


def test_zero_length_segment():
    path = np.array([[1.0, 1.0, 1.0], [1.0, 1.0, 1.0], [2.0, 1.0, 1.0]])
    pts = raster_box((1.6, 0.0, 0.0), (1.8, 0.4, 2.0))
    cells = decompose(path, pts, [0, 0, 0], [4, 4, 3], 0.2, VOXEL)
    assert_corridor_invariants(cells, path, 0.05)


def test_surface_points_give_the_same_safety(room_points):
    surf = surface_points(room_points, VOXEL)
    assert 0 < len(surf) < len(room_points)
    assert (
        len(surface_points(raster_box((0, 0, 0), (0.3, 0.3, 0.3)), VOXEL)) == 26
    )  # 27 minus the centre
    cells = decompose(ROOM_PATH, surf, ROOM_LO, ROOM_HI, 0.3, VOXEL)
    tree = cKDTree(room_points)  # all the voxels, inner ones included
    rng = np.random.default_rng(5)
    for cell in cells:
        pts = sample_inside(cell.polytope, 3000, rng, cell.segment.mean(axis=0))
        assert tree.query(pts)[0].min() >= 0.3 - cell.deficit
        for lo, hi in ROOM_BOXES:
            assert box_distance(pts, lo, hi).min() >= 0.3 - cell.deficit - 1e-7


def test_surface_points_leaves_non_grid_points_alone():
    pts = np.random.default_rng(0).uniform(size=(30, 3))
    np.testing.assert_array_equal(surface_points(pts, VOXEL), pts)


def test_decompose_gives_the_same_cells_every_time(room_points):
    """Repeated on one input, bit for bit (its speed is a benchmark's figure, `aerial-pnp bench`
    and the peers' side-by-side timing, not a timed test that flakes under load)."""
    surf = surface_points(room_points, VOXEL)
    first = decompose(ROOM_PATH, surf, ROOM_LO, ROOM_HI, 0.3, VOXEL)
    for _ in range(3):
        again = decompose(ROOM_PATH, surf, ROOM_LO, ROOM_HI, 0.3, VOXEL)
        assert len(again) == len(first)
        for a, b in zip(first, again):
            pa, pb = a.polytope, b.polytope
            assert pa.A.tobytes() == pb.A.tobytes() and pa.b.tobytes() == pb.b.tobytes()


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(min_value=0, max_value=2**31 - 1), edge=st.sampled_from([0.13, 0.4, 1.1]))
def test_blocks_give_the_cells_of_a_plain_scan(seed, edge):
    """The kernel looks into a block of points only when a bound says it must: its cells are
    those of a scan of every point (edge inf: one block), to the last bit, ties included (grid
    points, symmetric about the segments), with protected balls and without pruning."""
    rng = np.random.default_rng(seed)
    lo, hi = np.full(3, -1.8), np.full(3, 1.8)
    pts = rng.uniform(-2.5, 2.5, size=(int(rng.integers(0, 2500)), 3))  # some outside the room
    if seed % 2:
        pts = np.round(pts / 0.1) * 0.1 + 0.05
    k = int(rng.integers(1, 6))
    path = np.round(rng.uniform(-1.5, 1.5, size=(k + 1, 3)), 1)
    if seed % 5 == 0:
        path[1] = path[0]
    RA, RB = rng.choice([0.0, 0.05], size=k), rng.choice([0.0, 0.05], size=k)
    d, lb, prune = float(rng.uniform(0.0, 0.4)), float(rng.uniform(0.2, 1.5)), bool(seed % 3)
    args = (
        np.ascontiguousarray(pts),
        path[:-1].copy(),
        path[1:].copy(),
        RA,
        RB,
        lb,
        d,
        lo,
        hi,
        prune,
    )
    plain = cells(*args, np.inf)
    blocked = cells(*args, edge)
    for a, b in zip(plain, blocked):
        np.testing.assert_array_equal(a, b)


def test_kernel_warm_up():
    assert warm_up() > 0


def test_input_errors():
    pts = np.zeros((0, 3))
    with pytest.raises(ValueError):
        decompose(np.zeros((1, 3)), pts, [0, 0, 0], [1, 1, 1], 0.1, VOXEL)
    with pytest.raises(ValueError):
        decompose(np.zeros((3, 2)), pts, [0, 0, 0], [1, 1, 1], 0.1, VOXEL)
    with pytest.raises(ValueError):
        decompose(np.full((2, 3), 0.5), np.zeros((4, 2)), [0, 0, 0], [1, 1, 1], 0.1, VOXEL)
    with pytest.raises(ValueError):
        decompose(np.full((2, 3), 0.5), pts, [0, 0, 0], [1, 1, 1], -0.1, VOXEL)
    with pytest.raises(ValueError):
        decompose(np.full((2, 3), 0.5), pts, [0, 0, 0], [1, 1, 1], 0.1, VOXEL, local_box=0.01)
    with pytest.raises(PlanningError) as info:
        decompose(np.full((2, 3), 0.5), pts, [0, 0, 0], [1, 1, 1], 0.6, VOXEL)
    assert info.value.failure.stage == "corridor"


# --------------------------------------------------------------------------- manipulation stage
W_MIN = np.array([-0.06, -0.06, -0.60])
W_MAX = np.array([0.06, 0.06, -0.40])


def _rot_z(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


coords = st.floats(min_value=-3.0, max_value=3.0, allow_nan=False)
unit = st.floats(min_value=0.0, max_value=1.0, allow_nan=False)


@pytest.mark.parametrize("yaw", [0.0, math.radians(37.0)])
@settings(max_examples=80, deadline=None)
@given(
    p_O=st.tuples(coords, coords, coords),
    u=st.tuples(unit, unit, unit),
    axis=st.integers(0, 2),
    side=st.sampled_from([-1.0, 1.0]),
)
def test_manipulation_polytope(yaw, p_O, u, axis, side):
    p_O = np.array(p_O)
    P = manipulation_polytope(p_O, yaw, W_MIN, W_MAX)
    assert P.n_rows == 6
    np.testing.assert_allclose(P.row_norms, 1.0)
    R = _rot_z(yaw)
    w = W_MIN + np.array(u) * (W_MAX - W_MIN)  # a point of the revised workspace
    p = p_O - R @ w  # the base position that puts the object at w in the base frame
    assert P.contains(p)
    np.testing.assert_allclose(R.T @ (p_O - p), w, atol=1e-12)
    # push w just outside along one axis: the base position is rejected
    w_out = w.copy()
    w_out[axis] = (W_MAX if side > 0 else W_MIN)[axis] + side * 1e-4
    assert not P.contains(p_O - R @ w_out)


@settings(max_examples=60, deadline=None)
@given(
    yaw=st.floats(min_value=-math.pi, max_value=math.pi, allow_nan=False),
    p=st.tuples(coords, coords, coords),
)
def test_manipulation_polytope_is_exact_for_any_yaw(yaw, p):
    p_O = np.array([0.3, -1.2, 1.0])
    p = p_O + np.array(p) * 0.3
    P = manipulation_polytope(p_O, yaw, W_MIN, W_MAX)
    w = _rot_z(yaw).T @ (p_O - p)
    inside = np.all(w >= W_MIN) and np.all(w <= W_MAX)
    dist_to_boundary = np.min(np.minimum(np.abs(w - W_MIN), np.abs(w - W_MAX)))
    if dist_to_boundary > 1e-9:
        assert bool(P.contains(p, tol=0.0)) == bool(inside)


def test_manipulation_polytope_centre_and_errors():
    p_O = np.array([0.0, -2.0, 1.24])
    yaw = math.radians(37.0)
    P = manipulation_polytope(p_O, yaw, W_MIN, W_MAX)
    p_Bf = p_O - _rot_z(yaw) @ (0.5 * (W_MIN + W_MAX))  # the paper's feasible grasping position
    assert P.margin(p_Bf) == pytest.approx(0.06)
    c, r = P.chebyshev_ball()
    assert r == pytest.approx(0.06)
    with pytest.raises(ValueError):
        manipulation_polytope(p_O, 0.0, W_MAX, W_MIN)


# --------------------------------------------------------------------------- protected set
@settings(max_examples=150, deadline=None)
@given(
    seed=st.integers(min_value=0, max_value=2**31 - 1),
    ra=st.sampled_from([0.0, 0.05, 0.3]),
    rb=st.sampled_from([0.0, 0.05, 0.3]),
)
def test_protected_set_closest_point_matches_brute_force(seed, ra, rb):
    """conv(B(a, ra) ∪ B(b, rb)) is the union of the balls B(a + t(b-a), ra + t(rb-ra))."""
    rng = np.random.default_rng(seed)
    a, b = rng.normal(size=3), rng.normal(size=3) * rng.choice([0.01, 1.0])
    q = rng.normal(size=3) * 1.5
    x, dist = protected_closest(a, ra, b, rb, q)
    t = np.linspace(0.0, 1.0, 20001)[:, None]
    gaps = np.linalg.norm(q - (a + t * (b - a)), axis=1) - (ra + t[:, 0] * (rb - ra))
    brute = max(float(gaps.min()), 0.0)
    assert dist == pytest.approx(brute, abs=1e-6)
    assert np.linalg.norm(q - x) == pytest.approx(dist, abs=1e-9)
    if dist > 1e-9:  # x is on K and the plane through x facing q supports K
        n = (q - x) / dist
        support = max(float(n @ a) + ra, float(n @ b) + rb)
        assert support == pytest.approx(float(n @ x), abs=1e-9)


def test_nearest_obstacles_of_a_segment_are_distinct_and_ordered():
    from planner_core.corridor import nearest_obstacles

    pts = np.array(
        [[0.5, 1.0, 0.0], [0.5, 1.1, 0.0], [2.0, 0.0, 0.3], [-1.0, 0.0, 0.0], [0.2, -0.4, 0.0]]
    )
    owner = np.array([0, 0, 1, 2, 3], np.int32)
    near = nearest_obstacles(
        np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]), pts, owner, ["a", "b", "c", "d"]
    )
    assert [n for n, _, _ in near] == ["d", "a", "c"]
    assert [round(d, 6) for _, d, _ in near] == [0.4, 1.0, 1.0]
    np.testing.assert_allclose(near[1][2], [0.5, 1.0, 0.0])
    assert [n for n, _, _ in nearest_obstacles(np.zeros(3), pts)] == [None, None, None]
    assert nearest_obstacles(np.zeros(3), np.zeros((0, 3))) == []
