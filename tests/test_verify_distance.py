"""The verifier's distances to box obstacles (planner_core.verify_distance): the signed
point-to-box distance, the boxes' world bounding boxes, the shape polyhedron, and its distance
against fcl's."""

from __future__ import annotations

import math
from collections import defaultdict
from types import SimpleNamespace as NS

import fcl
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner_core.verify_distance import (
    PRISM_TRIANGLES,
    Boxes,
    point_box_signed_distance,
    polyhedron_distances,
    shape_polyhedron_vertices,
    yaw_rotation,
)


def test_point_box_signed_distance_of_a_yawed_box():
    c, half, yaw = (
        np.array([1.0, 2.0, 0.5]),
        np.array([0.5, 0.1, 0.5]),
        math.pi / 2,
    )  # long side along y
    pts = np.array(
        [
            [1.0, 2.0 + 0.5 + 0.3, 0.5],  # 0.3 beyond the long side's end
            [1.0 + 0.1 + 0.2, 2.0, 0.5],  # 0.2 beyond the thin side
            [1.0, 2.0, 0.5],  # centre: depth 0.1
            [1.3, 2.8, 1.4],
        ]
    )  # corner region: (0.2, 0.3, 0.4)
    d = point_box_signed_distance(pts, c, half, yaw)
    assert np.allclose(d, [0.3, 0.2, -0.1, math.sqrt(0.04 + 0.09 + 0.16)])


def test_a_boxs_world_bounding_box_holds_its_corners_and_touches_them():
    rng = np.random.default_rng(3)
    obstacles = [
        NS(name=f"b{i}", center=rng.normal(size=3), size=rng.uniform(0.1, 1.0, 3), yaw=y)
        for i, y in enumerate(rng.uniform(-math.pi, math.pi, 20))
    ]
    boxes = Boxes(obstacles)
    signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    for j, o in enumerate(obstacles):
        corners = o.center + (signs * (0.5 * o.size)) @ yaw_rotation(o.yaw).T
        assert np.all(corners >= boxes.lo[j] - 1e-12) and np.all(corners <= boxes.hi[j] + 1e-12)
        assert np.allclose(corners.min(axis=0), boxes.lo[j]) and np.allclose(
            corners.max(axis=0), boxes.hi[j]
        )


def test_the_shape_polyhedron_hangs_from_the_rotor_disk_to_the_gripper():
    p_B, p_E, yaw, r_S, l_C = (
        np.array([[1.0, 2.0, 3.0]]),
        np.array([[1.1, 2.0, 2.5]]),
        [0.4],
        0.3,
        0.05,
    )
    V = shape_polyhedron_vertices(p_B, p_E, np.array(yaw), r_S, l_C)[0]
    assert V.shape == (6, 3)
    assert np.allclose(np.linalg.norm(V[:3] - p_B[0], axis=1), r_S) and np.allclose(V[:3, 2], 3.0)
    assert np.allclose(V[3:, 2], 2.5 - l_C)
    assert np.allclose(np.linalg.norm(V[3:, :2] - p_E[0, :2], axis=1), l_C)
    assert math.atan2(*(V[0, 1::-1] - p_B[0, 1::-1])) == pytest.approx(0.4)  # the first at the yaw
    for a, b, c in PRISM_TRIANGLES:  # every face outward: the centroid behind it
        n = np.cross(V[b] - V[a], V[c] - V[a])
        assert n @ (V.mean(axis=0) - V[a]) < 0.0


def fcl_distances(V: np.ndarray, boxes: Boxes, pk: np.ndarray, pj: np.ndarray) -> np.ndarray:
    """fcl's signed distances of the polyhedra ``V[pk]`` to the boxes ``pj``, every pair."""
    faces = [x for tri in PRISM_TRIANGLES for x in (3, *tri)]
    request = fcl.DistanceRequest(enable_signed_distance=True)
    return np.array(
        [
            fcl.distance(
                fcl.CollisionObject(fcl.Convex(V[k], len(PRISM_TRIANGLES), faces), fcl.Transform()),
                boxes.fcl(int(j)),
                request,
                fcl.DistanceResult(),
            )
            for k, j in zip(pk, pj)
        ]
    )


def test_polyhedron_distances_agree_with_fcl_and_lie_within_the_bounds():
    """Random polyhedra and yawed boxes: the minimum and every contact are those of fcl's signed
    distance over every pair, and no pair's distance is below fcl's (the pairs that cannot be the
    minimum keep an upper bound)."""
    rng = np.random.default_rng(5)
    for _ in range(30):
        m, n = 6, 4
        p_B = rng.normal(scale=0.6, size=(m, 3))
        p_E = p_B + rng.normal(scale=0.1, size=(m, 3)) - [0, 0, 0.3]
        V = shape_polyhedron_vertices(p_B, p_E, rng.uniform(-3, 3, m), 0.3, 0.05)
        obstacles = [
            NS(
                name=f"b{i}",
                center=rng.normal(scale=0.6, size=3),
                size=rng.uniform(0.05, 0.5, 3),
                yaw=float(rng.uniform(-math.pi, math.pi)),
            )
            for i in range(n)
        ]
        boxes = Boxes(obstacles)
        pk, pj = np.repeat(np.arange(m), n), np.tile(np.arange(n), m)
        d, best = polyhedron_distances(V, boxes, pk, pj, math.inf, 1e-6, defaultdict(int))
        ref = fcl_distances(V, boxes, pk, pj)
        assert d.shape == (m * n,)
        assert best == pytest.approx(ref.min(), abs=1e-6)
        assert d.min() == pytest.approx(ref.min(), abs=1e-6)
        assert np.all(d >= ref - 1e-6)  # elsewhere an upper bound: never below the distance
        assert np.array_equal(d < -1e-4, ref < -1e-4)  # every contact (but grazing ones) found


@settings(max_examples=80, deadline=None)
@given(
    shape=st.tuples(st.integers(1, 7), st.integers(1, 4), st.integers(1, 16)),
    seed=st.integers(0, 2**31 - 1),
    specials=st.booleans(),
)
def test_least_and_most_are_numpys_minimum_and_maximum_over_the_last_axis(shape, seed, specials):
    """The column-at-a-time reductions of the bounds give numpy's ``min``/``max`` over the last
    axis exactly (values, infinities, NaN), on contiguous arrays and on transposed views."""
    from planner_core.verify_distance import _least, _most

    rng = np.random.default_rng(seed)
    x = rng.normal(size=shape)
    if specials:
        flat = x.reshape(-1)
        picks = rng.integers(0, flat.size, 3)
        flat[picks] = [np.inf, -np.inf, np.nan][: len(picks)]
    for a in (x, x.transpose(0, 2, 1)):
        np.testing.assert_array_equal(_least(a), a.min(axis=-1))
        np.testing.assert_array_equal(_most(a), a.max(axis=-1))
