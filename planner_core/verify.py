"""The independent verifier: does the plan do what the paper promises, whatever it says of itself?

It shares no code with the constraint builders (corridor, trajectories, collision loop): it reads
only the scene, the parameters, the Delta arm kinematics and the plan's *samples* (the true base and
end-effector curves, not the Bezier fits the QPs used), and re-derives everything else itself (the
flatness attitude, the yaw rotation, the rotor disk, the shape polyhedron, point-to-box distances).
It trusts nothing the plan states: the base curve is evaluated again from its control points, every
stated velocity and acceleration is checked against differences of the sampled positions, and
every limit is checked on the stated values, on the values derived from the positions and on the
curve's. A plan is "ok" only if every check below passes; the report goes into the plan
(``Plan.verification``). ``verify_plan_file`` does the same from a plan file alone (its embedded
scene, that scene's parameters; ``aerial-pnp verify``), so it verifies plans of other planners too.

Conventions: world frame z-up, SI units, yaw in radians (degrees in the report where it says so),
half-spaces ``A p <= b``. ``R_psi`` is the rotation by the task yaw ``psi`` about z. The
*manipulation samples* (the arm moves) are those whose phase is "reaching", "gripping" or
"retracting", or whose time lies in some manipulation's *arm window* ``[t_B, t_retracted]``. The
*near-task samples* (the robot is its real shape) are those whose phase is one of these or
"approaching" or "departing", or whose time lies in some manipulation's near-task window
``[t_approach, t_depart]`` (``t_B``, ``t_retracted`` standing in for a time that is missing or
``None``, as in older plans); every other sample is *flying*. The "approaching" and "departing"
samples are not manipulation samples: the arm is retracted then. Phase labels only ever add
samples to the stricter scope of a check (never excuse the end-effector from being retracted).

Derived values. At each sample ``k`` with neighbours ``L < k < R``, the nearest samples at least
``MIN_STENCIL_STEP`` (5 ms) before and after (so that a short last step, or a finer sampling, does
not magnify the file's rounding of the positions to 1e-7 m), the positions alone give: the
derivative of the parabola through the three (second order), the mean velocity
``(p_R - p_L) / (t_R - t_L)`` and the second divided difference ``2 p[t_L, t_k, t_R]``. The last two
are, per axis, the velocity and the acceleration of *any* twice differentiable curve through the
samples somewhere in ``[t_L, t_R]``: a valid plan never exceeds a limit with them (beyond the
rounding allowances ``DERIVED_VELOCITY_TOL`` = 1e-4 m/s and ``DERIVED_ACCELERATION_TOL`` = 1e-2
m/s^2), and a plan whose positions move faster than it says does.

Checks (``CHECK_NAMES``; the unit of each ``worst`` in ``CHECK_UNITS``), each ``{"ok", "worst",
"at_t", "detail"}``. ``worst`` is the *excess* over the bound (positive = violated by that much,
zero or negative = slack) unless said otherwise; ``at_t`` [s] is the time of the worst sample
(``None`` when no sample is in scope). Where a check compares several quantities, ``worst`` is the
largest error as a multiple of its tolerance, minus 1 ("tolerances"):

- ``sample_step``: every step ``t[k+1] - t[k]`` lies in ``(0, 0.01 + 1e-9]`` s. worst = the
  largest step minus 0.01 s [s].
- ``base_trajectory``: the plan's own base curve (``knots`` K+1, ``control_points`` K x (n+1) x 3,
  the piecewise Bezier of docs/plan-format.md), evaluated here again at the sample times, the
  midpoints between them and its knots: every base sample within ``TRAJECTORY_TOL`` (1e-5 m) of the
  curve at its time, and the samples spanning the curve's ``[knots[0], knots[-1]]`` (within
  ``TIME_TOL``). worst = the largest distance minus the tolerance [m]. Fails when a plan file states
  no curve or a malformed one; passes, saying so, when ``verify`` is called without one (the
  curve's values then drop out of the limit checks below).
- ``base_derivatives``, ``ee_derivatives``: at every sample with both neighbours, the stated
  velocity within ``VELOCITY_AGREEMENT_TOL`` (2e-3 m/s) of the positions' derivative and the stated
  acceleration within ``ACCELERATION_AGREEMENT_TOL`` (0.05 m/s^2) of their second divided difference
  (Euclidean norms; the parabola's error is ``h^2/6`` times the jerk, the second difference's
  ``h/3`` times a jump of the jerk: 1e-4 m/s and 0.012 m/s^2 on the bundled plans). This catches a
  plan played faster than its stated velocities, stated values changed alone, and jumps.
  worst [tolerances].
- ``start_end``: the base at the scene's ``start`` at the first sample and at its ``end`` at the
  last, within ``REST_POSITION_TOL`` (1e-4 m), at rest there: stated speed and the speed from the
  positions over the first (last) step within ``REST_SPEED_TOL`` (1e-3 m/s), stated acceleration
  within ``REST_ACCELERATION_TOL`` (1e-2 m/s^2). worst [tolerances].
- ``tasks``: one manipulation per task of the scene, in order (``index`` i for the i-th), of the
  task's ``kind`` and at its ``position`` (within ``TASK_POSITION_TOL``, 1e-6 m); its times finite
  and in order (``t_B <= t_G``, ``t_G + t_grip <= t_retracted``, after the previous manipulation's
  ``t_retracted``) and within the samples; ``t_grip`` at least the gripper's (``params.t_grip``);
  its near-task window within ``hover_distance_max`` (plus ``sqrt 3`` tube half widths) of the
  base's grasp position (the real shape is for near the task only); no sample labelled with a
  manipulation or near-task phase outside every manipulation's window. worst = the *number* of
  problems; ``at_t`` the first's.
- ``base_in_corridor``: each base sample ``p`` satisfies ``A p <= b + tol`` of at least one span
  whose ``[t_start, t_end]`` contains its time. The violation of a span is its largest row of
  ``(A p - b) / ||A_row||`` (a distance [m]); a sample takes its best covering span; a sample that
  no span covers fails (its violation is then measured against every span, so it stays finite).
  worst = max violation [m].
- ``base_velocity``, ``base_acceleration``: per axis ``|v| <= base_v_max``, ``|a| <= base_a_max``
  for every stated sample (``+ tol``), every mean velocity and second difference of the positions
  (``+`` the rounding allowances above) and the curve at its resampling (``+ tol``). worst = max
  ``|component|`` - limit [m/s, m/s^2]; ``detail`` says which source it is.
- ``ee_velocity``, ``ee_acceleration``: the same with ``ee_v_max``, ``ee_a_max``, stated and from
  the end-effector's positions, over the manipulation samples only: while flying the arm is held
  at its top point, so the end-effector moves with the base and the base limits govern it.
- ``grip_base_at_rest``: over ``[t_G, t_G + t_grip]`` of each manipulation the base's speed, stated,
  mean over each stencil inside the window and the curve's, within ``REST_SPEED_TOL`` (1e-3 m/s).
  worst = max speed - the tolerance [m/s].
- ``yaw``: over each manipulation's near-task window (which holds its arm window) the sampled yaw
  within ``YAW_TOL`` (1e-4 rad) of the manipulation's ``yaw``, and that within the task's
  ``yaw_tolerance_deg`` of the scene task's yaw (both wrapped to (-pi, pi]). worst = the larger
  excess [deg].
- ``tilt``: wherever the arm works (the manipulation samples; the curve over the arm windows) the
  tilt of the flatness attitude, ``acos(r3 . e3)`` with ``r3 = (a + g e3)/||a + g e3||``, at most
  ``params.tilt_max_deg``: the bound the revised workspace was verified for. From the stated
  accelerations (``+ tol``), the positions' second differences (``+ DERIVED_TILT_TOL``, 0.1 deg) and
  the curve's (``+ tol``). worst = max tilt - the bound [deg].
- ``arm_retracted``: at every sample outside every arm window (by time: a phase label does not
  excuse it) the end-effector at its retracted point in the yaw frame, ``p_E = p_B + R_psi p_top``
  with ``psi`` the sampled yaw and ``p_top = [(w_min + w_max)_x / 2, (w_min + w_max)_y / 2,
  w_max_z - 0.03]`` (docs/deviations.md, "The arm while flying"), within ``RETRACTED_TOL``
  (1e-4 m). worst = the largest distance minus the tolerance [m].
- ``gripper_in_sphere``: at the same samples the open gripper (the shape polyhedron's lower
  vertices, ``p_E + R_psi [l_C cos phi_i, l_C sin phi_i, -l_C]``) within ``r_S + tol`` of the base:
  its upper vertices lie on the sphere, so the whole polyhedron is inside the flying model. worst =
  the largest distance - ``r_S`` [m].
- ``geometric_feasibility``: over ``[t_B, t_retracted]`` of each manipulation,
  ``w_min - tol <= R_psi^T (p_E - p_B) <= w_max + tol`` with the true sampled base. worst = max
  excess over the box [m].
- ``reachability``: every sample's end-effector in the body frame, ``R_B^T (p_E - p_B)`` with
  ``R_B`` from differential flatness of the sampled base acceleration and yaw
  (``r3 = (a + g e3)/||a + g e3||``, ``r_g = [cos yaw, sin yaw, 0]``, ``r2 = r3 x r_g`` normalised,
  ``r1 = r2 x r3``), has an exact IK solution within the joint limits. worst = the *number* of
  failing samples; ``at_t`` the first failure.
- ``grasp_hold``: over ``[t_G, t_G + t_grip]``: ``||p_E - p_O|| <= 1e-3`` m and the speed, stated
  and mean over each stencil inside the window, ``<= 1e-3`` m/s. worst = max of (position error -
  1e-3, speed - 1e-3) [m resp. m/s].
- ``grasp_cone``: over the manipulation's cone windows ``[t_cone_reach, t_G]`` and
  ``[t_G + t_grip, t_cone_retract]`` (when the plan does not state them: ``[t_B + tau_C (t_G - t_B),
  t_G]`` and the mirrored retract window ``[t_G + t_grip, t_G + t_grip + (1 - tau_C)(t_retracted -
  t_G - t_grip)]``); a stated window is never taken shorter than ``(1 - tau_C) 2 v_Emax / a_Emax``
  (the paper's reach time's share), so a plan cannot drop the check by its own word; with
  ``l = R_psi^T (p_E - p_O)``: ``|l_x| <= tan(gamma) l_z + tol`` and the same for ``l_y``. worst =
  the real margin, as an angle: the largest ``atan2(max(|l_x|, |l_y|), l_z)`` over the samples at
  least ``CONE_APEX_RADIUS`` (1 mm) from the object, minus ``gamma`` [deg] (at the apex, where the
  metric excess is always about 0, the angle is not defined; the metric test alone decides there).
- ``collision``: flying samples: the sphere of radius ``r_S`` about the base; near-task samples:
  the robot's real shape, the *rotor disk* (a solid cylinder of radius ``r_S`` and thickness
  ``rotor_thickness`` centred on the base, its axis the thrust direction ``r3`` of the sampled base
  acceleration, as for ``reachability``) and the *shape polyhedron* (upper vertices
  ``p_B + R_psi [r_S cos phi_i, r_S sin phi_i, 0]``, lower ``p_E + R_psi [l_C cos phi_i,
  l_C sin phi_i, -l_C]``, ``phi_i = 2 (i-1) pi / 3``, with the task's yaw and the sampled
  end-effector), whose distance is the smaller of the two parts'; against every obstacle box, and
  every mesh obstacle measured to the mesh itself, not the planner's cover of boxes
  (``verify_mesh``: fcl's triangle tree, the inside of a solid mesh by its winding number).
  worst = the minimum signed distance [m] (negative = penetration; passes when ``>= -tol``);
  ``detail`` names the obstacle and the model ("sphere", "rotor disk" or "shape polyhedron") of the
  worst sample. The report's ``min_clearance_by_phase`` holds the minimum over the flying and over
  the near-task samples (``None`` for a phase without samples, or without obstacles).

Collision distances, in four modules of their own (sharing no code with the planner's collision
loop either): the broad phase (``verify_broad_phase``) keeps the (sample, obstacle) pairs whose
bounding boxes are near enough to change a phase's minimum or touch, and hands them over in chunks
of bounded size (the branch and bound's ``best`` carried from chunk to chunk, ties of the minimum
broken by sample then obstacle order); a box listed more than once (same centre, size and yaw: a
stack of copies) is measured once, as its first listing, which is the one a tie names anyway, and
every listing counts as hit. The sphere's signed distance is exact, in numpy (``verify_distance``:
signed point-to-box distance of the base minus ``r_S``); the real shape's is found in stages, each
pruning with bounds ``L <= signed distance <= U`` (negative = penetration), ``best`` the smallest
``U`` known so far over the near-task samples (not the flying ones, so that both minima are exact):
the rotor disk first (``verify_disk``, stages D1 to D3), then the polyhedron (``verify_distance``,
stages 1 to 3).

Every pair left out has ``L >= best`` and ``L >= -tol`` (or a gap beyond the horizon):
``min_clearance_m`` and both ``min_clearance_by_phase`` values are the exact minima over their
samples and every obstacle (no prefilter cap), and every contact is found. A grip repeats one
shape: fcl results are cached per (obstacle, vertices). Mesh obstacles come after the boxes, from
the minima the boxes left, in branch and bound by bounding box (``verify_mesh``): the minima stay
exact over both. ``min_clearance_m`` is ``None`` when the scene has no obstacles (the collision
check then passes with worst ``None``): the report stays JSON-safe.
"""

from __future__ import annotations

import json
import math
import os
from stat import S_ISREG
from types import SimpleNamespace
from typing import TYPE_CHECKING, Any, Callable, Sequence

import numpy as np

from planner_core.delta import DEFAULT_ARM, DeltaArm
from planner_core.scene import Scene, SceneError, load_scene, parse_scene
from planner_core.verify_broad_phase import candidate_pairs
from planner_core.verify_disk import disk_distances, disk_half_width, disk_rotation
from planner_core.verify_distance import (
    PHI,
    PRISM_FACES,
    Boxes,
    polyhedron_distances,
    sdf_pairs,
    shape_polyhedron_vertices,
    yaw_rotation,
)
from planner_core.verify_distance import (
    point_box_signed_distance as point_box_signed_distance,  # re-exported: studio.plots, tests
)
from planner_core.verify_mesh import MeshSet, shape_distances, sphere_distances

if TYPE_CHECKING:
    from planner_core.params import Params

CHECK_NAMES = (
    "sample_step",
    "base_trajectory",
    "base_derivatives",
    "ee_derivatives",
    "start_end",
    "tasks",
    "base_in_corridor",
    "base_velocity",
    "base_acceleration",
    "ee_velocity",
    "ee_acceleration",
    "grip_base_at_rest",
    "yaw",
    "tilt",
    "arm_retracted",
    "gripper_in_sphere",
    "geometric_feasibility",
    "reachability",
    "grasp_hold",
    "grasp_cone",
    "collision",
)

