"""Collision loop (Sec. V-C): the shape polyhedron, collision intervals, pinhole mirror points, and
the iteration that moves the end-effector off an obstacle it would otherwise hit."""

import fcl
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner_core import collision, collision_kernel
from planner_core.collision import (
    ObstacleSet,
    colliding,
    collision_loop,
    intervals,
    local_obstacles,
    mirror_point,
    shape_vertices,
)
from planner_core.ee_trajectory import EEQP, EEProblem
from planner_core.params import Params
from planner_core.scene import Obstacle
from planner_core.trajectory import PiecewiseBezier

P = Params()


def box(name, center, size, yaw_deg=0.0):
    return Obstacle(name=name, center=tuple(center), size=tuple(size), yaw_deg=yaw_deg)


def test_shape_polyhedron_vertices():
    v = shape_vertices(np.array([[0.0, 0.0, 2.0]]), np.array([[0.0, 0.0, 1.5]]), 0.3, P.r_S, P.l_C)[
        0
    ]
    up, low = v[:3], v[3:]
    assert np.allclose(np.linalg.norm(up[:, :2], axis=1), P.r_S) and np.allclose(up[:, 2], 2.0)
    assert np.allclose(np.linalg.norm(low[:, :2], axis=1), P.l_C) and np.allclose(
        low[:, 2], 1.5 - P.l_C
    )
    ang = np.sort(np.mod(np.arctan2(up[:, 1], up[:, 0]) - 0.3, 2 * np.pi))
    assert np.allclose(
        ang, [0, 2 * np.pi / 3, 4 * np.pi / 3]
    )  # 120 degrees apart, turned by the yaw


def test_gjk_against_boxes():
    obs = ObstacleSet(
        [box("a", (0.0, 0.0, 1.0), (0.1, 0.1, 0.1)), box("b", (3.0, 0.0, 1.0), (0.1, 0.1, 0.1))],
        [0, 1],
    )
    pB = np.array([[0.0, 0.0, 1.6], [1.0, 0.0, 1.6]])
    pE = np.array([[0.0, 0.0, 1.1], [1.0, 0.0, 1.1]])
    hit = colliding(shape_vertices(pB, pE, 0.0, P.r_S, P.l_C), obs)
    # The gripper's lower vertices reach 1.04 m: into box "a" (top 1.05 m) over it, clear 1 m away.
    assert hit.tolist() == [[True, False], [False, False]]


def _fcl_only(verts, obs):
    """The hit table by GJK on every pair, no cull: the reference the culled ``colliding`` must
    match."""
    hit = np.zeros((len(verts), len(obs)), bool)
    for j, v in enumerate(verts):
        shape = fcl.CollisionObject(fcl.Convex(v, len(collision._FACES), collision._FACES_FLAT))
        for i, o in enumerate(obs.objects):
            hit[j, i] = fcl.collide(shape, o, fcl.CollisionRequest(), fcl.CollisionResult()) > 0
    return hit


_coord = st.floats(-0.8, 0.8)


@settings(max_examples=60, deadline=None)
@given(
    st.lists(
        st.tuples(
            _coord,
            _coord,
            _coord,
            st.floats(0.02, 0.6),
            st.floats(0.02, 0.6),
            st.floats(0.02, 0.6),
            st.floats(-180, 180),
        ),
        min_size=1,
        max_size=4,
    ),
    st.integers(0, 2**31 - 1),
)
def test_the_separating_axis_cull_never_changes_what_gjk_finds(boxes, seed):
    rng = np.random.default_rng(seed)
    obs = ObstacleSet(
        [box(f"b{i}", (x, y, z), (a, b, c), w) for i, (x, y, z, a, b, c, w) in enumerate(boxes)],
        list(range(len(boxes))),
    )
    pB = rng.uniform(-0.6, 0.6, (40, 3)) + [0.0, 0.0, 0.5]
    pE = pB + rng.uniform([-0.1, -0.1, -0.6], [0.1, 0.1, -0.35], (40, 3))
    verts = shape_vertices(pB, pE, rng.uniform(-np.pi, np.pi, 40), P.r_S, P.l_C)
    assert np.array_equal(colliding(verts, obs), _fcl_only(verts, obs))


@settings(max_examples=60, deadline=None)
@given(
    st.tuples(_coord, _coord, _coord, st.floats(0.02, 0.6), st.floats(0.02, 0.6)),
    st.floats(0.02, 0.6),
    st.floats(-180, 180),
    st.integers(0, 2**31 - 1),
)
def test_the_separating_axis_classes_agree_with_gjk_pair_by_pair(xyzab, c, yaw_deg, seed):
    """Every pair the kernel calls apart GJK calls apart, every pair it calls overlapping GJK calls
    colliding: only the pairs that touch within ``SEPARATION_EPS`` need GJK."""
    x, y, z, a, b = xyzab
    obs = ObstacleSet([box("b", (x, y, z), (a, b, c), yaw_deg)], [0])
    rng = np.random.default_rng(seed)
    pB = rng.uniform(-0.6, 0.6, (60, 3)) + [0.0, 0.0, 0.5]
    pE = pB + rng.uniform([-0.1, -0.1, -0.6], [0.1, 0.1, -0.35], (60, 3))
    verts = shape_vertices(pB, pE, rng.uniform(-np.pi, np.pi, 60), P.r_S, P.l_C)
    cls = collision_kernel.classify(
        verts, obs.aabb_lo, obs.aabb_hi, obs.corners, obs.axes, collision.SEPARATION_EPS
    )[:, 0]
    gjk = _fcl_only(verts, obs)[:, 0]
    assert not gjk[cls == collision_kernel.APART].any()
    assert gjk[cls == collision_kernel.OVERLAP].all()


