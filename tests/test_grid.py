"""Tests of planner_core.grid: rasterisation, the cap, inflation, lookups."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from planner_core.errors import PlanningError
from planner_core.grid import OccupancyGrid, build_grid, grid_from_scene


def box(name, center, size, yaw=0.0):
    return SimpleNamespace(name=name, center=tuple(center), size=tuple(size), yaw=yaw)


def _inside_box(points, center, size, yaw):
    rel = np.asarray(points, dtype=float) - np.asarray(center, dtype=float)
    c, s = math.cos(yaw), math.sin(yaw)
    u = c * rel[..., 0] + s * rel[..., 1]
    v = -s * rel[..., 0] + c * rel[..., 1]
    h = np.asarray(size) / 2
    return (np.abs(u) <= h[0]) & (np.abs(v) <= h[1]) & (np.abs(rel[..., 2]) <= h[2])


def test_axis_aligned_box_fills_exactly_its_cells():
    g = build_grid((0, 0, 0), (2, 2, 2), 0.1, [box("b", (1.0, 1.0, 1.0), (0.4, 0.6, 0.2))])
    assert g.shape == (20, 20, 20)
    expected = np.zeros(g.shape, dtype=bool)
    expected[8:12, 7:13, 9:11] = True  # x 0.8..1.2, y 0.7..1.3, z 0.9..1.1
    assert np.array_equal(g.occupied, expected)
    assert np.all(g.owner[expected] == 0) and np.all(g.owner[~expected] == -1)
    assert g.owner.dtype == np.int32 and g.occupied.dtype == bool


def test_face_contact_does_not_occupy_and_partial_overlap_does():
    g = build_grid((0, 0, 0), (2, 1, 1), 0.1, [box("a", (0.5, 0.5, 0.5), (1.0, 1.0, 1.0))])
    assert g.occupied[:, 0, 0].sum() == 10  # 0 .. 1 m fills cells 0..9, not the touching cell 10
    g2 = build_grid((0, 0, 0), (2, 1, 1), 0.1, [box("a", (0.5, 0.5, 0.5), (1.002, 1.0, 1.0))])
    assert g2.occupied[:, 0, 0].sum() == 11  # reaching 1 mm into cell 10 (and past the bounds at 0)


def test_yawed_box_cells_inside_and_outside():
    center, size, yaw = (1.03, 0.97, 0.6), (0.9, 0.35, 0.5), math.radians(37.0)
    g = build_grid((0, 0, 0), (2, 2, 1.2), 0.1, [box("rot", center, size, yaw)])
    idx = np.argwhere(np.ones(g.shape, dtype=bool))
    centres = g.center_of(idx)
    # Lower bound: a cell with any of 6^3 sample points inside the box must be occupied.
    offs = (np.arange(6) + 0.5) / 6 - 0.5
    samples = centres[:, None, :] + g.resolution * np.stack(
        np.meshgrid(offs, offs, offs, indexing="ij"), axis=-1
    ).reshape(1, -1, 3)
    touched = _inside_box(samples, center, size, yaw).any(axis=1).reshape(g.shape)
    assert np.all(g.occupied[touched])
    # Upper bound: a cell whose centre is farther than half a diagonal from the box is free.
    dist = g.obstacle_distances(centres)[:, 0].reshape(g.shape)
    assert not np.any(g.occupied & (dist > g.half_diagonal))
    # Centres inside the box are occupied; and the grid is not just the axis-aligned bounding box.
    assert np.all(g.occupied[_inside_box(centres, center, size, yaw).reshape(g.shape)])
    assert g.occupied.sum() < touched.sum() * 1.6


def test_thin_screen_between_cell_centres_does_not_leak():
    # 3 cm thick, between the centres 1.05 and 1.15: no centre inside, yet a full layer is occupied.
    g = build_grid((0, 0, 0), (2, 2, 2), 0.1, [box("screen", (1.075, 1.0, 1.0), (0.03, 2.0, 2.0))])
    assert g.occupied[10].all() and g.occupied.sum() == 20 * 20
    from planner_core.search import astar

    for yaw_deg in (0.0, 30.0, 45.0):
        thin = box("screen", (1.0, 1.0, 1.0), (0.02, 4.0, 3.0), math.radians(yaw_deg))
        g = build_grid((0, 0, 0), (2, 2, 2), 0.1, [thin])
        free = ~g.occupied
        for cc in (False, True):
            assert astar(free, (0, 10, 10), (19, 10, 10), corner_cutting=cc) is None, (yaw_deg, cc)


def test_cap_error_names_cells_cap_and_fix():
    with pytest.raises(PlanningError) as e:
        build_grid((0, 0, 0), (10, 10, 10), 0.01, [], max_cells=1_000_000)
    f = e.value.failure
    assert f.stage == "grid"
    assert "1,000,000,000 cells" in f.reason and "cap of 1,000,000" in f.reason
    assert "coarser resolution" in f.reason and "0.10 m" in f.reason
    assert f.details["cells"] == 10**9


def test_bad_resolution_and_bounds_raise():
    with pytest.raises(PlanningError, match="resolution"):
        build_grid((0, 0, 0), (1, 1, 1), 0.0, [])
    with pytest.raises(PlanningError, match="min < max"):
        build_grid((0, 0, 0), (1, 0, 1), 0.1, [])


def test_inflation_matches_brute_force():
    rng = np.random.default_rng(3)
    g = build_grid(
        (0, 0, 0),
        (1.2, 1.0, 0.8),
        0.1,
        [
            box(f"b{i}", rng.uniform(0, 1, 3), rng.uniform(0.05, 0.2, 3), rng.uniform(0, 3))
            for i in range(4)
        ],
    )
    assert g.occupied.any()
    centres = g.center_of(np.argwhere(np.ones(g.shape, dtype=bool)))
    occ = g.occupied_centers()
    dmin = (
        np.linalg.norm(centres[:, None, :] - occ[None, :, :], axis=-1).min(axis=1).reshape(g.shape)
    )
    for r in (0.0, 0.1, 0.25, 0.3, 0.5):
        assert np.array_equal(g.inflate(r), dmin <= r + 1e-9), r


def test_inflation_of_one_cell_is_a_ball():
    g = build_grid(
        (0, 0, 0), (1.1, 1.1, 1.1), 0.1, [box("dot", (0.55, 0.55, 0.55), (0.01, 0.01, 0.01))]
    )
    assert g.occupied.sum() == 1
    r_cells = 3
    n = sum(
        1
        for a in range(-3, 4)
        for b in range(-3, 4)
        for c in range(-3, 4)
        if a * a + b * b + c * c <= 9
    )
    inflated = g.inflate(r_cells * 0.1)
    assert inflated.sum() == n and inflated[5, 5, 5]
    assert inflated is not g.inflate(0.3)  # a fresh array each time
    empty = build_grid((0, 0, 0), (1, 1, 1), 0.1, [])
    assert not empty.inflate(0.5).any()


def test_index_center_and_bounds():
    g = build_grid((-1, -1, 0), (1, 1, 0.95), 0.1, [])
    assert g.shape == (20, 20, 10)  # 0.95 m rounds up to 10 layers
    assert g.index_of((-1, -1, 0)) == (0, 0, 0)
    assert g.index_of((1, 1, 0.95)) == (19, 19, 9)
    assert g.index_of((0.04, -0.04, 0.5)) == (10, 9, 5)
    assert np.allclose(g.center_of((10, 9, 5)), (0.05, -0.05, 0.55))
    assert g.center_of(np.array([[0, 0, 0], [1, 2, 3]])).shape == (2, 3)
    with pytest.raises(
        PlanningError,
        match=r"point \[1\.50, 0\.00, 0\.00\] is outside the room "
        r"\[-1\.00, -1\.00, 0\.00\] \.\. \[1\.00, 1\.00, 0\.95\] \(by 0\.500 m\)",
    ):
        g.index_of((1.5, 0, 0))
    assert g.index_of((1.5, 0, -3), clip=True) == (19, 10, 0)
    assert g.contains((1, 1, 0.95)) and not g.contains((0, 0, 0.96))


def test_obstacles_outside_or_across_the_bounds():
    g = build_grid(
        (0, 0, 0),
        (1, 1, 1),
        0.1,
        [box("far", (5, 5, 5), (1, 1, 1)), box("edge", (0, 0.5, 0.5), (0.4, 0.2, 0.2))],
    )
    assert np.all(g.owner[g.occupied] == 1)
    assert g.occupied.sum() == 2 * 2 * 2  # x 0..0.2 inside, y 0.4..0.6, z 0.4..0.6
    idx, d = g.nearest_obstacle((0.9, 0.5, 0.5))
    assert idx == 1 and d == pytest.approx(0.7)
    assert g.nearest_obstacle((0.1, 0.5, 0.5)) == (1, 0.0)
    assert build_grid((0, 0, 0), (1, 1, 1), 0.1, []).nearest_obstacle((0, 0, 0)) == (-1, math.inf)


def test_grid_is_read_only_and_caches():
    g = build_grid((0, 0, 0), (1, 1, 1), 0.1, [box("b", (0.5, 0.5, 0.5), (0.2, 0.2, 0.2))])
    with pytest.raises(ValueError):
        g.occupied[0, 0, 0] = True
    with pytest.raises(AttributeError):
        g.resolution = 0.2  # type: ignore[misc]
    c = g.occupied_centers()
    assert c is g.occupied_centers() and c.shape == (8, 3)
    assert g.stats() == {
        "shape": (10, 10, 10),
        "cells": 1000,
        "occupied": 8,
        "resolution": 0.1,
        "obstacles": 1,
    }
    assert isinstance(g, OccupancyGrid)


def test_grid_from_scene_uses_yaw_in_degrees():
    from planner_core.scene import Scene

    scene = Scene.model_validate(
        {
            "bounds": {"min": [0, 0, 0], "max": [2, 2, 1]},
            "resolution": 0.1,
            "start": [0.2, 0.2, 0.5],
            "obstacles": [
                {"name": "diag", "center": [1, 1, 0.5], "size": [1.2, 0.1, 0.4], "yaw_deg": 45}
            ],
        }
    )
    g = grid_from_scene(scene)
    assert g.obstacle_names == ("diag",) and g.shape == (20, 20, 10)
    assert g.box_yaw[0] == pytest.approx(math.pi / 4)
    assert g.occupied[g.index_of((1.3, 1.3, 0.5))] and g.occupied[g.index_of((0.7, 0.7, 0.5))]
    assert not g.occupied[g.index_of((1.3, 0.7, 0.5))]
    with pytest.raises(PlanningError, match="cap of 100"):
        grid_from_scene(scene, max_cells=100)


# --------------------------------------------------------------------------- the compiled loops
def _random_boxes(seed: int, n: int, room=(2.0, 1.5, 1.0)):
    rng = np.random.default_rng(seed)
    out = [
        box(
            f"b{i}",
            rng.uniform(-0.2, np.array(room) + 0.2),
            rng.uniform(0.005, 0.6, 3),
            rng.uniform(-3.2, 3.2),
        )
        for i in range(n)
    ]
    out.append(
        box("copy", out[0].center, out[0].size, out[0].yaw)
    )  # the first listed keeps its cells
    return out


@pytest.mark.parametrize("seed", range(4))
def test_compiled_rasterisation_equals_the_box_by_box_reference(seed):
    """The kernel marks the cells and owners ``_rasterise_box`` (the readable reference) gives,
    box by box in order, boxes partly outside the room included."""
    from planner_core.grid import _rasterise_box

    boxes = _random_boxes(seed, 30)
    lo, res = np.zeros(3), 0.1
    g = build_grid(lo, (2.0, 1.5, 1.0), res, boxes)
    occupied = np.zeros(g.shape, bool)
    owner = np.full(g.shape, -1, np.int32)
    for n, b in enumerate(boxes):
        sub = _rasterise_box(
            lo, res, g.shape, np.asarray(b.center, float), 0.5 * np.asarray(b.size, float), b.yaw
        )
        if sub is not None:
            (si, sj, sk), mask = sub
            block = owner[si, sj, sk]
            block[mask & (block < 0)] = n
            occupied[si, sj, sk] |= mask
    assert np.array_equal(g.occupied, occupied) and np.array_equal(g.owner, owner)
    assert g.occupied.any() and not (g.owner == len(boxes) - 1).any()


@pytest.mark.parametrize("radius", [0.0, 0.07, 0.3, 0.62])
def test_exact_inflation_equals_the_distance_to_every_box(radius):
    """A cell is inflated exactly when its centre lies within ``radius`` of some box (or is
    occupied)."""
    from planner_core.grid import box_distances

    boxes = _random_boxes(7, 12)
    g = build_grid((0, 0, 0), (2.0, 1.5, 1.0), 0.1, boxes)
    centres = g.center_of(np.argwhere(np.ones(g.shape, dtype=bool)))
    d = box_distances(centres, g.box_centers, g.box_half, g.box_yaw).min(axis=1).reshape(g.shape)
    expect = g.occupied | (d < radius)
    got = g.inflate_exact(radius)
    # (a centre at the radius to within rounding may go either way)
    assert np.array_equal(got, expect) or np.all((got == expect) | (np.abs(d - radius) < 1e-12))


def test_surface_points_lie_on_the_faces_in_a_lattice_with_their_owners():
    """Box by box, six faces of ``max(2, ceil(edge / spacing) + 1)`` points a side, on the box's
    surface; every face point within ``spacing / sqrt 2`` of one; each point's owner its box."""
    from planner_core.grid import box_distances

    boxes = _random_boxes(11, 8)
    g = build_grid((0, 0, 0), (2.0, 1.5, 1.0), 0.1, boxes)
    spacing = 0.05
    pts, owner = g.surface_points(spacing), g.surface_point_owners(spacing)
    assert len(pts) == len(owner) and not pts.flags.writeable and not owner.flags.writeable
    for i, b in enumerate(boxes):
        mine = pts[owner == i]
        n = [max(2, math.ceil(s / spacing) + 1) for s in b.size]
        assert len(mine) == 2 * (n[0] * n[1] + n[1] * n[2] + n[0] * n[2])
        d = box_distances(
            mine, g.box_centers[i : i + 1], g.box_half[i : i + 1], g.box_yaw[i : i + 1], signed=True
        )
        assert np.abs(d).max() < 1e-12  # on the surface
        rng = np.random.default_rng(i)  # random surface points are near a lattice point
        u = rng.uniform(-1, 1, (200, 3)) * g.box_half[i]
        face = rng.integers(0, 3, 200)
        u[np.arange(200), face] = np.sign(u[np.arange(200), face]) * g.box_half[i][face]
        c, s = math.cos(b.yaw), math.sin(b.yaw)
        world = u @ np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]]) + g.box_centers[i]
        gap = np.linalg.norm(world[:, None, :] - mine[None, :, :], axis=2).min(axis=1)
        assert gap.max() <= spacing / math.sqrt(2.0) + 1e-12
    assert g.surface_points(spacing) is pts  # cached