CHECK_UNITS = {
    "sample_step": "s",
    "base_trajectory": "m",
    "base_derivatives": "tolerances",
    "ee_derivatives": "tolerances",
    "start_end": "tolerances",
    "tasks": "problems",
    "base_in_corridor": "m",
    "base_velocity": "m/s",
    "base_acceleration": "m/s^2",
    "ee_velocity": "m/s",
    "ee_acceleration": "m/s^2",
    "grip_base_at_rest": "m/s",
    "yaw": "deg",
    "tilt": "deg",
    "arm_retracted": "m",
    "gripper_in_sphere": "m",
    "geometric_feasibility": "m",
    "reachability": "samples",
    "grasp_hold": "m or m/s",
    "grasp_cone": "deg",
    "collision": "m",
}
"""The unit of each check's ``worst`` ("tolerances": the error as a multiple of its tolerance,
minus 1)."""

MAX_SAMPLE_DT = 0.01
"""Largest allowed step between samples [s]."""
STEP_TOL = 1e-9
"""Tolerance on the sample step [s]."""
TIME_TOL = 1e-6
"""Tolerance on the ends of time windows and corridor spans, and between the first and last sample
times and the base curve's ends [s] (the plan file rounds times to 1e-7 s)."""
HOLD_POSITION_TOL = 1e-3
"""Largest distance of the end-effector from the object while gripping [m]."""
HOLD_SPEED_TOL = 1e-3
"""Largest end-effector speed while gripping [m/s]."""
TRAJECTORY_TOL = 1e-5
"""Largest distance of a base sample from the plan's base curve at its time [m]."""
MIN_STENCIL_STEP = 0.005
"""Shortest step of a difference stencil either side of its sample [s]: shorter steps (the last
one, a finer sampling) would magnify the positions' rounding (1e-7 m in the plan file)."""
VELOCITY_AGREEMENT_TOL = 2e-3
"""Largest difference between a stated velocity and the sampled positions' derivative [m/s]."""
ACCELERATION_AGREEMENT_TOL = 0.05
"""Largest difference between a stated acceleration and the positions' second derivative [m/s^2]."""
DERIVED_VELOCITY_TOL = 1e-4
"""Allowance of a velocity derived from the positions over its limit: their rounding [m/s]."""
DERIVED_ACCELERATION_TOL = 1e-2
"""Allowance of an acceleration derived from the positions over its limit: their rounding
[m/s^2]."""
REST_POSITION_TOL = 1e-4
"""Largest distance of the base from the scene's start and end [m]."""
REST_SPEED_TOL = 1e-3
"""Largest base speed at the start, at the end and while gripping [m/s]."""
REST_ACCELERATION_TOL = 1e-2
"""Largest base acceleration at the start and at the end [m/s^2]."""
TASK_POSITION_TOL = 1e-6
"""Largest distance of a manipulation's object position from its task's [m]."""
YAW_TOL = 1e-4
"""Largest difference of the sampled yaw from the manipulation's near its task [rad]."""
DERIVED_TILT_TOL = math.radians(0.1)
"""Allowance of a tilt from the positions' second differences over its bound: their rounding
[rad]."""
RETRACTED_TOL = 1e-4
"""Largest distance of the end-effector from its retracted point while the arm does not work [m]."""
TOP_POINT_DROP = 0.03
"""The retracted point lies this far below the revised workspace's top (docs/deviations.md) [m]."""
CONE_APEX_RADIUS = 1e-3
"""Within this distance of the object the cone's angle is not measured (the EE is at the object)
[m]."""

MANIPULATION_PHASES = frozenset({"reaching", "gripping", "retracting"})
"""Phases in which the arm moves: the end-effector checks apply to them."""
NEAR_TASK_PHASES = MANIPULATION_PHASES | {"approaching", "departing"}
"""Phases in which the robot is its real shape (rotor disk and shape polyhedron) for the collision
check."""
BROAD_PHASE = True
"""Whether ``verify`` culls pairs by the broad phase (the tests turn it off to compare)."""


# ----------------------------------------------------------------------------- geometry
def flatness_attitude(acceleration: np.ndarray, yaw: np.ndarray, gravity: float) -> np.ndarray:
    """Body attitudes ``R_B = [r1 r2 r3]`` (N, 3, 3) from base accelerations (N, 3) [m/s^2] and
    yaws (N,) [rad] by differential flatness (z-up, gravity ``-g e3``): ``r3 = (a + g e3) /
    ||a + g e3||`` (``e3`` in free fall), ``r2 = r3 x r_g / ||r3 x r_g||`` with ``r_g = [cos yaw,
    sin yaw, 0]``, ``r1 = r2 x r3``."""
    a = np.atleast_2d(np.asarray(acceleration, float))
    yaw = np.broadcast_to(np.asarray(yaw, float), (len(a),))
    x, y, z = thrust_axis(a, gravity).T
    cy, sy = np.cos(yaw), np.sin(yaw)
    ux, uy, uz = -z * sy, z * cy, x * sy - y * cy  # r3 x r_g
    m = np.sqrt(ux * ux + uy * uy + uz * uz)
    ux, uy, uz = ux / m, uy / m, uz / m
    R = np.empty((len(a), 3, 3))
    R[:, 0, 0], R[:, 1, 0], R[:, 2, 0] = (
        uy * z - uz * y,
        uz * x - ux * z,
        ux * y - uy * x,
    )  # r1 = r2 x r3
    R[:, 0, 1], R[:, 1, 1], R[:, 2, 1] = ux, uy, uz
    R[:, 0, 2], R[:, 1, 2], R[:, 2, 2] = x, y, z
    return R


def _body_points(
    acceleration: np.ndarray, yaw: np.ndarray, d: np.ndarray, gravity: float
) -> np.ndarray:
    """``R_B^T d`` (N, 3) for offsets ``d`` (N, 3) [m] in the world, ``R_B`` the attitudes of
    ``flatness_attitude``: each body axis dotted with ``d``, summed from zero in axis order, as
    ``np.einsum("nji,nj->ni", R_B, d)`` does (the same bits), without building the (N, 3, 3)."""
    x, y, z = thrust_axis(np.atleast_2d(np.asarray(acceleration, float)), gravity).T
    yaw = np.broadcast_to(np.asarray(yaw, float), x.shape)
    cy, sy = np.cos(yaw), np.sin(yaw)
    ux, uy, uz = -z * sy, z * cy, x * sy - y * cy  # r3 x r_g
    m = np.sqrt(ux * ux + uy * uy + uz * uz)
    ux, uy, uz = ux / m, uy / m, uz / m
    axes = ((uy * z - uz * y, uz * x - ux * z, ux * y - uy * x), (ux, uy, uz), (x, y, z))
    d0, d1, d2 = d[:, 0], d[:, 1], d[:, 2]
    return np.stack([((0.0 + r[0] * d0) + r[1] * d1) + r[2] * d2 for r in axes], axis=1)


def thrust_axis(acceleration: np.ndarray, gravity: float) -> np.ndarray:
    """Thrust directions ``r3 = (a + g e3) / ||a + g e3||`` (N, 3) of base accelerations (N, 3)
    [m/s^2] (z-up, gravity ``-g e3``; ``e3`` in free fall): the body z axis, the rotor disk's
    axis."""
    a = np.atleast_2d(np.asarray(acceleration, float))
    f = a + np.array([0.0, 0.0, gravity])
    n = _norm3(f)
    free_fall = n <= 1e-9
    scale = np.where(free_fall, 1.0, n)
    axis: np.ndarray = np.stack([f[:, 0] / scale, f[:, 1] / scale, f[:, 2] / scale], axis=1)
    axis[free_fall] = [0.0, 0.0, 1.0]
    return axis


# ------------------------------------------------------------------------------ helpers
def _check(ok: bool, worst: float | None, at_t: float | None, detail: str) -> dict[str, Any]:
    return {
        "ok": bool(ok),
        "worst": None if worst is None else float(worst),
        "at_t": None if at_t is None else float(at_t),
        "detail": detail,
    }


def _window(t: np.ndarray, lo: float, hi: float) -> np.ndarray:
    return (t >= lo - TIME_TOL) & (t <= hi + TIME_TOL)


# Row-wise reductions of (m, 3) arrays, a column at a time: numpy's reduction over a short last
# axis runs a loop per row. Its sum adds a row's three in order, ((x0 + x1) + x2), as these do, and
# a maximum or a logical "or" is exact in any order: the same bits.
def _sum3(x: np.ndarray) -> np.ndarray:
    """``x.sum(axis=1)`` of an (m, 3) array."""
    out: np.ndarray = (x[:, 0] + x[:, 1]) + x[:, 2]
    return out


def _norm3(x: np.ndarray) -> np.ndarray:
    """``np.linalg.norm(x, axis=1)`` of an (m, 3) array."""
    out: np.ndarray = np.sqrt(_sum3(x * x))
    return out


def _max3(x: np.ndarray) -> np.ndarray:
    """``x.max(axis=1)`` of an (m, 3) array."""
    out: np.ndarray = np.maximum(np.maximum(x[:, 0], x[:, 1]), x[:, 2])
    return out


def _any3(x: np.ndarray) -> np.ndarray:
    """``x.any(axis=1)`` of an (m, 3) boolean array."""
    out: np.ndarray = x[:, 0] | x[:, 1] | x[:, 2]
    return out


def _array(x: Any, shape_tail: tuple[int, ...], name: str, m: int) -> np.ndarray:
    a = np.asarray(x, float)
    if a.shape != (m, *shape_tail):
        raise ValueError(f"samples.{name} must have shape {(m, *shape_tail)}, got {a.shape}")
    return a


def _all_finite(t: np.ndarray, **arrays: np.ndarray) -> None:
    """``_nonfinite_samples`` when every sample is known to be finite."""
    return None


def _nonfinite_samples(t: np.ndarray, **arrays: np.ndarray) -> dict[str, Any] | None:
    """A failed check naming the first non-finite sample of ``arrays``, or ``None`` when all are
    finite."""
    for name, a in arrays.items():
        if a.size == 0:  # no samples of this kind (e.g. no manipulation): nothing to be non-finite
            continue
        bad = ~np.isfinite(a.reshape(len(a), -1)).all(axis=1)
        if bad.any():
            k = int(np.argmax(bad))
            return _check(
                False,
                None,
                float(t[k]),
                f"{int(bad.sum())} non-finite samples of {name}, first at t = {t[k]:.3f} s",
            )
    return None


def _missing_ee(manipulations: Sequence[Any]) -> dict[str, Any]:
    if manipulations:
        return _check(False, None, None, "no end-effector samples, but the plan has manipulations")
    return _check(
        True, None, None, "no end-effector samples and no manipulations: nothing to check"
    )


# ------------------------------------------------------------------------------- checks
def _sample_step(t: np.ndarray) -> dict[str, Any]:
    if len(t) < 2:
        return _check(True, -MAX_SAMPLE_DT, None, f"{len(t)} sample(s): no step")
    dt = np.diff(t)
    k = int(np.argmax(dt))
    bad_order = int((dt <= 0.0).sum())
    ok = dt[k] <= MAX_SAMPLE_DT + STEP_TOL and bad_order == 0
    detail = f"max step {dt[k]:.6g} s after t = {t[k]:.3f} s (limit {MAX_SAMPLE_DT:g} s)"
    if bad_order:
        j = int(np.argmax(dt <= 0.0))
        detail += f"; {bad_order} steps not increasing, first after t = {t[j]:.3f} s"
    return _check(ok, dt[k] - MAX_SAMPLE_DT, t[k], detail)


def _base_in_corridor(
    t: np.ndarray, p: np.ndarray, corridor: Sequence[Any], tol: float
) -> dict[str, Any]:
    if len(t) == 0:
        return _check(True, 0.0, None, "no samples")
    if not corridor:
        return _check(False, 0.0, None, "the corridor is empty")
    spans = []
    for span in corridor:
        A = np.atleast_2d(np.asarray(span.A, float))
        b = np.asarray(span.b, float).reshape(-1)
        norms = np.linalg.norm(A, axis=1)
        norms = np.where(norms > 0.0, norms, 1.0)
        spans.append((A / norms[:, None], b / norms, float(span.t_start), float(span.t_end)))

    def violation(A: np.ndarray, b: np.ndarray, P: np.ndarray) -> np.ndarray:
        if len(b) == 0:
            return np.full(len(P), -np.inf)
        # the largest row per sample, over contiguous rows (exact in any order)
        v = np.maximum.reduce(np.ascontiguousarray((P @ A.T - b).T), axis=0)
        return np.where(np.isnan(v), np.inf, v)

    order = np.argsort(t, kind="stable")
    ts = t[order]
    best = np.full(len(t), np.inf)  # per sample: smallest violation over the spans covering it
    for A, b, t0, t1 in spans:
        inside = order[
            np.searchsorted(ts, t0 - TIME_TOL, side="left") : np.searchsorted(
                ts, t1 + TIME_TOL, side="right"
            )
        ]
        if len(inside):
            best[inside] = np.minimum(best[inside], violation(A, b, p[inside]))
    uncovered = np.isposinf(best)
    if uncovered.any():  # measured against every span, to keep the number finite and telling
        rows = np.flatnonzero(uncovered)
        best[rows] = np.min([violation(A, b, p[rows]) for A, b, _, _ in spans], axis=0)
    k = int(np.argmax(best))
    n_out = int((best > tol).sum())
    ok = n_out == 0 and not uncovered.any()
    detail = f"max violation {best[k]:.3g} m at t = {t[k]:.3f} s"
    if n_out:
        detail += f"; {n_out} samples outside their spans"
    if uncovered.any():
        j = int(np.argmax(uncovered))
        detail += f"; {int(uncovered.sum())} samples covered by no span, first at t = {t[j]:.3f} s"
    return _check(ok, best[k], t[k], detail)


