"""Base trajectory QP (Sec. IV): each constraint family binds in a case built for it, and the
solution violates it once the family is removed."""

import numpy as np
import pytest

from planner_core.base_trajectory import Cell, Leg, _LegQP, allocate_durations, solve_leg, trapezoid_time
from planner_core.errors import PlanningError
from planner_core.frames import flatness_attitude
from planner_core.params import Params
from planner_core.polytope import Polytope

P = Params()


def box_cell(lo, hi, kind="moving"):
    poly = Polytope.box(np.asarray(lo, float), np.asarray(hi, float))
    return Cell(poly.A, poly.b, kind)


def straight_leg(length, duration, cells=None):
    a, b = np.array([0.0, 0.0, 1.0]), np.array([length, 0.0, 1.0])
    cells = cells or (box_cell([-1, -1, 0], [length + 1, 1, 2]),)
    return Leg(a, b, tuple(cells), np.array([a, b]), {i: duration / len(cells) for i in range(len(cells))})


def solve(leg, relax=None):
    durations = np.array([leg.fixed_durations[i] for i in range(len(leg.cells))])
    qp = _LegQP(leg, durations, P)
    res = qp.solve(relax=relax)
    assert res.ok, res.status
    return qp.curve(res.x, 0.0, durations)


def dense(curve, order=0):
    t = np.linspace(curve.t_start, curve.t_end, 2001)
    return curve.evaluate(t, order)


def test_velocity_family_binds():
    cells = tuple(box_cell([-1, -1, 0], [3, 1, 2]) for _ in range(3))
    leg = straight_leg(2.0, 6.0, cells)  # min jerk would peak at 1.875 * 2 / 6 = 0.625 m/s
    assert np.abs(dense(solve(leg), 1)).max() <= P.base_v_max + 1e-6
    assert np.abs(dense(solve(leg, relax="velocity"), 1)).max() > P.base_v_max + 0.05


def test_acceleration_family_binds():
    cells = tuple(box_cell([-1, -1, 0], [1.3, 1, 2]) for _ in range(4))
    leg = straight_leg(0.3, 1.2, cells)  # min jerk would peak at 5.77 * 0.3 / 1.44 = 1.2 m/s^2
    assert np.abs(dense(solve(leg), 2)).max() <= P.base_a_max + 1e-6
    assert np.abs(dense(solve(leg, relax="acceleration"), 2)).max() > P.base_a_max + 0.05


def l_shaped_leg():
    a, m, b = np.array([0.0, 0.0, 1.0]), np.array([2.0, 0.0, 1.0]), np.array([2.0, 2.0, 1.0])
    cells = (box_cell([-0.3, -0.3, 0.7], [2.3, 0.3, 1.3]), box_cell([1.7, -0.3, 0.7], [2.3, 2.3, 1.3]))
    return Leg(a, b, cells, np.array([a, m, b]), {0: 6.0, 1: 6.0})


def _outside(curve, leg):
    t = np.linspace(curve.t_start, curve.t_end, 2001)
    p = curve.evaluate(t)
    seg = curve.segment_of(t)
    worst = 0.0
    for k, cell in enumerate(leg.cells):
        m = seg == k
        worst = max(worst, float(np.max(p[m] @ cell.A.T - cell.b)))
    return worst


def test_corridor_family_binds():
    leg = l_shaped_leg()
    assert _outside(solve(leg), leg) <= 1e-6
    assert _outside(solve(leg, relax="corridor"), leg) > 0.05


def test_manipulation_family_binds():
    a, b = np.array([0.0, 0.0, 1.5]), np.array([1.0, 0.0, 1.0])
    # Unconstrained, min jerk is at z = 1.018 at the joint (t = 3 of 3.6 s): above the thin box.
    cells = (box_cell([-1, -1, 0], [3, 1, 2]), box_cell([0.9, -0.05, 0.99], [1.1, 0.05, 1.01], "manipulation"))
    leg = Leg(a, b, cells, np.array([a, b]), {0: 3.0, 1: 0.6})
    assert _outside(solve(leg), leg) <= 1e-6
    assert _outside(solve(leg, relax="manipulation"), leg) > 1e-3


def test_continuity_and_rest_families_bind():
    leg = l_shaped_leg()
    c = solve(leg)
    t = c.knots[1]
    for order in (0, 1, 2):
        left = c.evaluate([t - 1e-9], order)[0]
        right = c.evaluate([t + 1e-9], order)[0]
        assert np.allclose(left, right, atol=1e-6)
    assert np.allclose(c.evaluate([0.0], 1), 0, atol=1e-9) and np.allclose(c.evaluate([c.t_end], 2), 0, atol=1e-9)
    broken = solve(leg, relax="continuity")
    jumps = [np.abs(broken.evaluate([t - 1e-9], o)[0] - broken.evaluate([t + 1e-9], o)[0]).max() for o in (0, 1, 2)]
    assert max(jumps) > 1e-3
    free_ends = solve(leg, relax="endpoints")
    assert np.linalg.norm(free_ends.evaluate([0.0])[0] - leg.p_start) > 1e-3 or \
        np.abs(free_ends.evaluate([0.0], 1)).max() > 1e-3


def test_infeasible_leg_names_the_family():
    # Half a metre of corridor for 2 m of travel: the durations keep growing, then it fails.
    a, b = np.array([0.0, 0.0, 1.0]), np.array([2.0, 0.0, 1.0])
    cells = (box_cell([-0.1, -0.1, 0.9], [0.5, 0.1, 1.1]), box_cell([1.5, -0.1, 0.9], [2.1, 0.1, 1.1]))
    leg = Leg(a, b, cells, np.array([a, [1.0, 0.0, 1.0], b]))
    with pytest.raises(PlanningError) as e:
        solve_leg(leg, P.model_copy(update={"time_retries": 1}), 0.0, "start -> end")
    assert e.value.failure.stage == "base_trajectory"
    assert "start -> end" in e.value.failure.reason and "corridor" in e.value.failure.reason


def test_trapezoid_allocation_respects_limits():
    d = np.linspace(0, 3.0, 31)
    t = trapezoid_time(d, 0.5, 1.0)
    assert t[0] == 0 and np.all(np.diff(t) > 0)
    assert t[-1] == pytest.approx(3.0 / 0.5 + 0.5 / 1.0)
    durations = allocate_durations(np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0.0]]), P)
    assert durations.shape == (2,) and np.all(durations > 0)


def test_flatness_attitude_is_a_rotation_with_thrust_along_r3():
    rng = np.random.default_rng(0)
    acc = rng.normal(scale=2.0, size=(50, 3))
    yaw = rng.uniform(-np.pi, np.pi, 50)
    R = flatness_attitude(acc, yaw, 9.81)
    assert np.allclose(np.einsum("mji,mjk->mik", R, R), np.eye(3), atol=1e-12)
    assert np.allclose(np.linalg.det(R), 1.0)
    f = acc + [0, 0, 9.81]
    assert np.allclose(R[:, :, 2], f / np.linalg.norm(f, axis=1, keepdims=True))
    # The body x axis points along the yaw in the horizontal plane.
    assert np.all(np.einsum("mi,mi->m", R[:, :2, 0], np.stack([np.cos(yaw), np.sin(yaw)], 1)) > 0)