def test_signed_distance_is_negative_inside():
    g = build_grid((0, 0, 0), (2, 2, 2), 0.1, [box("b", (1.0, 1.0, 1.0), (0.4, 0.6, 0.2), 0.3)])
    assert g.signed_distance((1.0, 1.0, 1.0), 0) == pytest.approx(-0.1)
    assert g.signed_distance((1.0, 1.0, 1.5), 0) == pytest.approx(0.4)


def test_nearest_box_distances_equal_the_distance_to_every_box():
    """The culled nearest-box query (for clearance plots) gives each point's exact minimum over
    every box and its first box, with a few large boxes among many small ones."""
    from planner_core.grid import box_distances, nearest_box_distances

    rng = np.random.default_rng(5)
    n = 400
    centers = rng.uniform(-5, 5, (n, 3))
    half = rng.uniform(0.02, 0.3, (n, 3))
    half[:6] = rng.uniform(1.0, 4.0, (6, 3))  # walls
    yaw = rng.uniform(-3, 3, n)
    pts = rng.uniform(-6, 6, (300, 3))
    pts[:5] = centers[10:15]  # inside small boxes
    d, j = nearest_box_distances(pts, centers, half, yaw)
    full = box_distances(pts, centers, half, yaw, signed=True)
    assert np.allclose(d, full.min(axis=1), atol=1e-12)
    assert np.all(full[np.arange(len(pts)), j] == d) and (d[:5] < 0).all()
    empty = nearest_box_distances(pts, np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0))
    assert np.isinf(empty[0]).all() and (empty[1] == -1).all()