def _geometric_feasibility(
    t: np.ndarray,
    p_B: np.ndarray,
    p_E: np.ndarray,
    manipulations: Sequence[Any],
    w_min: np.ndarray,
    w_max: np.ndarray,
    tol: float,
) -> dict[str, Any]:
    worst, at_t, where = -math.inf, None, ""
    n_bad, n_in = 0, 0
    for m in manipulations:
        sel = _window(t, m.t_B, m.t_retracted)
        if not sel.any():
            continue
        local = (p_E[sel] - p_B[sel]) @ yaw_rotation(m.yaw)  # rows: R_psi^T (p_E - p_B)
        excess = np.maximum(w_min - local, local - w_max)  # (k, 3)
        n_in += int(sel.sum())
        n_bad += int((_max3(excess) > tol).sum())
        k, axis = np.unravel_index(int(np.argmax(excess)), excess.shape)
        if excess[k, axis] > worst:
            worst, at_t = float(excess[k, axis]), float(t[sel][k])
            where = f"task {m.index}, axis {'xyz'[axis]}, local {np.round(local[k], 4).tolist()} m"
    if n_in == 0:
        return _check(not manipulations, 0.0, None, "no samples in any manipulation window")
    detail = f"max excess over [w_min, w_max] {worst:.3g} m at t = {at_t:.3f} s ({where})"
    if n_bad:
        detail += f"; {n_bad} samples outside the box"
    return _check(n_bad == 0, worst, at_t, detail)


def _reachability(
    t: np.ndarray,
    p_B: np.ndarray,
    a_B: np.ndarray,
    yaw_B: np.ndarray,
    p_E: np.ndarray,
    arm: DeltaArm,
    gravity: float,
) -> dict[str, Any]:
    body = _body_points(a_B, yaw_B, p_E - p_B, gravity)  # rows: R_B^T (p_E - p_B)
    _, ok = arm.ik_body_many(body)
    bad = ~np.asarray(ok, bool)
    n_bad = int(bad.sum())
    if n_bad == 0:
        return _check(True, 0.0, None, f"all {len(t)} samples reachable within the joint limits")
    k = int(np.argmax(bad))
    return _check(
        False,
        float(n_bad),
        t[k],
        f"{n_bad} samples unreachable (exact IK, joint limits), first at t = {t[k]:.3f} s "
        f"with the body-frame point {np.round(body[k], 4).tolist()} m",
    )


def _grasp_hold(
    t: np.ndarray,
    p_E: np.ndarray,
    v_E: np.ndarray,
    manipulations: Sequence[Any],
    k: np.ndarray,
    L: np.ndarray,
    R: np.ndarray,
    v_mean: np.ndarray,
) -> dict[str, Any]:
    """``v_mean`` (len(k), 3): the mean velocities from the positions over the stencils
    ``L, k, R``; a sample's speed is the larger of its stated one and that, where its stencil is in
    the window."""
    worst, at_t, where, n_bad = -math.inf, None, "", 0
    empty: list[int] = []
    derived = np.zeros(len(t))
    for m in manipulations:
        sel = _window(t, m.t_G, m.t_G + m.t_grip)
        if not sel.any():
            empty.append(m.index)
            continue
        inside = sel[L] & sel[R]
        derived[:] = 0.0
        derived[k[inside]] = _norm3(v_mean[inside])
        err = _norm3(p_E[sel] - np.asarray(m.position, float))
        speed = np.maximum(_norm3(v_E[sel]), derived[sel])
        excess = np.maximum(err - HOLD_POSITION_TOL, speed - HOLD_SPEED_TOL)
        n_bad += int((excess > 0.0).sum())
        j = int(np.argmax(excess))
        if excess[j] > worst:
            worst, at_t = float(excess[j]), float(t[sel][j])
            where = (
                f"task {m.index}: max |p_E - p_O| = {err.max():.3g} m, "
                f"max |v_E| = {speed.max():.3g} m/s"
            )
    if not manipulations:
        return _check(True, 0.0, None, "no manipulations")
    if at_t is None:
        return _check(False, 0.0, None, f"no samples in the grip window of task(s) {empty}")
    detail = (
        f"worst excess {worst:.3g} at t = {at_t:.3f} s ({where}; "
        f"limits {HOLD_POSITION_TOL:g} m, {HOLD_SPEED_TOL:g} m/s)"
    )
    if n_bad:
        detail += f"; {n_bad} samples fail"
    if empty:
        detail += f"; no samples in the grip window of task(s) {empty}"
    return _check(n_bad == 0 and not empty, worst, at_t, detail)


def _cone_windows(m: Any, tau_C: float, least: float) -> tuple[tuple[str, float, float], ...]:
    """The approach and departure cone windows [s] of manipulation ``m``: from its stated
    ``t_cone_reach`` to ``t_G`` and from ``t_G + t_grip`` to ``t_cone_retract`` (else the fractions
    ``tau_C`` of the reach and retract), never shorter than ``least`` [s] nor than the arm's
    window."""
    t_open = m.t_G + m.t_grip
    lo = getattr(m, "t_cone_reach", None)
    hi = getattr(m, "t_cone_retract", None)
    lo = m.t_B + tau_C * (m.t_G - m.t_B) if lo is None else float(lo)
    hi = t_open + (1.0 - tau_C) * (m.t_retracted - t_open) if hi is None else float(hi)
    lo = max(min(lo, m.t_G - least), m.t_B)
    hi = min(max(hi, t_open + least), m.t_retracted)
    return (("approach", lo, m.t_G), ("departure", t_open, hi))


def _grasp_cone(
    t: np.ndarray,
    p_E: np.ndarray,
    manipulations: Sequence[Any],
    gamma: float,
    tau_C: float,
    tol: float,
    least: float,
) -> dict[str, Any]:
    tan_g = math.tan(gamma)
    worst, at_t, where, n_bad, n_in, deepest = -math.inf, None, "", 0, 0, None
    for m in manipulations:
        windows = _cone_windows(m, tau_C, least)
        R = yaw_rotation(m.yaw)
        for name, lo, hi in windows:
            sel = _window(t, lo, hi)
            if not sel.any():
                continue
            local = (p_E[sel] - np.asarray(m.position, float)) @ R  # rows: R_psi^T (p_E - p_O)
            side = np.maximum(np.abs(local[:, 0]), np.abs(local[:, 1]))
            excess = side - tan_g * local[:, 2]  # [m]: positive outside the cone
            n_in += int(sel.sum())
            bad = excess > tol
            n_bad += int(bad.sum())
            if bad.any() and deepest is None:
                deepest = f"first outside at t = {t[sel][int(np.argmax(bad))]:.3f} s"
            # The margin is an angle: off the axis, per axis of the yaw frame; at the apex (within
            # CONE_APEX_RADIUS of the object) it is not defined, and the metric test alone decides.
            far = np.sqrt(_sum3(local * local)) >= CONE_APEX_RADIUS
            if not far.any():
                continue
            angle = np.where(far, np.arctan2(side, local[:, 2]), -np.inf)
            k = int(np.argmax(angle))
            if angle[k] - gamma > worst:
                worst, at_t = float(angle[k] - gamma), float(t[sel][k])
                where = f"task {m.index}, {name}, local {np.round(local[k], 4).tolist()} m"
    if n_in == 0:
        return _check(not manipulations, None, None, "no samples in any cone window")
    if at_t is None:
        return _check(
            n_bad == 0, None, None, f"every cone sample within {CONE_APEX_RADIUS:g} m of the object"
        )
    detail = (
        f"max angle off the vertical {math.degrees(worst + gamma):.2f} deg "
        f"at t = {at_t:.3f} s ({where}; "
        f"gamma = {math.degrees(gamma):.1f} deg: margin {-math.degrees(worst):.2f} deg)"
    )
    if n_bad:
        detail += f"; {n_bad} samples outside the cone, {deepest}"
    return _check(n_bad == 0, math.degrees(worst), at_t, detail)


class _Minimum:
    """The smallest signed distance over pairs seen chunk by chunk, and its pair: the first in
    (sample, obstacle) order among equal values, whatever the order of the chunks."""

    def __init__(self) -> None:
        self.value, self.k, self.j, self.model = math.inf, -1, -1, ""

    def add(self, value: np.ndarray, k: np.ndarray, j: np.ndarray, model: np.ndarray | str) -> None:
        if not len(value):
            return
        v = float(value.min())
        at = np.flatnonzero(value == v)
        i = int(at[np.lexsort((j[at], k[at]))[0]])
        if (v, int(k[i]), int(j[i])) < (self.value, self.k, self.j):
            self.value, self.k, self.j = v, int(k[i]), int(j[i])
            self.model = model if isinstance(model, str) else str(model[i])


def _first_listings(obstacles: Sequence[Any]) -> np.ndarray:
    """For each obstacle the index of the first one with the same centre, size and yaw."""
    key = np.array([[*o.center, *o.size, o.yaw] for o in obstacles], float).reshape(
        len(obstacles), 7
    )
    first: dict[tuple[float, ...], int] = {}  # equal rows (as floats compare) share their first
    return np.array([first.setdefault(tuple(row), i) for i, row in enumerate(key.tolist())], int)


def _is_mesh(o: Any) -> bool:
    """A mesh obstacle (it carries the geometry its scene read); every other one is a box."""
    return getattr(o, "geometry", None) is not None


_COLLISION_STATS = (
    "candidates",
    "pairs",
    "refined",
    "separating_axes",
    "disk_pairs",
    "disk_refined",
    "fcl_collide",
    "fcl_queries",
    "mesh_pairs",
)
"""The collision check's statistics (all counts), in the order it reports them."""


class _Contacts:
    """What the collision check gathers over the obstacles: ``stats`` (counts), ``row_hit`` (m,)
    (samples in contact: signed distance below ``-tol``), ``hit_obstacle`` (n,) (obstacles in
    contact) and the least signed distance [m] of each phase, ``minima`` (``flying``: the sphere,
    ``near_task``: the real shape)."""

    def __init__(self, m: int, n: int) -> None:
        self.stats = dict.fromkeys(_COLLISION_STATS, 0)
        self.row_hit = np.zeros(m, dtype=bool)
        self.hit_obstacle = np.zeros(n, dtype=bool)
        self.minima = {"flying": _Minimum(), "near_task": _Minimum()}


class _NearShape:
    """The real shape at the near-task samples ``idx`` (k,): base positions ``P`` (k, 3) [m], the
    shape polyhedron's vertices ``V`` (k, 6, 3) [m] and the same axis-major ``W`` (3, 6, k), the
    rotor disk's half thickness ``ht`` [m] and the bounding box ``[lo, hi]`` (k, 3) [m] of disk and
    polyhedron together."""

    def __init__(
        self,
        p_B: np.ndarray,
        p_E: np.ndarray,
        axis: np.ndarray,
        yaw_near: np.ndarray,
        idx: np.ndarray,
        r_S: float,
        l_C: float,
        thickness: float,
    ) -> None:
        self.P = P = p_B[idx]
        self.V = V = shape_polyhedron_vertices(P, p_E[idx], yaw_near[idx], r_S, l_C)
        self.W = W = np.ascontiguousarray(V.transpose(2, 1, 0))
        self.ht = 0.5 * thickness
        half = disk_half_width(axis, r_S, self.ht)  # the disk's exact bounding box about the base
        # over the vertices, axis-major (a minimum is exact in any order)
        self.lo = np.minimum(P - half, np.minimum.reduce(W, axis=1).T)
        self.hi = np.maximum(P + half, np.maximum.reduce(W, axis=1).T)


def _collision(
    t: np.ndarray,
    p_B: np.ndarray,
    p_E: np.ndarray,
    axis: np.ndarray,
    near: np.ndarray,
    yaw_near: np.ndarray,
    obstacles: list[Any],
    r_S: float,
    l_C: float,
    thickness: float,
    tol: float,
    cull: bool = True,
) -> tuple[dict[str, Any], float | None, dict[str, float | None], dict[str, int]]:
    """The collision check, ``min_clearance_m``, ``min_clearance_by_phase`` and statistics (pairs
    refined, fcl queries). ``axis`` (k, 3): the thrust axes of the ``near`` samples. The pairs go
    through the broad phase (``candidate_pairs``; every pair when ``cull`` is False) and then the
    exact distances, a chunk at a time; mesh obstacles are measured to the mesh itself, after the
    boxes (``verify_mesh``: branch and bound by bounding box from the minimum the boxes left).

    The steps: the boxes (``_box_contacts``), the meshes (``_mesh_contacts``), the verdict
    (``_collision_verdict``)."""
    found = _Contacts(len(t), len(obstacles))
    by_phase: dict[str, float | None] = {"flying": None, "near_task": None}
    if not obstacles:
        return _check(True, None, None, "no obstacles"), None, by_phase, found.stats
    is_mesh = np.array([_is_mesh(o) for o in obstacles], dtype=bool)
    fly = np.flatnonzero(~near)
    idx = np.flatnonzero(near)
    shape = _NearShape(p_B, p_E, axis, yaw_near, idx, r_S, l_C, thickness) if len(idx) else None
    box_index = np.flatnonzero(~is_mesh)  # the boxes' places among the obstacles
    if len(box_index):
        _box_contacts(obstacles, box_index, p_B, axis, fly, idx, shape, r_S, tol, cull, found)
    if is_mesh.any():  # after the boxes: the minima so far bound the meshes' search
        mesh_index = np.flatnonzero(is_mesh)
        _mesh_contacts(obstacles, mesh_index, p_B, axis, fly, idx, shape, r_S, tol, found)
    check, clearance = _collision_verdict(t, obstacles, found, by_phase)
    return check, clearance, by_phase, found.stats


def _box_contacts(
    obstacles: list[Any],
    box_index: np.ndarray,
    p_B: np.ndarray,
    axis: np.ndarray,
    fly: np.ndarray,
    idx: np.ndarray,
    shape: _NearShape | None,
    r_S: float,
    tol: float,
    cull: bool,
    found: _Contacts,
) -> None:
    """The signed distances [m] to the box obstacles ``box_index``, into ``found``: of the
    sphere of radius ``r_S`` about the base at the flying samples ``fly`` (exact: the box's signed
    distance field minus ``r_S``) and of the real shape at the near samples ``idx`` (the smaller
    of the rotor disk's and the shape polyhedron's distance)."""
    box_list = [obstacles[i] for i in box_index]
    # Boxes listed more than once (same centre, size and yaw) are measured once, as their first
    # listing: equal distances, so the first in obstacle order is the one a tie names anyway.
    first = _first_listings(box_list) if cull else np.arange(len(box_list))
    rep = np.unique(first)  # the boxes measured, in obstacle order
    boxes = Boxes([box_list[i] for i in rep])
    where = box_index[rep]  # each measured box's index among the obstacles
    box_hit = np.zeros(len(boxes), dtype=bool)  # measured boxes in contact
    stats, row_hit = found.stats, found.row_hit
    if len(fly):  # sphere: exact, numpy
        p = p_B[fly]
        for k, j in candidate_pairs(p, p, p, r_S, boxes, cull):
            stats["candidates"] += len(k)
            d = sdf_pairs(p[k], boxes, j) - r_S
            found.minima["flying"].add(d, fly[k], where[j], "sphere")
            hit = d < -tol
            row_hit[fly[k[hit]]], box_hit[j[hit]] = True, True
    if shape is not None:
        _shape_box_contacts(boxes, where, axis, idx, shape, r_S, tol, cull, found, box_hit)
    # every listing of a box in contact
    found.hit_obstacle[box_index] = box_hit[np.searchsorted(rep, first)]