def test_gjk_decides_only_the_pairs_that_touch(monkeypatch):
    # The gripper deep inside a block at every sample: a hit each time, and no GJK call.
    obs = ObstacleSet([box("block", (0.0, 0.0, 1.0), (1.0, 1.0, 0.4))], [0])
    pB = np.column_stack([np.linspace(-0.2, 0.2, 20), np.zeros(20), np.full(20, 1.5)])
    verts = shape_vertices(pB, pB - [0.0, 0.0, 0.4], 0.0, P.r_S, P.l_C)
    calls = []
    real = fcl.collide
    monkeypatch.setattr(collision.fcl, "collide", lambda *a: calls.append(1) or real(*a))
    assert colliding(verts, obs).all()
    assert not calls
    # Touching within the tolerance (the gripper's lowest point on the block's top): GJK decides.
    verts = verts.copy()
    verts[:, 3:, 2] = 1.2 - 0.5e-6  # the gripper's triangle half a micrometre into the top face
    cls = collision_kernel.classify(
        verts, obs.aabb_lo, obs.aabb_hi, obs.corners, obs.axes, collision.SEPARATION_EPS
    )
    assert (cls == collision_kernel.TOUCH).all()
    assert colliding(verts, obs).all() and len(calls) == len(verts)


def test_the_cull_leaves_gjk_only_the_pairs_that_may_meet(monkeypatch):
    # A yawed slab beside the arm: its world bounding box overlaps every sample's, its own axes do
    # not.
    obs = ObstacleSet([box("slab", (1.4, 0.0, 1.0), (0.05, 3.0, 2.0), 45.0)], [0])
    pB = np.column_stack([np.zeros(30), np.linspace(-0.5, 0.5, 30), np.full(30, 1.6)])
    verts = shape_vertices(pB, pB - [0.0, 0.0, 0.5], 0.0, P.r_S, P.l_C)
    calls = []
    real = fcl.collide
    monkeypatch.setattr(collision.fcl, "collide", lambda *a: calls.append(1) or real(*a))
    assert not colliding(verts, obs).any()
    assert len(calls) < 30


def test_intervals_and_mirror_point():
    obs = ObstacleSet([box("a", (0.0, 0.0, 0.0), (0.2, 0.2, 0.2))], [0])
    hit = np.zeros((10, 1), bool)
    hit[3:6, 0] = True
    pE = np.column_stack([np.linspace(-1, 1, 10), np.zeros(10), np.full(10, 0.3)])
    (iv,) = intervals(hit, pE, obs)
    assert (iv.i0, iv.i1, iv.obstacle) == (3, 5, "a")
    assert np.allclose(iv.T_L, pE[3]) and np.allclose(iv.T_R, pE[5])
    assert iv.length == pytest.approx(np.linalg.norm(pE[5] - pE[3]))
    # p_M = 2 p_P - O: the obstacle centre reflected through the pinhole.
    assert np.allclose(mirror_point(iv, obs), 2 * iv.pinhole - np.zeros(3))


def test_local_map_box_filters_obstacles():
    obs = [
        box("near", (0.1, 0.0, 1.0), (0.1, 0.1, 0.1)),
        box("far", (2.0, 0.0, 1.0), (0.1, 0.1, 0.1)),
    ]
    assert local_obstacles(obs, np.array([[0.0, 0.0, 1.5], [0.0, 0.0, 1.0]]), 0.2) == [0]
    assert local_obstacles(obs, np.array([[0.0, 0.0, 1.5], [0.0, 0.0, 1.0]]), 2.0) == [0, 1]


def test_the_local_map_holds_what_the_shape_can_touch():
    """Example 1: the blocks beside and behind the object lie outside the paper's box (base at t_B
    and object, + l_S) but within the rotor triangle's reach; the loop must see them."""
    from pathlib import Path

    from planner_core.pipeline import plan
    from planner_core.scene import load_scene

    p = plan(
        load_scene(Path(__file__).resolve().parent.parent / "scenes" / "collision_avoidance.json")
    )
    m = p.manipulations[0]
    names = set(m.ee_stats["local_map"])
    assert {"ledge-1", "block-2", "block-3", "block-4"} <= names
    paper = local_obstacles(
        p.scene.obstacles, np.vstack([p.base.evaluate([m.t_B]), m.position[None]]), p.params.l_S
    )
    assert {"block-2", "block-3"} - {
        p.scene.obstacles[i].name for i in paper
    }  # the paper's box misses some