def _shape_box_contacts(
    boxes: Boxes,
    where: np.ndarray,
    axis: np.ndarray,
    idx: np.ndarray,
    shape: _NearShape,
    r_S: float,
    tol: float,
    cull: bool,
    found: _Contacts,
    box_hit: np.ndarray,
) -> None:
    """The real shape's signed distances [m] to the ``boxes`` (their indices among the obstacles
    ``where``) at the near samples ``idx``: the smaller of the rotor disk's (``disk_distances``)
    and the shape polyhedron's (``polyhedron_distances``), into ``found`` and ``box_hit``."""
    # ``best`` runs over the near samples only, so that the near-task minimum is exact too.
    best = math.inf
    P, V = shape.P, shape.V
    for k, j in candidate_pairs(P, shape.lo, shape.hi, 0.0, boxes, cull):
        found.stats["candidates"] += len(k)
        dd, best = disk_distances(P, axis, boxes, k, j, r_S, shape.ht, best, tol, found.stats)
        dp, best_p = polyhedron_distances(V, boxes, k, j, best, tol, found.stats, shape.W)
        best = min(best, best_p)
        d = np.minimum(dd, dp)
        found.minima["near_task"].add(
            d, idx[k], where[j], np.where(dd <= dp, "rotor disk", "shape polyhedron")
        )
        hit = d < -tol
        found.row_hit[idx[k[hit]]], box_hit[j[hit]] = True, True


def _mesh_contacts(
    obstacles: list[Any],
    mesh_index: np.ndarray,
    p_B: np.ndarray,
    axis: np.ndarray,
    fly: np.ndarray,
    idx: np.ndarray,
    shape: _NearShape | None,
    r_S: float,
    tol: float,
    found: _Contacts,
) -> None:
    """The signed distances [m] to the mesh obstacles ``mesh_index``, into ``found``, measured
    to the mesh itself with fcl (``sphere_distances``, ``shape_distances``), each search bounded
    by the phase's minimum so far."""
    mset = MeshSet([obstacles[i] for i in mesh_index])
    rotations = np.array([disk_rotation(n) for n in axis]) if len(idx) else None
    fl = found.minima["flying"]
    for jm, where_j in enumerate(mesh_index):
        if len(fly):
            k, d = sphere_distances(mset, jm, p_B[fly], r_S, fl.value, tol, found.stats)
            fl.add(d, fly[k], np.full(len(k), where_j), "sphere")
            found.row_hit[fly[k[d < -tol]]] = True
            found.hit_obstacle[where_j] |= bool((d < -tol).any())
        if shape is not None:
            assert rotations is not None  # computed when there are near samples
            _shape_mesh_contacts(mset, jm, where_j, axis, rotations, idx, shape, r_S, tol, found)


def _shape_mesh_contacts(
    mset: MeshSet,
    jm: int,
    where_j: int,
    axis: np.ndarray,
    rotations: np.ndarray,
    idx: np.ndarray,
    shape: _NearShape,
    r_S: float,
    tol: float,
    found: _Contacts,
) -> None:
    """The real shape's signed distances [m] to mesh ``jm`` of ``mset`` (obstacle ``where_j``) at
    the near samples ``idx`` (rotor disks posed by ``rotations``), into ``found``."""
    nt = found.minima["near_task"]
    k, dd, dp = shape_distances(
        mset,
        jm,
        shape.P,
        axis,
        shape.V,
        rotations,
        shape.lo,
        shape.hi,
        r_S,
        shape.ht,
        PRISM_FACES,
        nt.value,
        tol,
        found.stats,
    )
    d = np.minimum(dd, dp)
    model = np.where(dd <= dp, "rotor disk", "shape polyhedron")
    nt.add(d, idx[k], np.full(len(k), where_j), model)
    found.row_hit[idx[k[d < -tol]]] = True
    found.hit_obstacle[where_j] |= bool((d < -tol).any())


def _collision_verdict(
    t: np.ndarray,
    obstacles: list[Any],
    found: _Contacts,
    by_phase: dict[str, float | None],
) -> tuple[dict[str, Any], float | None]:
    """The collision check and ``min_clearance_m`` [m] from what was ``found``; fills ``by_phase``
    with each phase's least signed distance [m] (``None``: no pair of that phase measured). Fails
    when some sample is in contact (signed distance below ``-tol``), naming the deepest."""
    minima = found.minima
    for name, mn in minima.items():
        if mn.k >= 0:
            by_phase[name] = mn.value
    worst_min = min(minima.values(), key=lambda mn: (mn.value, mn.k, mn.j))
    worst, k_min, j_min, model = worst_min.value, worst_min.k, worst_min.j, worst_min.model
    names = [o.name for o in obstacles]
    phases = "; by phase: " + ", ".join(
        f"{name} {'-' if v is None else f'{v:.4f} m'}" for name, v in by_phase.items()
    )
    queries = f"; {found.stats['fcl_queries']} fcl distance queries"
    if k_min < 0:  # every obstacle beyond every horizon: a mesh far from every sample
        return _check(True, None, None, f"free: no obstacle near the robot{phases}{queries}"), None
    if not found.row_hit.any():
        detail = (
            f"free: min clearance {worst:.4f} m to '{names[j_min]}' ({model}) "
            f"at t = {t[k_min]:.3f} s{phases}{queries}"
        )
        return _check(True, worst, t[k_min], detail), worst
    hit_names = [names[i] for i in np.flatnonzero(found.hit_obstacle)]
    rows = np.flatnonzero(found.row_hit)
    detail = (
        f"collision with '{names[j_min]}' ({model}): depth {-worst:.4f} m at t = {t[k_min]:.3f} s; "
        f"{len(rows)} colliding samples from t = {t[rows[0]]:.3f} s to {t[rows[-1]]:.3f} s; "
        f"obstacles hit: {', '.join(hit_names)}{phases}{queries}"
    )
    return _check(False, worst, t[k_min], detail), worst


# ------------------------------------------------------------------ the plan's own statements
def bezier_evaluate(
    knots: np.ndarray,
    control_points: np.ndarray,
    t: np.ndarray,
    orders: Sequence[int] = (0,),
) -> list[np.ndarray]:
    """The piecewise Bezier curve of ``knots`` (K+1,) [s] and ``control_points`` (K, n+1, 3) [m],
    and its time derivatives of the given ``orders``, at the increasing times ``t`` (m,) [s]
    (clamped to its span): each (m, 3). Segment ``k`` is ``sum_i c_{k,i} B_{i,n}(tau)``,
    ``tau = (t - t_k) / s_k``, ``B_{i,n}(tau) = C(n, i) tau^i (1 - tau)^(n-i)``; in powers of tau
    its coefficients are ``a_j = sum_{i <= j} C(n, j) C(j, i) (-1)^(j-i) c_i`` (Horner's scheme
    evaluates them), and a time derivative of order ``r`` is the tau-derivative over ``s_k^r``.
    Written out again here: the verifier shares no code with the planner's Bezier toolkit.

    Computed axis-major, (3, m), so that each step of Horner's scheme is one pass over m numbers
    (an (m, 3) array times tau (m, 1) loops over rows of 3); the same operations, so the same bits.
    """
    knots = np.asarray(knots, float)
    ctrl = np.asarray(control_points, float)
    t = np.atleast_1d(np.asarray(t, float))
    n = ctrl.shape[1] - 1
    s = np.diff(knots)
    power = np.einsum("ji,kic->kjc", _power_basis(n), ctrl)  # (K, n+1, 3): coefficients of tau^j
    seg = np.clip(np.searchsorted(knots, t, side="right") - 1, 0, len(s) - 1)
    spread = _spreader(seg, len(s))
    tau = np.clip((t - spread(knots[:-1])) / spread(s), 0.0, 1.0)
    outs = []
    for r in orders:
        if r > n:
            outs.append(np.zeros((len(t), 3)))
            continue
        falling = np.array([math.perm(j, r) for j in range(r, n + 1)], float)
        coef = power[:, r:] * falling[None, :, None] / (s**r)[:, None, None]  # (K, n-r+1, 3)
        per_sample = spread(np.ascontiguousarray(coef.transpose(1, 2, 0)))  # (n-r+1, 3, m)
        acc = per_sample[-1].copy()
        for j in range(n - r - 1, -1, -1):
            acc *= tau
            acc += per_sample[j]
        outs.append(np.ascontiguousarray(acc.T))
    return outs


_POWER_BASES: dict[int, np.ndarray] = {}
"""``_power_basis`` of each degree asked for (read-only)."""


def _power_basis(n: int) -> np.ndarray:
    """``M`` (n+1, n+1): the power coefficients ``a = M c`` of a degree-``n`` Bezier curve of
    control points ``c``, ``M[j, i] = C(n, j) C(j, i) (-1)^(j-i)`` for ``i <= j``. Read-only,
    made once per degree."""
    if n in _POWER_BASES:
        return _POWER_BASES[n]
    M = np.array(
        [
            [
                math.comb(n, j) * math.comb(j, i) * (-1) ** (j - i) if i <= j else 0
                for i in range(n + 1)
            ]
            for j in range(n + 1)
        ],
        float,
    )
    M.setflags(write=False)
    _POWER_BASES[n] = M
    return M


def _spreader(seg: np.ndarray, k: int) -> Callable[[np.ndarray], np.ndarray]:
    """``x -> x[..., seg]``: per-segment values (..., k) spread to the samples of the segments
    ``seg`` (m,). For times in order (``seg`` not decreasing) each segment's value is repeated over
    its run of samples (a copy, cheaper than gathering); otherwise gathered."""
    if len(seg) < 2 or bool((seg[1:] >= seg[:-1]).all()):
        counts = np.bincount(seg, minlength=k)
        return lambda x: np.repeat(x, counts, axis=-1)
    return lambda x: np.take(x, seg, axis=-1)


def _curve_arrays(curve: Any) -> tuple[np.ndarray, np.ndarray] | str:
    """``(knots, control_points)`` of a stated base curve (an object with ``knots`` and ``ctrl`` or
    ``control_points``, or such a mapping), or what is wrong with it."""
    get = (
        curve.get
        if isinstance(curve, dict)
        else lambda key, default=None: getattr(curve, key, default)
    )
    knots, ctrl = get("knots"), get("control_points", get("ctrl"))
    if knots is None or ctrl is None:
        return "the plan states no base trajectory (knots and control points)"
    try:
        knots, ctrl = np.asarray(knots, float), np.asarray(ctrl, float)
    except (TypeError, ValueError):
        return "the base trajectory's knots or control points are not arrays of numbers"
    if (
        knots.ndim != 1
        or len(knots) < 2
        or ctrl.ndim != 3
        or ctrl.shape[0] != len(knots) - 1
        or ctrl.shape[1] < 1
        or ctrl.shape[2] != 3
    ):
        return (
            f"the base trajectory has {knots.shape} knots and {ctrl.shape} control points "
            "(want K+1 knots and K x (n+1) x 3 control points)"
        )
    if not (np.isfinite(knots).all() and np.isfinite(ctrl).all()):
        return "the base trajectory's knots or control points are not all finite"
    if (np.diff(knots) <= 0.0).any():
        return "the base trajectory's knots do not increase"
    return knots, ctrl


def _base_trajectory(
    t: np.ndarray, p_B: np.ndarray, curve: Any
) -> tuple[dict[str, Any], tuple[np.ndarray, ...] | None]:
    """The ``base_trajectory`` check and, when the curve is sound, the curve resampled at the
    sample times, the midpoints between them and its knots: ``(t, position, velocity,
    acceleration)``."""
    if curve is None:
        return _check(
            True,
            None,
            None,
            "no base trajectory given: the samples are checked against their own differences only",
        ), None
    parsed = _curve_arrays(curve)
    if isinstance(parsed, str):
        return _check(False, None, None, parsed), None
    knots, ctrl = parsed
    t_f = np.union1d(np.concatenate([t, 0.5 * (t[1:] + t[:-1])]), knots)
    fine = (t_f, *bezier_evaluate(knots, ctrl, t_f, (0, 1, 2)))
    at_samples = fine[1][np.searchsorted(t_f, t)]
    err = np.sqrt(_sum3((at_samples - p_B) ** 2))
    k = int(np.argmax(err))
    span_ok = abs(t[0] - knots[0]) <= TIME_TOL and abs(t[-1] - knots[-1]) <= TIME_TOL
    n_bad = int((err > TRAJECTORY_TOL).sum())
    detail = (
        f"{len(knots) - 1} segments of degree {ctrl.shape[1] - 1}: "
        f"max distance of a base sample from the "
        f"curve {err[k]:.3g} m at t = {t[k]:.3f} s (tolerance {TRAJECTORY_TOL:g} m)"
    )
    if n_bad:
        detail += f"; {n_bad} samples off the curve"
    if not span_ok:
        detail += (
            f"; the samples span [{t[0]:.6g}, {t[-1]:.6g}] s, "
            f"the curve [{knots[0]:.6g}, {knots[-1]:.6g}] s"
        )
    return _check(n_bad == 0 and span_ok, err[k] - TRAJECTORY_TOL, t[k], detail), fine


def _stencils(t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Samples ``k`` and neighbours ``L < k < R`` for differences: the nearest samples at least
    ``MIN_STENCIL_STEP`` before and after (so that a short last step, or a finer sampling, does
    not magnify the rounding of the positions); samples without both are left out."""
    if len(t) < 3 or (np.diff(t) <= 0.0).any():
        return (np.zeros(0, int),) * 3
    L = np.searchsorted(t, t - MIN_STENCIL_STEP, side="right") - 1
    R = np.searchsorted(t, t + MIN_STENCIL_STEP, side="left")
    k = np.flatnonzero((L >= 0) & (R <= len(t) - 1))
    return k, L[k], R[k]


def _differences(
    t: np.ndarray,
    p: np.ndarray,
    k: np.ndarray,
    L: np.ndarray,
    R: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """From the positions ``p`` (m, 3) alone, at the samples ``k``: the derivative of the parabola
    through the samples ``L, k, R`` (second order), the mean velocity ``(p_R - p_L) / (t_R - t_L)``
    and the second divided difference ``2 p[t_L, t_k, t_R]``, each (len(k), 3). The last two are
    the velocity and the acceleration of any twice differentiable curve through the samples
    somewhere in ``[t_L, t_R]`` (mean value theorem, per axis): their maxima never exceed the
    curve's."""
    # Axis-major, (3, m): each operation is one pass over the samples (an (m, 3) array against
    # steps (m, 1) loops over rows of 3); the same operations, so the same bits.
    q = np.ascontiguousarray(p.T)
    if (
        len(k) == len(t) - 2 > 0 and (L == k - 1).all() and (R == k + 1).all()
    ):  # (then k is 1 .. m-2)
        steps = np.diff(t)  # the usual stencils: slices, no copies
        dp = np.diff(q, axis=1) / steps
        h1, h2, left, right = steps[:-1], steps[1:], dp[:, :-1], dp[:, 1:]
        span = h1 + h2
        return _rows(
            (h2 * left + h1 * right) / span,
            (q[:, 2:] - q[:, :-2]) / span,
            2.0 * (right - left) / span,
        )
    h1, h2 = t[k] - t[L], t[R] - t[k]
    qk, qL, qR = (np.take(q, i, axis=1) for i in (k, L, R))
    left, right = (qk - qL) / h1, (qR - qk) / h2
    return _rows(
        (h2 * left + h1 * right) / (h1 + h2),
        (qR - qL) / (h1 + h2),
        2.0 * (right - left) / (h1 + h2),
    )


def _rows(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Axis-major arrays (3, k) back as the (k, 3) C-ordered arrays the checks read."""
    return np.ascontiguousarray(a.T), np.ascontiguousarray(b.T), np.ascontiguousarray(c.T)


def _derivative_agreement(
    t: np.ndarray,
    k: np.ndarray,
    v_fd: np.ndarray,
    a_fd: np.ndarray,
    v: np.ndarray,
    a: np.ndarray,
    body: str,
) -> dict[str, Any]:
    if len(t) >= 2 and (np.diff(t) <= 0.0).any():
        return _check(False, None, None, "the sample times do not increase: no differences")
    if not len(k):
        return _check(True, None, None, f"{len(t)} samples: too few for differences")
    ev = np.sqrt(_sum3((v[k] - v_fd) ** 2))
    ea = np.sqrt(_sum3((a[k] - a_fd) ** 2))
    ratio = np.maximum(ev / VELOCITY_AGREEMENT_TOL, ea / ACCELERATION_AGREEMENT_TOL)
    i, iv, ia = int(np.argmax(ratio)), int(np.argmax(ev)), int(np.argmax(ea))
    n_bad = int((ratio > 1.0).sum())
    detail = (
        f"stated {body} velocity against the positions' derivative: max {ev[iv]:.3g} m/s off at "
        f"t = {t[k[iv]]:.3f} s (tolerance {VELOCITY_AGREEMENT_TOL:g}); "
        f"acceleration against their second "
        f"derivative: max {ea[ia]:.3g} m/s^2 off at t = {t[k[ia]]:.3f} s (tolerance "
        f"{ACCELERATION_AGREEMENT_TOL:g})"
    )
    if n_bad:
        detail += (
            f"; {n_bad} samples disagree, first at t = {t[k[int(np.argmax(ratio > 1.0))]]:.3f} s"
        )
    return _check(n_bad == 0, ratio[i] - 1.0, t[k[i]], detail)


def _limits(
    sources: Sequence[tuple[str, np.ndarray, np.ndarray, float]],
    limit: float,
    what: str,
    unit: str,
    scope: str,
) -> dict[str, Any]:
    """Per axis ``|value| <= limit + allowance`` for each source ``(label, times (k,),
    values (k, 3), allowance)``: the stated samples, the values derived from the positions, the
    plan's curve. worst = the largest ``|component| - limit``."""
    worst, at_t, where, counts = -math.inf, None, "", []
    for label, times, values, allowance in sources:
        if not len(values):
            continue
        mag = np.abs(values)
        k, axis = np.unravel_index(int(np.argmax(mag)), mag.shape)
        n_bad = int(_any3(mag > limit + allowance).sum())
        if n_bad:
            counts.append(f"{n_bad} {label}")
        if mag[k, axis] - limit > worst:
            worst, at_t = float(mag[k, axis] - limit), float(times[k])
            where = (
                f"max |{what}_{'xyz'[axis]}| = {mag[k, axis]:.4g} {unit} "
                f"at t = {times[k]:.3f} s ({label})"
            )
    if at_t is None:
        return _check(True, -limit, None, f"no {scope} samples")
    detail = f"{where}; limit {limit:g} {unit}" + (
        f"; over the limit: {', '.join(counts)}" if counts else ""
    )
    return _check(not counts, worst, at_t, detail)


def _start_end(
    t: np.ndarray, p_B: np.ndarray, v_B: np.ndarray, a_B: np.ndarray, scene: Scene
) -> dict[str, Any]:
    items: list[tuple[float, float, str]] = []  # (error / tolerance, time, what)
    for name, i, j, target in (
        ("start", 0, 1, scene.start),
        ("end", len(t) - 1, len(t) - 2, scene.end),
    ):
        while 0 < j < len(t) - 1 and abs(t[j] - t[i]) < MIN_STENCIL_STEP:  # over a short last step
            j += 1 if j > i else -1
        dist = float(np.linalg.norm(p_B[i] - np.asarray(target, float)))
        items += [
            (dist / REST_POSITION_TOL, t[i], f"the base {dist:.3g} m from the scene's {name}"),
            (
                float(np.linalg.norm(v_B[i])) / REST_SPEED_TOL,
                t[i],
                f"speed {np.linalg.norm(v_B[i]):.3g} m/s at the {name}",
            ),
            (
                float(np.linalg.norm(a_B[i])) / REST_ACCELERATION_TOL,
                t[i],
                f"acceleration {np.linalg.norm(a_B[i]):.3g} m/s^2 at the {name}",
            ),
        ]
        if 0 <= j < len(t) and j != i and t[j] != t[i]:
            speed = float(np.linalg.norm(p_B[j] - p_B[i]) / abs(t[j] - t[i]))
            items.append(
                (
                    speed / REST_SPEED_TOL,
                    t[i],
                    f"speed {speed:.3g} m/s from the positions at the {name}",
                )
            )
    items = [(r if math.isfinite(r) else math.inf, tk, what) for r, tk, what in items]
    worst = max(items, key=lambda x: x[0])
    bad = [what for r, _, what in items if r > 1.0]
    detail = (
        f"at rest at the scene's start and end "
        f"(tolerances {REST_POSITION_TOL:g} m, {REST_SPEED_TOL:g} m/s, "
        f"{REST_ACCELERATION_TOL:g} m/s^2): " + ("; ".join(bad) if bad else f"worst {worst[2]}")
    )
    return _check(not bad, worst[0] - 1.0, worst[1], detail)


_Problem = tuple[float | None, str]
"""A problem of the ``tasks`` check: its time [s] (``None``: none in particular) and what it is."""


def _tasks(
    t: np.ndarray,
    p_B: np.ndarray,
    phase: tuple[str, ...],
    manipulations: Sequence[Any],
    scene: Scene,
    params: Params,
) -> dict[str, Any]:
    """The check ``tasks`` (module docstring): one manipulation per task, in order, of its kind
    and at its position (``_task_identity``), its times in order, long enough to grip and within
    the samples (``_task_times``), its near-task window near the grasp (``_task_reach``), and no
    sample labelled near a task outside every window (``_unwindowed_labels``)."""
    tasks = list(scene.tasks)
    problems: list[_Problem] = []
    if len(manipulations) != len(tasks):
        problems.append((None, f"{len(manipulations)} manipulations for {len(tasks)} tasks"))
    reach = params.hover_distance_max + math.sqrt(3.0) * params.approach_tube_halfwidth
    windows: list[tuple[float, float]] = []
    previous = -math.inf
    for i, m in enumerate(manipulations):
        times: dict[str, Any] = {
            name: getattr(m, name, None) for name in ("t_B", "t_G", "t_grip", "t_retracted")
        }
        if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in times.values()):
            problems.append((None, f"manipulation {i}: its times are not all finite numbers"))
            continue
        t_B, t_G, t_grip, t_ret = (float(v) for v in times.values())
        problems += _task_identity(i, m, tasks[i] if i < len(tasks) else None, t_B, t_G)
        problems += _task_times(i, t, (t_B, t_G, t_grip, t_ret), previous, params)
        previous = t_ret
        lo, hi = _near_task_window(m)
        windows.append((lo, hi))
        problems += _task_reach(i, t, p_B, _window(t, lo, hi), t_G, reach, params)
    problems += _unwindowed_labels(t, phase, windows)
    if not problems:
        return _check(
            True,
            0.0,
            None,
            f"{len(tasks)} tasks, one manipulation each, in order, at the task's position",
        )
    at = next((tp for tp, _ in problems if tp is not None), None)
    return _check(
        False,
        float(len(problems)),
        at,
        "; ".join(what for _, what in problems[:4])
        + (f"; and {len(problems) - 4} more" if len(problems) > 4 else ""),
    )


def _task_identity(i: int, m: Any, task: Any, t_B: float, t_G: float) -> list[_Problem]:
    """Manipulation ``i`` is for task ``i``, of the scene ``task``'s kind and within
    ``TASK_POSITION_TOL`` [m] of its position (``task`` ``None``: a manipulation too many)."""
    problems: list[_Problem] = []
    if m.index != i:
        problems.append((t_B, f"manipulation {i} is for task {m.index} (one per task, in order)"))
    if task is not None:
        if m.kind != task.kind:
            problems.append((t_B, f"manipulation {i} is a {m.kind}, task {i} a {task.kind}"))
        dist = float(
            np.linalg.norm(np.asarray(m.position, float) - np.asarray(task.position, float))
        )
        if not dist <= TASK_POSITION_TOL:
            problems.append((t_G, f"manipulation {i} is {dist:.3g} m from its task's position"))
    return problems


def _task_times(
    i: int,
    t: np.ndarray,
    times: tuple[float, float, float, float],
    previous: float,
    params: Params,
) -> list[_Problem]:
    """Manipulation ``i``'s ``(t_B, t_G, t_grip, t_retracted)`` [s]: in order after the previous
    manipulation's ``t_retracted`` (``previous``), ``t_grip`` at least the gripper's, within the
    sample times ``t`` (all within ``TIME_TOL``)."""
    t_B, t_G, t_grip, t_ret = times
    problems: list[_Problem] = []
    if not (previous - TIME_TOL <= t_B <= t_G + TIME_TOL and t_G + t_grip <= t_ret + TIME_TOL):
        problems.append(
            (
                t_B,
                f"manipulation {i}: its times are out of order (t_B {t_B:.3f}, t_G {t_G:.3f}, "
                f"t_grip {t_grip:.3f}, t_retracted {t_ret:.3f} s, the last one before "
                f"{previous:.3f} s)",
            )
        )
    if t_grip < params.t_grip - TIME_TOL:
        problems.append(
            (
                t_G,
                f"manipulation {i} grips for {t_grip:.3f} s, the gripper needs {params.t_grip:g} s",
            )
        )
    if t_B < t[0] - TIME_TOL or t_ret > t[-1] + TIME_TOL:
        problems.append((t_B, f"manipulation {i} lies outside the samples"))
    return problems


def _task_reach(
    i: int,
    t: np.ndarray,
    p_B: np.ndarray,
    near: np.ndarray,
    t_G: float,
    reach: float,
    params: Params,
) -> list[_Problem]:
    """Manipulation ``i``'s near-task samples ``near`` (m,) keep the base within ``reach`` [m]
    of its grasp position (the base at the first sample from ``t_G``)."""
    k_G = int(np.searchsorted(t, t_G - TIME_TOL))
    if not near.any() or k_G >= len(t):
        return []
    dist = _norm3(p_B[near] - p_B[k_G])
    j = int(np.argmax(dist))
    if dist[j] <= reach:
        return []
    return [
        (
            float(t[near][j]),
            f"manipulation {i}: its near-task window reaches {dist[j]:.3f} m "
            f"from the grasp position "
            f"(hover_distance_max {params.hover_distance_max:g} m)",
        )
    ]


def _unwindowed_labels(
    t: np.ndarray, phase: tuple[str, ...], windows: list[tuple[float, float]]
) -> list[_Problem]:
    """No sample labelled with a manipulation or near-task phase lies outside every manipulation's
    near-task window (``windows``, [s])."""
    if len(phase) != len(t):
        return []
    labelled = _label_flags(phase)[1]
    for lo, hi in windows:
        labelled &= ~_window(t, lo, hi)
    if not labelled.any():
        return []
    k = int(np.argmax(labelled))
    return [
        (
            float(t[k]),
            f"{int(labelled.sum())} samples labelled '{phase[k]}' outside every "
            f"manipulation's window, first at t = {t[k]:.3f} s",
        )
    ]


def _grip_base_at_rest(
    t: np.ndarray,
    v_B: np.ndarray,
    k: np.ndarray,
    L: np.ndarray,
    R: np.ndarray,
    v_mean: np.ndarray,
    fine: tuple[np.ndarray, ...] | None,
    manipulations: Sequence[Any],
) -> dict[str, Any]:
    """The base's speed over each grip window: stated, the mean over each stencil ``L, k, R``
    inside the window (from the positions) and the curve's, within ``REST_SPEED_TOL``."""
    worst, at_t, where, n_bad = -math.inf, None, "", 0
    t_k = t[k]
    sources = [("stated", t, v_B, t, t), ("from the positions", t_k, v_mean, t[L], t[R])]
    if fine is not None:
        sources.append(("curve", fine[0], fine[2], fine[0], fine[0]))
    for m in manipulations:
        lo, hi = m.t_G, m.t_G + m.t_grip
        for label, times, v, first, last in sources:
            sel = np.flatnonzero(_window(first, lo, hi) & _window(last, lo, hi))
            if not len(sel):
                continue
            speed = np.sqrt(_sum3(v[sel] ** 2))
            j = int(np.argmax(speed))
            n_bad += int((speed > REST_SPEED_TOL).sum())
            if speed[j] - REST_SPEED_TOL > worst:
                worst, at_t = float(speed[j] - REST_SPEED_TOL), float(times[sel[j]])
                where = f"task {m.index}: base speed {speed[j]:.3g} m/s ({label})"
    if at_t is None:
        return _check(True, None, None, "no samples in a grip window")
    detail = f"{where} at t = {at_t:.3f} s (limit {REST_SPEED_TOL:g} m/s)" + (
        f"; {n_bad} values over" if n_bad else ""
    )
    return _check(n_bad == 0, worst, at_t, detail)


def _wrap(angle: np.ndarray) -> np.ndarray:
    return (np.asarray(angle, float) + math.pi) % (2.0 * math.pi) - math.pi


def _yaw(
    t: np.ndarray, yaw_B: np.ndarray, manipulations: Sequence[Any], scene: Scene
) -> dict[str, Any]:
    tasks = list(scene.tasks)
    worst, at_t, where, bad = -math.inf, None, "", []
    for i, m in enumerate(manipulations):
        sel = _window(t, *_near_task_window(m))
        if sel.any():
            dev = np.abs(_wrap(yaw_B[sel] - m.yaw))
            j = int(np.argmax(dev))
            if dev[j] - YAW_TOL > worst:
                worst, at_t = float(dev[j] - YAW_TOL), float(t[sel][j])
                where = (
                    f"task {m.index}: the base's yaw {math.degrees(dev[j]):.3g} deg "
                    f"off the manipulation's"
                )
            if dev[j] > YAW_TOL:
                bad.append(
                    f"task {m.index}: {int((dev > YAW_TOL).sum())} samples "
                    f"off the manipulation's yaw"
                )
        index = int(m.index) if isinstance(m.index, (int, np.integer)) else -1
        task = tasks[index] if 0 <= index < len(tasks) else None
        if task is not None:
            dev = abs(float(_wrap(m.yaw - task.yaw)))
            if dev - task.yaw_tolerance > worst:
                worst, at_t = dev - task.yaw_tolerance, m.t_B
                where = (
                    f"task {m.index}: the manipulation's yaw {math.degrees(dev):.3g} deg "
                    f"off the task's "
                    f"(tolerance {task.yaw_tolerance_deg:g} deg)"
                )
            if dev > task.yaw_tolerance + 1e-9:
                bad.append(f"task {m.index}: yaw outside the task's tolerance")
    if at_t is None:
        return _check(True, None, None, "no manipulations")
    detail = (
        f"worst {where} at t = {at_t:.3f} s "
        f"(the samples within {math.degrees(YAW_TOL):.2g} deg of it near "
        "the task)" + (f"; {'; '.join(bad)}" if bad else "")
    )
    return _check(not bad, math.degrees(worst), at_t, detail)


def _tilt(
    sources: Sequence[tuple[str, np.ndarray, np.ndarray, float]],
    bound: float,
    gravity: float,
) -> dict[str, Any]:
    """The tilt ``acos(r3 . e3)`` of the flatness attitude, ``r3 = (a + g e3) / ||a + g e3||``, for
    each source ``(label, times, accelerations, allowance [rad])``, within ``bound`` [rad]."""
    worst, at_t, where, counts = -math.inf, None, "", []
    for label, times, a, allowance in sources:
        if not len(a):
            continue
        tilt = np.arctan2(np.hypot(a[:, 0], a[:, 1]), a[:, 2] + gravity)
        j = int(np.argmax(tilt))
        n_bad = int((tilt > bound + allowance).sum())
        if n_bad:
            counts.append(f"{n_bad} {label}")
        if tilt[j] - bound > worst:
            worst, at_t = float(tilt[j] - bound), float(times[j])
            where = f"max tilt {math.degrees(tilt[j]):.3f} deg at t = {times[j]:.3f} s ({label})"
    if at_t is None:
        return _check(True, None, None, "no samples while the arm works")
    detail = (
        f"{where} while the arm works; "
        f"bound {math.degrees(bound):g} deg (tilt_max_deg, the revised "
        "workspace's)" + (f"; over it: {', '.join(counts)}" if counts else "")
    )
    return _check(not counts, math.degrees(worst), at_t, detail)


def top_point(w_min: np.ndarray, w_max: np.ndarray) -> np.ndarray:
    """The retracted end-effector point ``p_top`` (3,) [m] in the yaw frame, from the revised
    workspace ``[w_min, w_max]``: its centre in x and y, ``TOP_POINT_DROP`` below its top."""
    w_min, w_max = np.asarray(w_min, float), np.asarray(w_max, float)
    return np.array(
        [0.5 * (w_min[0] + w_max[0]), 0.5 * (w_min[1] + w_max[1]), w_max[2] - TOP_POINT_DROP]
    )


def _yaw_frame_points(yaw: np.ndarray, p: np.ndarray) -> np.ndarray:
    """``R_psi p`` (m, 3) for yaws (m,) [rad] and one point ``p`` (3,)."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.stack([c * p[0] - s * p[1], s * p[0] + c * p[1], np.full_like(yaw, p[2])], axis=1)


def _arm_retracted(
    t: np.ndarray,
    p_B: np.ndarray,
    p_E: np.ndarray,
    yaw_B: np.ndarray,
    free: np.ndarray,
    p_top: np.ndarray,
) -> dict[str, Any]:
    if not free.any():
        return _check(True, None, None, "the arm works at every sample")
    err = np.sqrt(_sum3((p_E[free] - p_B[free] - _yaw_frame_points(yaw_B[free], p_top)) ** 2))
    j = int(np.argmax(err))
    n_bad = int((err > RETRACTED_TOL).sum())
    tj = float(t[free][j])
    detail = (
        f"max distance of the end-effector from p_B + R_psi p_top {err[j]:.3g} m at t = {tj:.3f} s "
        f"(p_top {np.round(p_top, 4).tolist()} m, tolerance {RETRACTED_TOL:g} m)"
        + (f"; {n_bad} samples away from it" if n_bad else "")
    )
    return _check(n_bad == 0, err[j] - RETRACTED_TOL, tj, detail)


def _gripper_in_sphere(
    t: np.ndarray,
    p_B: np.ndarray,
    p_E: np.ndarray,
    yaw_B: np.ndarray,
    free: np.ndarray,
    r_S: float,
    l_C: float,
    tol: float,
) -> dict[str, Any]:
    if not free.any():
        return _check(True, None, None, "the arm works at every sample")
    # The open gripper's vertices about the base: d + l_C R_psi [cos phi_i, sin phi_i, -1],
    # d = p_E - p_B; their squared distance is
    # |d|^2 + 2 l_C^2 + 2 l_C (u . [cos phi_i, sin phi_i] - d_z), u = R_psi^T d.
    d = p_E[free] - p_B[free]
    c, s = np.cos(yaw_B[free]), np.sin(yaw_B[free])
    ux, uy = c * d[:, 0] + s * d[:, 1], c * d[:, 1] - s * d[:, 0]
    cos_phi, sin_phi = np.cos(PHI), np.sin(PHI)
    along = _max3(ux[:, None] * cos_phi + uy[:, None] * sin_phi)
    reach = np.sqrt(np.maximum(_sum3(d * d) + 2.0 * l_C * l_C + 2.0 * l_C * (along - d[:, 2]), 0.0))
    j = int(np.argmax(reach))
    n_bad = int((reach > r_S + tol).sum())
    tj = float(t[free][j])
    detail = (
        f"the open gripper reaches {reach[j]:.4f} m from the base at t = {tj:.3f} s "
        f"(the flying sphere: "
        f"{r_S:g} m)" + (f"; {n_bad} samples outside the sphere" if n_bad else "")
    )
    return _check(n_bad == 0, reach[j] - r_S, tj, detail)


# ------------------------------------------------------------------------------ verify
def verify(
    scene: Scene,
    params: Params,
    w_min: np.ndarray | Sequence[float],
    w_max: np.ndarray | Sequence[float],
    samples: Any,
    manipulations: Sequence[Any],
    corridor: Sequence[Any],
    arm: DeltaArm = DEFAULT_ARM,
    tol: float = 1e-6,
    base_trajectory: Any = None,
) -> dict[str, Any]:
    """Check the sampled plan against every requirement; see the module docstring for each check.

    ``scene``: a ``planner_core.scene.Scene`` (its start, end, tasks and obstacles); ``params``: a
    ``planner_core.params.Params`` (the limits); ``w_min``, ``w_max`` (3,): the revised workspace in
    the yaw-aligned body frame [m]; ``samples``: ``t`` (m,) [s], ``base_position``,
    ``base_velocity``, ``base_acceleration`` (m, 3), ``base_yaw`` (m,) [rad], ``ee_position``,
    ``ee_velocity``, ``ee_acceleration`` (m, 3) or ``None``, ``phase`` (m strings, or empty);
    ``manipulations``: objects with ``index``, ``kind``, ``position`` (3,), ``yaw`` [rad], ``t_B``,
    ``t_G``, ``t_grip``, ``t_retracted`` [s] and optionally ``t_approach``, ``t_depart``,
    ``t_cone_reach``, ``t_cone_retract`` [s] (missing or ``None``: see the checks); ``corridor``:
    spans with ``A`` (r, 3), ``b`` (r,), ``t_start``, ``t_end`` [s], ``kind``; ``base_trajectory``:
    the plan's own base curve, an object with ``knots`` (K+1,) [s] and ``ctrl`` (K, n+1, 3) [m] (a
    ``PiecewiseBezier``) or a mapping with ``knots`` and ``control_points`` (the plan file's), or
    ``None`` (not given: the check ``base_trajectory`` passes, saying so). ``tol`` is the tolerance
    of the limit, workspace, corridor, cone, sphere and collision checks.

    The steps: the sample arrays are read (``_SampleArrays``; a wrong shape raises ``ValueError``);
    without samples, or with a non-finite sample time, every check fails; otherwise what the checks
    share is derived once (``_Context``), each check of ``_CHECKS`` runs in turn and the collision
    check (``_check_collision``) last.

    Returns ``{"ok", "checks": {name: {"ok", "worst", "at_t", "detail"}}, "min_clearance_m",
    "min_clearance_by_phase": {"flying", "near_task"}}``, JSON-safe; ``ok`` is the conjunction of
    the checks' ``ok``.
    """
    t = np.asarray(samples.t, float).reshape(-1)
    if len(t) and not np.isfinite(t).all():
        return _report(_all_fail("the sample times are not all finite"), None, None)
    arrays = _SampleArrays(t, samples)
    manipulations = list(manipulations)
    corridor = list(corridor)
    if len(t) == 0:
        return _report(_all_fail("the plan has no samples"), None, None)
    inputs = (scene, params, w_min, w_max, arrays, samples, manipulations, corridor)
    c = _Context(*inputs, arm, tol, base_trajectory)
    checks = {name: step(c) for name, step in _CHECKS}
    checks["collision"], clearance, by_phase = _check_collision(c)
    return _report(checks, clearance, by_phase)


def _all_fail(detail: str) -> dict[str, dict[str, Any]]:
    """Every check failed, for the same reason (a plan the checks cannot read at all)."""
    return {name: _check(False, None, None, detail) for name in CHECK_NAMES}


class _SampleArrays:
    """The plan's samples as float arrays of checked shapes (``ValueError`` otherwise): ``t`` (m,)
    [s]; ``p_B``, ``v_B``, ``a_B`` (m, 3) [m, m/s, m/s^2]; ``yaw_B`` (m,) [rad]; ``ee``: the
    end-effector's ``(p_E, v_E, a_E)`` (m, 3) each, or ``None`` when the plan has none."""

    def __init__(self, t: np.ndarray, samples: Any) -> None:
        m = len(t)
        self.t = t
        self.p_B = _array(samples.base_position, (3,), "base_position", m)
        self.v_B = _array(samples.base_velocity, (3,), "base_velocity", m)
        self.a_B = _array(samples.base_acceleration, (3,), "base_acceleration", m)
        self.yaw_B = _array(samples.base_yaw, (), "base_yaw", m)
        self.ee: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        if getattr(samples, "ee_position", None) is not None:
            self.ee = (
                _array(samples.ee_position, (3,), "ee_position", m),
                _array(samples.ee_velocity, (3,), "ee_velocity", m),
                _array(samples.ee_acceleration, (3,), "ee_acceleration", m),
            )


class _Context(_SampleArrays):
    """What the checks share, derived once from a plan with m >= 1 samples of finite times.

    Besides the inputs and the arrays of ``_SampleArrays``: ``phase`` (the labels, or empty);
    the masks (m,) ``manip`` (the arm moves), ``arm_t`` (inside some ``[t_B, t_retracted]``, by
    time only) and ``near`` (the real shape counts), with ``yaw_near`` (m,) [rad] the yaw of the
    shape there; ``nonfinite`` (see ``_nonfinite_samples``); the base curve's check and its
    resampling ``fine`` (``_base_trajectory``); the difference stencils ``k``, ``L``, ``R`` and
    the derivatives from the positions, ``vB_fd``, ``vB_mean``, ``aB_fd`` and (with end-effector
    samples) ``vE_fd``, ``vE_mean``, ``aE_fd`` (see ``_differences``).
    """

    def __init__(
        self,
        scene: Scene,
        params: Params,
        w_min: np.ndarray | Sequence[float],
        w_max: np.ndarray | Sequence[float],
        arrays: _SampleArrays,
        samples: Any,
        manipulations: list[Any],
        corridor: list[Any],
        arm: DeltaArm,
        tol: float,
        base_trajectory: Any,
    ) -> None:
        self.t, self.p_B, self.v_B, self.a_B = arrays.t, arrays.p_B, arrays.v_B, arrays.a_B
        self.yaw_B, self.ee = arrays.yaw_B, arrays.ee
        self.m = len(self.t)
        self.scene, self.params, self.arm, self.tol = scene, params, arm, tol
        self.manipulations, self.corridor = manipulations, corridor
        self.w_min = np.asarray(w_min, float)
        self.w_max = np.asarray(w_max, float)
        self.phase = tuple(getattr(samples, "phase", ()) or ())
        self.manip, self.near, self.arm_t, self.yaw_near = _sample_masks(
            self.t, self.yaw_B, self.phase, manipulations
        )
        # A non-finite input fails every check that reads it (NaN would pass a comparison
        # silently); when every input is finite (as it should be) none needs looking at again.
        every = (self.p_B, self.v_B, self.a_B, self.yaw_B, self.yaw_near) + (self.ee or ())
        self.nonfinite: Callable[..., dict[str, Any] | None] = (
            _nonfinite_samples if not all(np.isfinite(a).all() for a in every) else _all_finite
        )
        # What the plan states is checked against what the verifier derives: the base curve from
        # its control points, every derivative from the sampled positions.
        bad_position = self.nonfinite(self.t, base_position=self.p_B)
        self.base_trajectory_check: dict[str, Any]
        self.fine: tuple[np.ndarray, ...] | None
        self.base_trajectory_check, self.fine = (
            (bad_position, None)
            if bad_position is not None
            else _base_trajectory(self.t, self.p_B, base_trajectory)
        )
        self.k, self.L, self.R = _stencils(self.t)
        self.vB_fd, self.vB_mean, self.aB_fd = _differences(
            self.t, self.p_B, self.k, self.L, self.R
        )
        if self.ee is not None:
            self.vE_fd, self.vE_mean, self.aE_fd = _differences(
                self.t, self.ee[0], self.k, self.L, self.R
            )


def _sample_masks(
    t: np.ndarray, yaw_B: np.ndarray, phase: tuple[str, ...], manipulations: Sequence[Any]
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(manip, near, arm_t, yaw_near)``: the manipulation samples (the arm moves) and the
    near-task samples (the real shape), by phase label or by time, the samples inside some
    ``[t_B, t_retracted]`` and the yaw [rad] of each sample's shape (a near-task sample's is its
    task's). ``arm_t`` is by time only: a label cannot excuse the end-effector from being
    retracted."""
    m = len(t)
    manip, near = np.zeros(m, dtype=bool), np.zeros(m, dtype=bool)
    if len(phase) == m:
        labelled_manip, labelled_near = _label_flags(phase)
        manip |= labelled_manip
        near |= labelled_near
    arm_t = _arm_mask(t, manipulations)
    manip |= arm_t
    yaw_near = yaw_B.copy()
    assigned = np.zeros(m, dtype=bool)
    for window in (
        lambda mp: (mp.t_B, mp.t_retracted),
        _near_task_window,
    ):  # the arm's windows first: a sample in two windows takes the arm's task's yaw
        for mp in manipulations:
            sel = _window(t, *window(mp)) & ~assigned
            yaw_near[sel] = mp.yaw
            assigned |= sel
    near |= assigned | manip
    return manip, near, arm_t, yaw_near


def _label_flags(phase: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray]:
    """Which labels of ``phase`` are manipulation phases and which near-task phases, as masks.
    A plan's labels take a few distinct values: each is looked up once, and the masks made by a
    dictionary lookup per sample (``map``, in C) rather than set lookups in a Python loop."""
    code = {ph: (ph in MANIPULATION_PHASES) | 2 * (ph in NEAR_TASK_PHASES) for ph in set(phase)}
    flags = np.fromiter(map(code.__getitem__, phase), dtype=np.int8, count=len(phase))
    return (flags & 1) > 0, (flags & 2) > 0


def _arm_mask(t: np.ndarray, manipulations: Sequence[Any]) -> np.ndarray:
    """The times of ``t`` inside some manipulation's ``[t_B, t_retracted]`` (± ``TIME_TOL``)."""
    arm = np.zeros(len(t), dtype=bool)
    for mp in manipulations:
        arm |= _window(t, mp.t_B, mp.t_retracted)
    return arm


# ------------------------------------------------------------------- the checks, one by one
def _check_sample_step(c: _Context) -> dict[str, Any]:
    """Every step ``t[i+1] - t[i]`` is positive and at most ``MAX_SAMPLE_DT`` [s]."""
    return _sample_step(c.t)


def _check_base_trajectory(c: _Context) -> dict[str, Any]:
    """The base samples lie on the plan's own Bézier curve (within ``TRAJECTORY_TOL`` [m]) over
    the same span; derived with the context (``_base_trajectory``), as later checks read the
    curve."""
    return c.base_trajectory_check


def _check_base_derivatives(c: _Context) -> dict[str, Any]:
    """The stated base velocity and acceleration agree with the parabola through three sampled
    positions (``_derivative_agreement``)."""
    return c.nonfinite(
        c.t, base_position=c.p_B, base_velocity=c.v_B, base_acceleration=c.a_B
    ) or _derivative_agreement(c.t, c.k, c.vB_fd, c.aB_fd, c.v_B, c.a_B, "base")


def _check_start_end(c: _Context) -> dict[str, Any]:
    """The plan starts and ends at the scene's start and end, at rest (``_start_end``); only the
    samples near either end need be finite."""
    m = c.m
    ends = [0, 1, m - 2, m - 1] if m > 1 else [0]  # (a short last step: the one before too)
    ends = sorted(set(ends + ([2, m - 3] if m > 5 else [])))
    return c.nonfinite(
        c.t[ends],
        base_position=c.p_B[ends],
        base_velocity=c.v_B[ends],
        base_acceleration=c.a_B[ends],
    ) or _start_end(c.t, c.p_B, c.v_B, c.a_B, c.scene)


def _check_tasks(c: _Context) -> dict[str, Any]:
    """Every task of the scene is manipulated once, in a sound order and timing (``_tasks``)."""
    return c.nonfinite(c.t, base_position=c.p_B) or _tasks(
        c.t, c.p_B, c.phase, c.manipulations, c.scene, c.params
    )


def _check_base_in_corridor(c: _Context) -> dict[str, Any]:
    """Each base sample lies in its corridor span's polytope ``A p <= b + tol`` [m]."""
    return c.nonfinite(c.t, base_position=c.p_B) or _base_in_corridor(c.t, c.p_B, c.corridor, c.tol)


def _check_base_velocity(c: _Context) -> dict[str, Any]:
    """``|v_B| <= base_v_max`` [m/s]: stated (+ tol), the mean velocities between sampled positions
    (+ ``DERIVED_VELOCITY_TOL``) and the curve's (+ tol)."""
    return _base_limit(c, "velocity")


def _check_base_acceleration(c: _Context) -> dict[str, Any]:
    """``|a_B| <= base_a_max`` [m/s^2]: stated (+ tol), the second divided differences of the
    positions (+ ``DERIVED_ACCELERATION_TOL``) and the curve's (+ tol)."""
    return _base_limit(c, "acceleration")


def _base_limit(c: _Context, quantity: str) -> dict[str, Any]:
    """The base's ``quantity`` ("velocity": ``|v_B| <= base_v_max`` [m/s], the positions' mean
    velocities + ``DERIVED_VELOCITY_TOL``, the curve's first derivative; "acceleration":
    ``|a_B| <= base_a_max`` [m/s^2], their second divided differences +
    ``DERIVED_ACCELERATION_TOL``, the curve's second) on every sample, stated (+ tol), from the
    positions and from the curve (+ tol)."""
    if quantity == "velocity":
        stated, derived, allowance, order = c.v_B, c.vB_mean, DERIVED_VELOCITY_TOL, 2
        limit, what, unit = c.params.base_v_max, "v", "m/s"
    else:
        stated, derived, allowance, order = c.a_B, c.aB_fd, DERIVED_ACCELERATION_TOL, 3
        limit, what, unit = c.params.base_a_max, "a", "m/s^2"
    fine = c.fine
    curve = [] if fine is None else [("curve", fine[0], fine[order], c.tol)]
    stated_values = {f"base_{quantity}": stated}
    return c.nonfinite(c.t, **stated_values, base_position=c.p_B) or _limits(
        [
            ("stated", c.t, stated, c.tol),
            ("from the positions", c.t[c.k], derived, allowance),
            *curve,
        ],
        limit,
        what,
        unit,
        "",
    )


def _check_ee_derivatives(c: _Context) -> dict[str, Any]:
    """The stated end-effector velocity and acceleration agree with the parabola through three
    sampled positions (``_derivative_agreement``)."""
    if c.ee is None:
        return _missing_ee(c.manipulations)
    p_E, v_E, a_E = c.ee
    return c.nonfinite(
        c.t, ee_position=p_E, ee_velocity=v_E, ee_acceleration=a_E
    ) or _derivative_agreement(c.t, c.k, c.vE_fd, c.aE_fd, v_E, a_E, "end-effector")


def _check_ee_velocity(c: _Context) -> dict[str, Any]:
    """``|v_E| <= ee_v_max`` [m/s] on the manipulation samples: stated (+ tol) and the mean
    velocities between sampled positions (+ ``DERIVED_VELOCITY_TOL``)."""
    return _ee_limit(c, "velocity")


def _check_ee_acceleration(c: _Context) -> dict[str, Any]:
    """``|a_E| <= ee_a_max`` [m/s^2] on the manipulation samples: stated (+ tol) and the second
    divided differences of the positions (+ ``DERIVED_ACCELERATION_TOL``)."""
    return _ee_limit(c, "acceleration")


def _ee_limit(c: _Context, quantity: str) -> dict[str, Any]:
    """The end-effector's ``quantity`` ("velocity": ``|v_E| <= ee_v_max`` [m/s], the positions'
    mean velocities + ``DERIVED_VELOCITY_TOL``; "acceleration": ``|a_E| <= ee_a_max`` [m/s^2], their
    second divided differences + ``DERIVED_ACCELERATION_TOL``) per axis on the manipulation
    samples, stated (+ tol) and from the positions."""
    if c.ee is None:
        return _missing_ee(c.manipulations)
    if quantity == "velocity":
        stated, derived, allowance = c.ee[1], c.vE_mean, DERIVED_VELOCITY_TOL
        limit, what, unit = c.params.ee_v_max, "v_E", "m/s"
    else:
        stated, derived, allowance = c.ee[2], c.aE_fd, DERIVED_ACCELERATION_TOL
        limit, what, unit = c.params.ee_a_max, "a_E", "m/s^2"
    manip, mk = c.manip, c.manip[c.k]
    tm = c.t[manip]
    stated_values = {f"ee_{quantity}": stated[manip]}
    return c.nonfinite(tm, **stated_values, ee_position=c.ee[0][manip]) or _limits(
        [
            ("stated", tm, stated[manip], c.tol),
            ("from the positions", c.t[c.k][mk], derived[mk], allowance),
        ],
        limit,
        what,
        unit,
        "manipulation",
    )


def _check_grip_base_at_rest(c: _Context) -> dict[str, Any]:
    """The base is at rest through each grip ``[t_G, t_G + t_grip]`` (``_grip_base_at_rest``);
    the samples within ``MIN_STENCIL_STEP`` of it must be finite, as its differences read them."""
    grip = np.zeros(c.m, dtype=bool)
    for mp in c.manipulations:
        grip |= _window(c.t, mp.t_G - MIN_STENCIL_STEP, mp.t_G + mp.t_grip + MIN_STENCIL_STEP)
    return c.nonfinite(
        c.t[grip], base_position=c.p_B[grip], base_velocity=c.v_B[grip]
    ) or _grip_base_at_rest(c.t, c.v_B, c.k, c.L, c.R, c.vB_mean, c.fine, c.manipulations)


def _check_yaw(c: _Context) -> dict[str, Any]:
    """The base yaw [rad] holds each task's yaw while the arm works (``_yaw``)."""
    return c.nonfinite(c.t, base_yaw=c.yaw_B) or _yaw(c.t, c.yaw_B, c.manipulations, c.scene)


def _check_tilt(c: _Context) -> dict[str, Any]:
    """The thrust axis ``a_B + g e_z`` tilts at most ``tilt_max`` [rad] from vertical on the
    manipulation samples: the stated accelerations (+ tol), the positions' second differences
    (+ ``DERIVED_TILT_TOL``) and the curve's inside the arm's windows (+ tol)."""
    fine, manip, mk = c.fine, c.manip, c.manip[c.k]
    curve = []
    if fine is not None:
        arm_f = _arm_mask(fine[0], c.manipulations)
        curve = [("curve", fine[0][arm_f], fine[3][arm_f], c.tol)]
    return c.nonfinite(
        c.t[manip], base_acceleration=c.a_B[manip], base_position=c.p_B[manip]
    ) or _tilt(
        [
            ("stated", c.t[manip], c.a_B[manip], c.tol),
            ("from the positions", c.t[c.k][mk], c.aB_fd[mk], DERIVED_TILT_TOL),
            *curve,
        ],
        c.params.tilt_max,
        c.params.gravity,
    )


def _nonfinite_free(c: _Context, p_E: np.ndarray) -> dict[str, Any] | None:
    """``nonfinite`` over the samples outside every arm window (where the arm must be folded)."""
    free = ~c.arm_t
    return c.nonfinite(
        c.t[free], base_position=c.p_B[free], ee_position=p_E[free], base_yaw=c.yaw_B[free]
    )


def _check_arm_retracted(c: _Context) -> dict[str, Any]:
    """Outside the arm's windows the end-effector is at its top point (``_arm_retracted``) [m]."""
    if c.ee is None:
        return _missing_ee(c.manipulations)
    p_E = c.ee[0]
    return _nonfinite_free(c, p_E) or _arm_retracted(
        c.t, c.p_B, p_E, c.yaw_B, ~c.arm_t, top_point(c.w_min, c.w_max)
    )


def _check_gripper_in_sphere(c: _Context) -> dict[str, Any]:
    """Outside the arm's windows the gripper stays in the sphere of radius ``r_S`` [m] that stands
    for the robot (``_gripper_in_sphere``)."""
    if c.ee is None:
        return _missing_ee(c.manipulations)
    p_E = c.ee[0]
    return _nonfinite_free(c, p_E) or _gripper_in_sphere(
        c.t, c.p_B, p_E, c.yaw_B, ~c.arm_t, c.params.r_S, c.params.l_C, c.tol
    )


def _check_geometric_feasibility(c: _Context) -> dict[str, Any]:
    """On the manipulation samples ``p_E - p_B``, in the yaw-aligned body frame, lies in the box
    ``[w_min, w_max]`` [m] (``_geometric_feasibility``)."""
    if c.ee is None:
        return _missing_ee(c.manipulations)
    p_E, manip = c.ee[0], c.manip
    return c.nonfinite(
        c.t[manip], base_position=c.p_B[manip], ee_position=p_E[manip]
    ) or _geometric_feasibility(c.t, c.p_B, p_E, c.manipulations, c.w_min, c.w_max, c.tol)


def _check_reachability(c: _Context) -> dict[str, Any]:
    """Every end-effector sample is reachable by the Delta arm on the tilted base
    (``_reachability``)."""
    if c.ee is None:
        return _missing_ee(c.manipulations)
    p_E = c.ee[0]
    return c.nonfinite(
        c.t, base_position=c.p_B, base_acceleration=c.a_B, base_yaw=c.yaw_B, ee_position=p_E
    ) or _reachability(c.t, c.p_B, c.a_B, c.yaw_B, p_E, c.arm, c.params.gravity)


def _check_grasp_hold(c: _Context) -> dict[str, Any]:
    """The end-effector holds still at the task through each grip (``_grasp_hold``)."""
    if c.ee is None:
        return _missing_ee(c.manipulations)
    p_E, v_E, _ = c.ee
    manip = c.manip
    return c.nonfinite(c.t[manip], ee_position=p_E[manip], ee_velocity=v_E[manip]) or _grasp_hold(
        c.t, p_E, v_E, c.manipulations, c.k, c.L, c.R, c.vE_mean
    )


def _check_grasp_cone(c: _Context) -> dict[str, Any]:
    """The end-effector approaches and leaves each task inside its grasp cone [deg]
    (``_grasp_cone``); the least cone segment lasts ``(1 - tau_C) 2 v_E,max / a_E,max`` [s]."""
    if c.ee is None:
        return _missing_ee(c.manipulations)
    p_E, manip, params = c.ee[0], c.manip, c.params
    return c.nonfinite(c.t[manip], ee_position=p_E[manip]) or _grasp_cone(
        c.t,
        p_E,
        c.manipulations,
        params.grasp_cone,
        params.tau_C,
        c.tol,
        (1.0 - params.tau_C) * 2.0 * params.ee_v_max / params.ee_a_max,
    )


def _check_collision(
    c: _Context,
) -> tuple[dict[str, Any], float | None, dict[str, float | None] | None]:
    """The robot's shape keeps at least ``-tol`` [m] from every obstacle (``_collision``): the
    sphere of radius ``r_S`` while flying, the shape polyhedron near a task. Also returns the
    least clearance [m], overall and by phase (``None`` when not measured)."""
    near, params = c.near, c.params
    p_E = None if c.ee is None else c.ee[0]
    bad_input = c.nonfinite(c.t, base_position=c.p_B) or c.nonfinite(
        c.t[near],
        base_acceleration=c.a_B[near],
        yaw=c.yaw_near[near],
        **({} if p_E is None else {"ee_position": p_E[near]}),
    )
    if bad_input is not None and c.scene.obstacles:
        return bad_input, None, None
    if p_E is None and near.any():  # near a task the polyhedron needs the end-effector
        detail = "no end-effector samples for the shape polyhedron"
        return _check(False, None, None, detail), None, None
    check, clearance, by_phase, _ = _collision(
        c.t,
        c.p_B,
        c.p_B if p_E is None else p_E,
        thrust_axis(c.a_B[near], params.gravity),
        near,
        c.yaw_near,
        list(c.scene.obstacles),
        params.r_S,
        params.l_C,
        params.rotor_thickness,
        c.tol,
        BROAD_PHASE,
    )
    return check, clearance, by_phase


_CHECKS: tuple[tuple[str, Callable[[_Context], dict[str, Any]]], ...] = (
    ("sample_step", _check_sample_step),
    ("base_trajectory", _check_base_trajectory),
    ("base_derivatives", _check_base_derivatives),
    ("start_end", _check_start_end),
    ("tasks", _check_tasks),
    ("base_in_corridor", _check_base_in_corridor),
    ("base_velocity", _check_base_velocity),
    ("base_acceleration", _check_base_acceleration),
    ("ee_derivatives", _check_ee_derivatives),
    ("ee_velocity", _check_ee_velocity),
    ("ee_acceleration", _check_ee_acceleration),
    ("grip_base_at_rest", _check_grip_base_at_rest),
    ("yaw", _check_yaw),
    ("tilt", _check_tilt),
    ("arm_retracted", _check_arm_retracted),
    ("gripper_in_sphere", _check_gripper_in_sphere),
    ("geometric_feasibility", _check_geometric_feasibility),
    ("reachability", _check_reachability),
    ("grasp_hold", _check_grasp_hold),
    ("grasp_cone", _check_grasp_cone),
)
"""Every check but ``collision`` (``_check_collision``, which also measures the clearance), in the
order they run; the report lists them in the order of ``CHECK_NAMES``."""


def _near_task_window(m: Any) -> tuple[float, float]:
    """``[t_approach, t_depart]`` [s] of a manipulation, ``t_B`` and ``t_retracted`` standing in
    for a time that is missing or ``None`` (and the window never shorter than the arm's)."""
    t0, t1 = getattr(m, "t_approach", None), getattr(m, "t_depart", None)
    lo = m.t_B if t0 is None else min(float(t0), m.t_B)
    hi = m.t_retracted if t1 is None else max(float(t1), m.t_retracted)
    return lo, hi


def _report(
    checks: dict[str, dict[str, Any]],
    clearance: float | None,
    by_phase: dict[str, float | None] | None,
) -> dict[str, Any]:
    return {
        "ok": all(c["ok"] for c in checks.values()),
        "checks": {k: checks[k] for k in CHECK_NAMES},
        "min_clearance_m": clearance,
        "min_clearance_by_phase": by_phase or {"flying": None, "near_task": None},
    }


# ------------------------------------------------------------------------- the plan file
PLAN_FORMAT = "aerial-pnp/plan@1"
"""The plan file's ``format`` (docs/plan-format.md); written again here, as everything the verifier
reads."""
_TIME_FIELDS = ("t_B", "t_G", "t_grip", "t_retracted")
_OPTIONAL_TIME_FIELDS = ("t_approach", "t_depart", "t_cone_reach", "t_cone_retract")


class PlanFileError(SceneError):
    """A plan file that cannot be read or is not in the documented format (exit code 2). Its
    message names the file, the field and what is wrong."""

    def __init__(self, source: str | os.PathLike[str], location: str, problem: str) -> None:
        super().__init__(os.fspath(source), location, problem)


MAX_PLAN_FILE_BYTES = 1_000_000_000
"""Largest plan file ``read_plan_file`` reads [bytes] (the loader's own limit, stated here again so
that the verifier stays independent of the planner's modules)."""


def read_plan_file(
    path: str | os.PathLike[str], scene: Scene | str | os.PathLike[str] | None = None
) -> SimpleNamespace:
    """What ``verify`` needs from a plan file (``aerial-pnp/plan@1``, docs/plan-format.md), read
    from the file alone: ``scene`` (the one it embeds, its mesh files where its ``mesh_dir`` says,
    else beside the plan file; or ``scene``: a ``Scene`` or a scene file),
    ``params`` (the scene's: its ``params`` over the defaults; the limits are the scene's, not the
    plan's own statement of them), ``w_min``, ``w_max`` (the plan's revised workspace),
    ``samples``, ``manipulations``, ``corridor`` (plain namespaces) and ``base_trajectory`` (the
    stated knots and control points; ``{}`` when the plan states none, which fails its check).

    Raises ``PlanFileError`` (a ``SceneError``) for a file that cannot be read, is not JSON, is not
    a plan file or holds a field of the wrong type or shape; a plan that is merely wrong reads fine
    and fails ``verify``. A plan without samples or manipulations reads as empty ones."""
    d = _read_plan_json(path)
    scene = _plan_scene(path, d, scene)
    try:
        params = scene.planner_params()
    except Exception as e:  # a scene whose parameters no longer validate
        raise PlanFileError(path, "scene.params", f"invalid parameters: {e}") from None
    stated_value = d.get("params")
    stated: dict[str, Any] = stated_value if isinstance(stated_value, dict) else {}
    w_min, w_max = (
        _numbers(path, f"params.{key}", stated.get(key), (3,)) for key in ("w_min", "w_max")
    )
    curve = d.get("base_trajectory")
    if curve is not None and not isinstance(curve, dict):
        raise PlanFileError(path, "base_trajectory", "not an object with knots and control_points")
    return SimpleNamespace(
        scene=scene,
        params=params,
        w_min=w_min,
        w_max=w_max,
        samples=_read_samples(path, d.get("samples")),
        manipulations=[
            _read_manipulation(path, i, m) for i, m in enumerate(_list(path, "manipulations", d))
        ],
        corridor=[_read_span(path, i, c) for i, c in enumerate(_list(path, "corridor", d))],
        base_trajectory={} if curve is None else curve,
    )


def _read_plan_json(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The plan file's JSON object, of the plan format; ``PlanFileError`` for anything else (not a
    regular file, larger than ``MAX_PLAN_FILE_BYTES``, unreadable, not text, not JSON)."""
    try:
        info = os.stat(path)
        if not S_ISREG(info.st_mode):  # /dev/zero, a pipe, a folder: never read without end
            raise PlanFileError(path, "", "not a regular file")
        if info.st_size > MAX_PLAN_FILE_BYTES:
            raise PlanFileError(
                path,
                "",
                f"{info.st_size:,} bytes, more than a plan file may have ({MAX_PLAN_FILE_BYTES:,})",
            )
        with open(path, encoding="utf-8") as f:
            text = f.read(MAX_PLAN_FILE_BYTES + 1)
    except OSError as e:
        raise PlanFileError(path, "", f"cannot read the plan file: {e.strerror or e}") from None
    except UnicodeDecodeError as e:
        raise PlanFileError(path, "", f"not a text file: {e.reason}") from None
    try:
        d = json.loads(text)
    except json.JSONDecodeError as e:
        raise PlanFileError(
            path, "", f"not JSON: {e.msg} at line {e.lineno} column {e.colno}"
        ) from None
    if not isinstance(d, dict):
        raise PlanFileError(path, "", f"not a plan file: a JSON {type(d).__name__}, not an object")
    if d.get("format") != PLAN_FORMAT:
        raise PlanFileError(
            path, "format", f"{d.get('format')!r}: not a plan file ({PLAN_FORMAT!r})"
        )
    return d


def _plan_scene(
    path: str | os.PathLike[str],
    d: dict[str, Any],
    scene: Scene | str | os.PathLike[str] | None,
) -> Scene:
    """The scene to verify the plan ``d`` against: ``scene`` (a ``Scene`` or a scene file) or, when
    ``None``, the one the plan embeds."""
    if scene is None:
        if not isinstance(d.get("scene"), dict):
            raise PlanFileError(
                path, "scene", "missing: the plan embeds no scene (give one with --scene)"
            )
        # A mesh reference resolves in the scene's ``mesh_dir`` (absolute in the plans this planner
        # writes), else beside the plan file.
        return parse_scene(
            d["scene"], f"{os.fspath(path)}: scene", os.path.dirname(os.path.abspath(path))
        )
    return scene if isinstance(scene, Scene) else load_scene(scene)


def verify_plan_file(
    path: str | os.PathLike[str],
    scene: Scene | str | os.PathLike[str] | None = None,
    arm: DeltaArm = DEFAULT_ARM,
) -> dict[str, Any]:
    """``verify`` a plan file on its own (``read_plan_file``): the report of ``verify``, the base
    trajectory checked against the file's knots and control points. Raises ``PlanFileError`` for
    a file that is not a readable plan file."""
    plan = read_plan_file(path, scene)
    try:
        return verify(
            plan.scene,
            plan.params,
            plan.w_min,
            plan.w_max,
            plan.samples,
            plan.manipulations,
            plan.corridor,
            arm=arm,
            base_trajectory=plan.base_trajectory,
        )
    except ValueError as e:  # a sample array of the wrong shape
        raise PlanFileError(path, "samples", str(e)) from None


def _list(path: str | os.PathLike[str], key: str, d: dict[str, Any]) -> list[dict[str, Any]]:
    value = d.get(key)
    if value is None:
        return []
    if not isinstance(value, list) or not all(isinstance(x, dict) for x in value):
        raise PlanFileError(path, key, "not a list of objects")
    return value


def _numbers(
    path: str | os.PathLike[str],
    where: str,
    value: Any,
    shape: tuple[int, ...] | None = None,
) -> np.ndarray:
    """``value`` as a float array (``null`` inside it: NaN, which fails the checks that read it)."""
    if isinstance(value, (str, bool, dict)) or value is None:
        raise PlanFileError(
            path, where, f"{'missing' if value is None else repr(value)[:40]}: not numbers"
        )
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise PlanFileError(path, where, "not an array of numbers (of one shape)") from None
    if shape is not None and (
        a.ndim != len(shape) or any(w not in (-1, n) for w, n in zip(shape, a.shape))
    ):
        raise PlanFileError(
            path, where, f"shape {a.shape}, want {tuple('any' if w < 0 else w for w in shape)}"
        )
    return a


def _read_samples(path: str | os.PathLike[str], s: Any) -> SimpleNamespace:
    if s is None:
        empty = np.zeros((0, 3))
        return SimpleNamespace(
            t=np.zeros(0),
            base_position=empty,
            base_velocity=empty,
            base_acceleration=empty,
            base_yaw=np.zeros(0),
            ee_position=None,
            ee_velocity=None,
            ee_acceleration=None,
            phase=(),
        )
    if not isinstance(s, dict):
        raise PlanFileError(path, "samples", "not an object")
    t = _numbers(path, "samples.t", s.get("t"), (-1,))
    m = len(t)
    out: dict[str, np.ndarray | tuple[str, ...] | None] = {
        "t": t,
        "base_yaw": _numbers(path, "samples.base_yaw", s.get("base_yaw"), (m,)),
    }
    for key in ("base_position", "base_velocity", "base_acceleration"):
        out[key] = _numbers(path, f"samples.{key}", s.get(key), (m, 3))
    ee = [
        key for key in ("ee_position", "ee_velocity", "ee_acceleration") if s.get(key) is not None
    ]
    if ee and len(ee) < 3:
        raise PlanFileError(
            path, "samples", f"has {', '.join(ee)} but not all three end-effector arrays"
        )
    for key in ("ee_position", "ee_velocity", "ee_acceleration"):
        out[key] = _numbers(path, f"samples.{key}", s.get(key), (m, 3)) if ee else None
    phase = s.get("phase") or []
    if (
        not isinstance(phase, list)
        or not all(isinstance(x, str) for x in phase)
        or len(phase) not in (0, m)
    ):
        raise PlanFileError(path, "samples.phase", f"not a list of {m} strings")
    out["phase"] = tuple(phase)
    return SimpleNamespace(**out)


def _read_manipulation(path: str | os.PathLike[str], i: int, m: dict[str, Any]) -> SimpleNamespace:
    where = f"manipulations[{i}]"
    index = m.get("index")
    if not isinstance(index, int) or isinstance(index, bool):
        raise PlanFileError(path, f"{where}.index", f"{index!r}: not an integer")
    if not isinstance(m.get("kind"), str):
        raise PlanFileError(path, f"{where}.kind", f"{m.get('kind')!r}: not a string")
    fields: dict[str, Any] = {
        "index": index,
        "kind": m["kind"],
        "position": _numbers(path, f"{where}.position", m.get("position"), (3,)),
        "yaw": float(_numbers(path, f"{where}.yaw", m.get("yaw"), ())),
    }
    for key in _TIME_FIELDS:
        value = m.get(key, np.nan)  # null (a stage that failed): NaN, which fails the checks
        fields[key] = float(
            _numbers(path, f"{where}.{key}", np.nan if value is None else value, ())
        )
    for key in _OPTIONAL_TIME_FIELDS:
        value = m.get(key)
        fields[key] = None if value is None else float(_numbers(path, f"{where}.{key}", value, ()))
    if m.get("base_position") is not None:
        fields["base_position"] = _numbers(path, f"{where}.base_position", m["base_position"], (3,))
    return SimpleNamespace(**fields)


def _read_span(path: str | os.PathLike[str], i: int, c: dict[str, Any]) -> SimpleNamespace:
    where = f"corridor[{i}]"
    A = _numbers(path, f"{where}.A", c.get("A"), (-1, 3)) if c.get("A") != [] else np.zeros((0, 3))
    b = _numbers(path, f"{where}.b", c.get("b"), (len(A),)) if c.get("b") != [] else np.zeros(0)
    if len(b) != len(A):
        raise PlanFileError(path, f"{where}.b", f"{len(b)} entries for {len(A)} rows of A")
    return SimpleNamespace(
        A=A,
        b=b,
        t_start=float(_numbers(path, f"{where}.t_start", c.get("t_start"), ())),
        t_end=float(_numbers(path, f"{where}.t_end", c.get("t_end"), ())),
        kind=c.get("kind"),
    )