def reach_problem():
    """The base hovers at 1.9 m; the EE swings 0.5 m sideways and down to the object (limits on the
    workspace box and cone left out so that the straight sweep is the natural solution)."""
    p_O = np.array([0.0, 0.0, 1.0])
    p_B = np.array([0.0, 0.0, 1.9])
    n = P.ee_degree
    base_ctrl = np.tile(p_B, (n + 1, 1))
    p0 = np.array([0.5, 0.0, 1.35])
    prob = EEProblem(
        0.0,
        2.0,
        p0,
        np.zeros(3),
        np.zeros(3),
        p_O,
        np.zeros(3),
        np.zeros(3),
        base_ctrl,
        0.0,
        0.0,
        p_O,
        True,
        np.array([-1.0, -1.0, -1.0]),
        np.array([1.0, 1.0, -0.2]),
    )
    base = PiecewiseBezier.hold(p_B, 0.0, 2.0, 7)
    return prob, base


def test_loop_moves_the_arm_off_an_obstacle_it_would_hit():
    prob, base = reach_problem()
    # A post beside the straight sweep, halfway; a slim robot (r_S = 0.1 m) so that only the arm
    # and gripper can meet it.
    obs = ObstacleSet([box("post", (0.25, -0.07, 1.05), (0.06, 0.06, 0.3))], [0])
    params = P.model_copy(update={"collision_max_iterations": 40, "r_S": 0.1})
    fams = ("endpoints", "velocity", "acceleration")
    once = collision_loop(EEQP(prob, params, fams), base, obs, params, avoidance=False)
    assert not once.collision_free and once.collision_length > 0.02 and once.colliding == ("post",)
    loop = collision_loop(EEQP(prob, params, fams), base, obs, params, avoidance=True)
    assert loop.collision_free, loop.history
    assert 1 < loop.iterations <= 40
    assert len(loop.mirrors) == 1 and loop.lambdas[0] > 0
    # The weights grow by alpha ||T_L - T_R|| each colliding iteration; the stretch shrinks to zero.
    assert loop.history[0] == pytest.approx(once.collision_length) and loop.history[-1] == 0.0


def test_loop_reports_an_unavoidable_obstacle():
    prob, base = reach_problem()
    # A slab right over the object: the gripper must pass through it to arrive.
    obs = ObstacleSet([box("slab", (0.0, 0.0, 1.1), (0.4, 0.4, 0.04))], [0])
    params = P.model_copy(update={"collision_max_iterations": 5})
    res = collision_loop(
        EEQP(prob, params, ("endpoints", "velocity", "acceleration")), base, obs, params
    )
    assert not res.collision_free and res.colliding == ("slab",) and res.iterations == 5
    assert res.ctrl is not None  # the best attempt is kept


def test_a_loop_that_may_give_up_stops_when_the_same_samples_collide_again():
    prob, base = reach_problem()
    obs = ObstacleSet([box("slab", (0.0, 0.0, 1.1), (0.4, 0.4, 0.04))], [0])
    params = P.model_copy(update={"collision_max_iterations": 12})
    fams = ("endpoints", "velocity", "acceleration")
    full = collision_loop(EEQP(prob, params, fams), base, obs, params)
    quick = collision_loop(EEQP(prob, params, fams), base, obs, params, give_up=True)
    assert full.iterations == 12 and quick.iterations < 12
    # What it gives up on is no worse than the best the full loop found, and still the slab.
    assert not quick.collision_free and quick.colliding == full.colliding
    assert quick.collision_length == full.collision_length and np.array_equal(quick.ctrl, full.ctrl)


def test_a_loop_that_may_give_up_still_clears_what_it_can():
    prob, base = reach_problem()
    obs = ObstacleSet([box("post", (0.25, -0.07, 1.05), (0.06, 0.06, 0.3))], [0])
    params = P.model_copy(update={"collision_max_iterations": 40, "r_S": 0.1})
    fams = ("endpoints", "velocity", "acceleration")
    full = collision_loop(EEQP(prob, params, fams), base, obs, params)
    quick = collision_loop(EEQP(prob, params, fams), base, obs, params, give_up=True)
    assert quick.collision_free and quick.history == full.history
    assert np.array_equal(quick.ctrl, full.ctrl)


@settings(max_examples=60, deadline=None)
@given(st.floats(-7.0, 7.0), st.integers(1, 300), st.integers(0, 2**31 - 1))
def test_one_yaw_for_all_samples_gives_the_vertices_of_a_yaw_per_sample(yaw, m, seed):
    rng = np.random.default_rng(seed)
    pB = rng.uniform(-3.0, 3.0, (m, 3))
    pE = pB + rng.uniform(-0.5, 0.5, (m, 3))
    once = shape_vertices(pB, pE, yaw, P.r_S, P.l_C)
    each = shape_vertices(pB, pE, np.full(m, yaw), P.r_S, P.l_C)
    assert once.shape == (m, 6, 3) and np.array_equal(once, each)
