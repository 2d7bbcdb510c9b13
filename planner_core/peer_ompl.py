"""A configuration-space peer: what a user would pick instead of our planner, with OMPL.

One coupled sampling-based planner over the robot's 7-D configuration ``q = (x, y, z, psi, q1,
q2, q3)``: the base position [m], the yaw [rad] and the three Delta-arm joints [rad]. Seven, not
six: the tasks' yaws are anywhere and the robot's shape (the rotor disk's triangle of the shape
polyhedron, the arm's point) turns with the yaw, so a planner without it would either fly every
task at one yaw or turn where it cannot check. The planners are OMPL's RRT-Connect (its first
solution) and BIT* (its first solution, then as long again refining it); ``PEERS`` names them.

The mission is our planner's: from the scene's start (the arm at its top point, the yaw of the
first task) to each task in turn and to the end. A task is a goal the peer must reach with the
end-effector at the object from the grasp direction: its goals (``GOALS_PER_TASK`` at most, small
for BIT*) are *pre-grasp* configurations at the task's yaw whose end-effector lies
``PRE_GRASP_M`` (12 cm, else 6 or 3) straight above the object, the arm's point in the revised
workspace; from there the base holds still while the end-effector reaches straight down to the
object (inside the grasp cone all the way), grips for ``t_grip`` and retracts the same way. Each
flight between tasks is one OMPL problem with the leg's start and the task's goals, planned within
what is left of the scene's time budget and shortened by OMPL's path simplifier.

Validity (``peer_ompl_shape``) is vectorised: a motion is one batch of configurations at most
``RESOLUTION`` apart in a metric of metres (the yaw scaled by ``r_S``, the joints by
``JOINT_SCALE``), checked in one call (``_BatchMotions``), so the planners' time does not go to a
Python call per configuration. The path is time-scaled under the same limits as our plans
(``peer_ompl_timing``) and checked by our verifier's own checks (``peer_ompl_verify``), but three
that belong to our planner's method and not to the problem (``NOT_APPLICABLE``); its collision check
measures the real shape at *every* sample, as the peer plans it.

OMPL is optional (``pip install 'aerial-pnp-studio[peers]'``); without it ``ompl_modules`` raises
``PeerUnavailable`` saying so. OMPL's random numbers are seeded once per process: a peer's record
is not a function of its scene alone, as ours are (and BIT*'s refinement depends on the machine's
speed).
"""

from __future__ import annotations

import itertools
import math
import os
import socket
import time
from dataclasses import dataclass, field
from types import ModuleType
from typing import TYPE_CHECKING, Any, Sequence

import numpy as np
from numpy.typing import NDArray

from .delta import DEFAULT_ARM
from .errors import SceneError
from .frames import yaw_matrix
from .peer_ompl_shape import ShapeChecker
from .peer_ompl_timing import EELine, Hold, JointLine, Piece, sample, starts
from .peer_ompl_verify import verify_peer
from .plan import Manipulation, Phase, Samples

if TYPE_CHECKING:
    from .params import Params
    from .scene import Scene

F64 = NDArray[np.float64]
PEERS = ("rrtconnect", "bitstar")
"""The planners ``--peer ompl:NAME`` offers (``ompl`` alone is the first)."""
INSTALL = "install ompl (pip install 'aerial-pnp-studio[peers]')"
DEFAULT_BUDGET_S = 10.0
"""Planning time a peer may spend on one scene by default [s]."""
MARGIN_FLIGHT = 0.02
"""Clearance [m] the peer keeps in flight (with the disk's tilt envelope)."""
MARGIN_REST = 0.005
"""Clearance [m] the peer keeps while the base is at rest (reach, grip, retract)."""
RESOLUTION = 0.02
"""Largest step [m of the metric] between the configurations checked along a motion."""
JOINT_SCALE = 0.4
"""Metres per radian of a joint in the metric: about how far the gripper moves."""
PRE_GRASP_M = (0.12, 0.06, 0.03)
"""Heights [m] above the object of the end-effector at a pre-grasp goal, tried in turn."""
GOALS_PER_TASK = 3
"""Most goals (pre-grasp configurations) of a task: few, for BIT*'s sake."""
REACH_POINTS = 13
"""Configurations checked along a reach (the base at rest), both ends included."""
SIMPLIFY_S = 0.1
"""Time [s] asked of OMPL's path simplifier per leg (it takes up to a few times that: its steps
run to their end)."""
LIMIT_FRACTION = 0.99
"""Share of every limit the time scaling uses (a little room for the verifier's rounding)."""


class PeerUnavailable(SceneError):
    """OMPL is not installed: exit 2, one line saying what to install."""

    def __init__(self) -> None:
        super().__init__("--peer ompl", "", f"needs the Python package ompl: {INSTALL}")


def ompl_modules() -> tuple[ModuleType, ModuleType]:
    """``(ompl.base, ompl.geometric)`` with OMPL's log quiet; ``PeerUnavailable`` without it."""
    try:
        from ompl import (  # type: ignore[import-untyped,import-not-found,unused-ignore]
            base,
            geometric,
            util,
        )
    except ImportError:
        raise PeerUnavailable() from None
    util.setLogLevel(util.LOG_NONE)
    return base, geometric


@dataclass(frozen=True)
class PeerPlan:
    """A peer's result: ``status`` "ok" only when every check that applies passed; ``failure``
    ``{"stage", "cause", "reason", "task"}`` or None; the samples and manipulations as a plan
    has them; the verifier's account; ``quality`` (``quality.flight_quality``); ``timings_ms``
    (``planning``, ``verify``, ``total``) and ``stats`` (per leg: states, planning time)."""

    status: str
    failure: dict[str, Any] | None
    samples: Samples | None = None
    manipulations: tuple[Manipulation, ...] = ()
    verification: dict[str, Any] | None = None
    quality: dict[str, Any] | None = None
    timings_ms: dict[str, float] = field(default_factory=dict)
    stats: dict[str, Any] = field(default_factory=dict)


class _Failed(Exception):
    def __init__(self, stage: str, cause: str, reason: str, task: int | None = None):
        super().__init__(reason)
        self.failure = {"stage": stage, "cause": cause, "reason": reason, "task": task}


@dataclass
class _Problem:
    """One scene as the peer sees it: parameters (limits at ``LIMIT_FRACTION``), the revised
    workspace, the two checkers, the state space's bounds and scale, the arm's top point."""

    scene: Scene
    params: Params
    timing_params: Params
    w_min: F64
    w_max: F64
    flight: ShapeChecker
    rest: ShapeChecker
    lo: F64
    hi: F64
    scale: F64
    e_top: F64
    q_top: F64
    deadline: float
    planner: str
    legs: list[dict[str, Any]] = field(default_factory=list)


def _problem(scene: Scene, planner: str, budget_s: float) -> _Problem:
    from .workspace import revised_workspace

    params = scene.planner_params()
    ws = revised_workspace(params)
    w_min, w_max = np.asarray(ws.w_min, float), np.asarray(ws.w_max, float)
    flight = ShapeChecker(scene, params, w_min, w_max, MARGIN_FLIGHT, tilted=True)
    rest = ShapeChecker(scene, params, w_min, w_max, MARGIN_REST, tilted=False)
    e_top = np.array([*(0.5 * (w_min + w_max))[:2], w_max[2] - 0.03])
    q_top = DEFAULT_ARM.ik_body(e_top)
    lattice = np.stack(np.meshgrid(*[np.linspace(a, b, 5) for a, b in zip(w_min, w_max)]), -1)
    Q, _ = DEFAULT_ARM.ik_body_many(lattice.reshape(-1, 3))
    pad = np.array([flight.disk_r, flight.disk_r, 0.0])
    room_lo, room_hi = np.asarray(scene.bounds.min), np.asarray(scene.bounds.max)
    f = LIMIT_FRACTION
    timing = params.model_copy(
        update={
            "base_v_max": f * params.base_v_max,
            "base_a_max": f * params.base_a_max,
            "ee_v_max": f * params.ee_v_max,
            "ee_a_max": f * params.ee_a_max,
            "tilt_max_deg": f * params.tilt_max_deg,
        }
    )
    return _Problem(
        scene,
        params,
        timing,
        w_min,
        w_max,
        flight,
        rest,
        np.concatenate([room_lo + pad, [0.0], np.nanmin(Q, axis=0)]),
        np.concatenate([room_hi - pad, [0.0], np.nanmax(Q, axis=0)]),
        np.array([1.0, 1.0, 1.0, params.r_S, JOINT_SCALE, JOINT_SCALE, JOINT_SCALE]),
        e_top,
        q_top,
        time.perf_counter() + budget_s,
        planner,
    )


# --------------------------------------------------------------------------- goals
@dataclass(frozen=True)
class _Grasp:
    """A way to do task ``index``: yaw [rad], base position, the arm's points in the yaw frame at
    the object and above it [m], and the pre-grasp configuration (7,)."""

    index: int
    yaw: float
    base: F64
    e_grasp: F64
    e_pre: F64
    q_pre: F64


def _offsets(P: _Problem) -> list[F64]:
    """The arm's points at the object to try, in the yaw frame [m]: the workspace's centre first,
    then towards its sides, all near its bottom (so the pre-grasp point above is inside it)."""
    c, h = 0.5 * (P.w_min + P.w_max), 0.5 * (P.w_max - P.w_min)
    z = P.w_min[2] + 0.01
    grid = [(i, j) for i in (0.0, -0.6, 0.6) for j in (0.0, -0.6, 0.6)]
    grid.sort(key=lambda ij: abs(ij[0]) + abs(ij[1]))
    return [np.array([c[0] + i * h[0], c[1] + j * h[1], z]) for i, j in grid]


def _grasps(P: _Problem, index: int) -> list[_Grasp]:
    """Up to ``GOALS_PER_TASK`` ways to do the task whose reach, grip and retract are valid (the
    base at rest) and whose pre-grasp configuration is valid in flight."""
    task = P.scene.tasks[index]
    p_O = np.asarray(task.position, float)
    tol = task.yaw_tolerance
    yaws = [task.yaw] + ([task.yaw + tol, task.yaw - tol] if tol > 0 else [])
    heights = [min(P.w_min[2] + 0.01 + d, P.w_max[2] - 0.01) for d in PRE_GRASP_M]
    out: list[_Grasp] = []
    for psi, z_pre, e_G in itertools.product(yaws, heights, _offsets(P)):
        R = yaw_matrix(psi)
        e_pre = np.array([e_G[0], e_G[1], z_pre])
        base = p_O - R @ e_G
        line = e_pre + np.linspace(0.0, 1.0, REACH_POINTS)[:, None] * (e_G - e_pre)
        Q_arm, ok = DEFAULT_ARM.ik_body_many(line)
        if not ok.all() or np.any(base < P.lo[:3]) or np.any(base > P.hi[:3]):
            continue
        Q = np.column_stack([np.tile(base, (REACH_POINTS, 1)), np.full(REACH_POINTS, psi), Q_arm])
        if not (P.rest.valid(Q).all() and P.flight.valid(Q[:1])[0]):
            continue
        out.append(_Grasp(index, psi, base, e_G, e_pre, Q[0]))
        if len(out) == GOALS_PER_TASK:
            break
    return out


# --------------------------------------------------------------------------- OMPL
def _state_vector(s: Any) -> F64:
    return np.array([s[i] for i in range(7)])


def _null_validator(base: ModuleType) -> Any:
    """A motion validator bound to a throw-away space: set in place of ``_BatchMotions`` after a
    leg, it breaks the cycle between the space information and the Python validator (which
    nanobind would otherwise report as leaked at exit)."""

    class Null(base.MotionValidator):  # type: ignore[misc,name-defined]
        def checkMotion(self, a: Any, b: Any) -> bool:
            return False

    space = base.RealVectorStateSpace(1)
    bounds = base.RealVectorBounds(1)
    bounds.setLow(0, 0.0)
    bounds.setHigh(0, 1.0)
    space.setBounds(bounds)
    return Null(base.SpaceInformation(space))


def _space(base: ModuleType, P: _Problem, yaw0: float) -> Any:
    """The 7-D state space in metric coordinates ``q * scale``, the yaw within two turns of
    ``yaw0``."""
    space = base.RealVectorStateSpace(7)
    bounds = base.RealVectorBounds(7)
    lo, hi = P.lo.copy(), P.hi.copy()
    lo[3], hi[3] = yaw0 - 2 * math.pi, yaw0 + 2 * math.pi
    for i in range(7):
        bounds.setLow(i, float(lo[i] * P.scale[i]))
        bounds.setHigh(i, float(hi[i] * P.scale[i]))
    space.setBounds(bounds)
    return space


def _setup(base: ModuleType, P: _Problem, q0: F64, goals: Sequence[F64]) -> tuple[Any, Any]:
    """Space information (validity and batched motions) and problem definition of one leg."""
    space = _space(base, P, float(q0[3]))
    si = base.SpaceInformation(space)
    scale, flight = P.scale, P.flight

    si.setStateValidityChecker(lambda s: bool(flight.valid(_state_vector(s) / scale)[0]))

    class _BatchMotions(base.MotionValidator):  # type: ignore[misc,name-defined]
        """A motion's configurations at most ``RESOLUTION`` apart, checked in one batch."""

        def checkMotion(self, s1: Any, s2: Any) -> bool:
            a, b = _state_vector(s1), _state_vector(s2)
            n = max(1, int(math.ceil(float(np.linalg.norm(b - a)) / RESOLUTION)))
            X = a + np.linspace(1.0 / n, 1.0, n)[:, None] * (b - a)
            return bool(flight.valid(X / scale).all())

    si.setMotionValidator(_BatchMotions(si))
    si.setup()
    pdef = base.ProblemDefinition(si)
    start = si.allocState()
    for i, x in enumerate(q0 * scale):
        start[i] = float(x)
    pdef.addStartState(start)
    goal = base.GoalStates(si)
    for g in goals:
        s = si.allocState()
        for i, x in enumerate(g * scale):
            s[i] = float(x)
        goal.addState(s)
    pdef.setGoal(goal)
    pdef.setOptimizationObjective(base.PathLengthOptimizationObjective(si))
    return si, pdef


def _solve(base: ModuleType, geometric: ModuleType, P: _Problem, si: Any, pdef: Any) -> float:
    """Run the leg's planner within the time left; BIT* refines its first solution as long again
    as it took. Returns the planner's time [s]."""
    planner = geometric.RRTConnect(si) if P.planner == "rrtconnect" else geometric.BITstar(si)
    if P.planner == "bitstar":  # it publishes a solution only when it stops: stop at the first
        planner.setStopOnSolnImprovement(True)
    planner.setProblemDefinition(pdef)
    planner.setup()
    t0 = time.perf_counter()
    left = P.deadline - t0
    if left <= 0:
        return 0.0
    planner.solve(  # C++ conditions only: a Python condition with a period hangs
        base.plannerOrTerminationCondition(
            base.timedPlannerTerminationCondition(left),
            base.exactSolnPlannerTerminationCondition(pdef),
        )
    )
    first = time.perf_counter() - t0
    refine = min(first, P.deadline - time.perf_counter())
    if P.planner == "bitstar" and pdef.hasExactSolution() and refine > 0:
        planner.setStopOnSolnImprovement(False)
        planner.solve(base.timedPlannerTerminationCondition(refine))
    return time.perf_counter() - t0


def _leg(P: _Problem, q0: F64, goals: Sequence[F64], what: str, task: int | None) -> F64:
    """The simplified path (K, 7) from ``q0`` to one of ``goals`` (its last row exactly that
    goal); ``_Failed`` when none is found in the time left."""
    base, geometric = ompl_modules()
    si, pdef = _setup(base, P, q0, goals)
    try:
        planner_s = _solve(base, geometric, P, si, pdef)
        if not pdef.hasExactSolution():
            raise _Failed(
                "path",
                "no path within the time budget",
                f"{P.planner} found no path to {what} within the time budget",
                task,
            )
        path = pdef.getSolutionPath()
        left = P.deadline - time.perf_counter()
        if left > 0:
            geometric.PathSimplifier(si).simplify(path, min(SIMPLIFY_S, left))
        Q = np.array([_state_vector(path.getState(k)) for k in range(path.getStateCount())])
    finally:
        si.setMotionValidator(_null_validator(base))
    Q /= P.scale
    end = min(goals, key=lambda g: float(np.linalg.norm(g - Q[-1])))
    Q[0], Q[-1] = q0, end
    P.legs.append({"to": what, "states": int(len(Q)), "planner_ms": round(planner_s * 1e3, 3)})
    return Q


# --------------------------------------------------------------------------- the mission
def _flight(P: _Problem, Q: F64) -> list[Piece]:
    """The path's segments (zero-length ones dropped) as pieces played from rest to rest."""
    keep = [0] + [k for k in range(1, len(Q)) if np.linalg.norm(Q[k] - Q[k - 1]) > 1e-9]
    Q = Q[keep]
    return [JointLine(Q[k], Q[k + 1], P.timing_params, DEFAULT_ARM) for k in range(len(Q) - 1)]


def _task_pieces(P: _Problem, g: _Grasp) -> list[Piece]:
    """Reach straight down to the object, grip, retract the same way (the base at rest)."""
    R = yaw_matrix(g.yaw)
    above, at = g.base + R @ g.e_pre, np.asarray(P.scene.tasks[g.index].position, float)
    tp = P.timing_params
    return [
        EELine(g.base, g.yaw, above, at, tp, Phase.REACHING),
        Hold(g.base, g.yaw, at, P.params.t_grip, Phase.GRIPPING),
        EELine(g.base, g.yaw, at, above, tp, Phase.RETRACTING),
    ]


def _manipulation(P: _Problem, g: _Grasp, t_B: float, pieces: Sequence[Piece]) -> Manipulation:
    """The task's manipulation record for its reach, grip and retract starting at ``t_B`` [s];
    the near-task window is the arm's (the peer is its real shape everywhere)."""
    task = P.scene.tasks[g.index]
    t = t_B + starts(pieces)
    return Manipulation(
        index=g.index,
        kind=task.kind,
        position=np.asarray(task.position, float),
        yaw=g.yaw,
        base_position=g.base,
        t_B=float(t[0]),
        t_G=float(t[1]),
        t_grip=float(pieces[1].T),
        t_retracted=float(t[3]),
        t_approach=float(t[0]),
        t_depart=float(t[3]),
        t_cone_reach=float(t[0]),
        t_cone_retract=float(t[3]),
        collision_free=True,
        base_choice={"reason": "peer: pre-grasp goal reached by OMPL"},
    )


def _config(P: _Problem, p_B: Any, yaw: float) -> F64:
    return np.concatenate([np.asarray(p_B, float), [yaw], P.q_top])


def _valid_or_fail(P: _Problem, q: F64, what: str) -> None:
    if not P.flight.valid(q[None])[0]:
        raise _Failed(
            "path",
            f"{what} configuration invalid",
            f"the {what} configuration (base {np.round(q[:3], 3).tolist()} m, the arm at its top "
            f"point) collides or leaves the room for the peer's shape",
        )


def _shift(q: F64, yaw0: float) -> F64:
    """``q`` with its yaw the turn nearest ``yaw0``."""
    out = q.copy()
    out[3] = yaw0 + math.remainder(q[3] - yaw0, 2 * math.pi)
    return out


def _mission(P: _Problem) -> tuple[list[Piece], list[Manipulation]]:
    """Every leg planned and every task's pieces, in order (``_Failed`` at the first that
    cannot be)."""
    tasks = P.scene.tasks
    options = []
    for i in range(len(tasks)):
        found = _grasps(P, i)
        if not found:
            raise _Failed(
                "grasp",
                "no valid grasp configuration",
                f"no pre-grasp configuration of task {i} (at its yaw, the arm's point in the "
                "revised workspace) whose reach, grip and retract are clear",
                i,
            )
        options.append(found)
    q = _config(P, P.scene.start, tasks[0].yaw if tasks else 0.0)
    _valid_or_fail(P, q, "start")
    pieces: list[Piece] = []
    manipulations: list[Manipulation] = []
    for i, found in enumerate(options):
        goals = [_shift(g.q_pre, float(q[3])) for g in found]
        Q = _leg(P, q, goals, f"task {i}", i)
        pieces += _flight(P, Q)
        k = min(range(len(goals)), key=lambda j: float(np.linalg.norm(goals[j] - Q[-1])))
        g = found[k]
        g = _Grasp(g.index, float(goals[k][3]), g.base, g.e_grasp, g.e_pre, goals[k])
        arm = _task_pieces(P, g)
        manipulations.append(_manipulation(P, g, float(starts(pieces)[-1]), arm))
        pieces += arm
        q = goals[k]
    end = _config(P, P.scene.end, float(q[3]))
    _valid_or_fail(P, end, "end")
    if np.linalg.norm(end - q) > 1e-9:
        pieces += _flight(P, _leg(P, q, [end], "the end", None))
    return pieces, manipulations


def plan_peer(
    scene: Scene, planner: str = PEERS[0], budget_s: float = DEFAULT_BUDGET_S
) -> PeerPlan:
    """Plan ``scene`` with the OMPL peer ``planner`` (one of ``PEERS``) within ``budget_s`` [s] of
    planning, time-scale it and verify it (``verify_peer``)."""
    from .quality import flight_quality

    if planner not in PEERS:
        raise SceneError("--peer", "", f"{planner!r} is not a peer; choose from {', '.join(PEERS)}")
    ompl_modules()
    t0 = time.perf_counter()
    P = _problem(scene, planner, budget_s)
    try:
        pieces, manipulations = _mission(P)
    except _Failed as e:
        ms = (time.perf_counter() - t0) * 1e3
        timings = {"planning": ms, "total": ms}
        return PeerPlan("failed", e.failure, timings_ms=timings, stats={"legs": P.legs})
    samples = sample(pieces, P.params.sample_dt)
    t1 = time.perf_counter()
    report = verify_peer(scene, P.params, P.w_min, P.w_max, samples, manipulations)
    t2 = time.perf_counter()
    quality = flight_quality(samples, manipulations, P.params, scene.start, scene.end)
    failure = None
    if not report["ok"]:
        failed = sorted(k for k, c in report["checks"].items() if not c["ok"])
        failure = {
            "stage": "verify",
            "cause": "verifier: " + "+".join(failed),
            "reason": "; ".join(f"{k}: {report['checks'][k]['detail']}" for k in failed)[:400],
            "task": None,
        }
    timings = {"planning": (t1 - t0) * 1e3, "verify": (t2 - t1) * 1e3, "total": (t2 - t0) * 1e3}
    return PeerPlan(
        "ok" if report["ok"] else "failed",
        failure,
        samples,
        tuple(manipulations),
        report,
        quality,
        timings,
        {"legs": P.legs},
    )


# --------------------------------------------------------------------------- the suite's record
_WARM = False


def warm_up() -> None:
    """Once per process, before a peer's record is timed: OMPL's import and one small plan."""
    global _WARM
    if not _WARM:
        from .scenegen import generate_scene

        plan_peer(generate_scene(0, 0, density=0.0, room=4.0, max_tasks=1).scene, PEERS[0], 2.0)
        _WARM = True


def peer_record(item: dict[str, Any], scene: Scene) -> dict[str, Any]:
    """The suite's record (``suite.record_of``'s fields) of the peer ``item["planner"]``
    (``ompl:NAME``) on ``scene``: ``"planner": "ompl"``, ``"peer"`` its name; the fields of our
    planner's method (collision-loop iterations, base helps) are None or 0."""
    from .suite import RUN_ID, STATS_DIGITS

    def r(x: Any, digits: int = STATS_DIGITS) -> Any:
        return None if x is None else round(float(x), digits)

    warm_up()
    p = plan_peer(scene, item["planner"].split(":", 1)[1], float(item["peer_budget_s"]))
    q, v = p.quality or {}, p.verification or {}
    return {
        **{k: item[k] for k in ("key", "file", "source", "configuration", "ablation", "params")},
        "scene": item["scene_id"],
        "density": item["meta"].get("density"),
        "counts": item["meta"].get("counts"),
        "planner": "ompl",
        "peer": item["planner"],
        "status": p.status,
        "failure": None if p.failure is None else {**p.failure, "obstacle": None},
        **{k: r(q.get(k)) for k in ("flight_s", "bound_s", "bound_ratio", "duration_s")},
        "min_clearance_m": r(v.get("min_clearance_m")),
        "min_clearance_by_phase": {
            k: r(c) for k, c in (v.get("min_clearance_by_phase") or {}).items()
        },
        "verified": None if not v else bool(v.get("ok")),
        "failed_checks": sorted(k for k, c in (v.get("checks") or {}).items() if not c["ok"]),
        "collision_iterations": None,
        "collision_iterations_by_task": [],
        "colliding_tasks": 0,
        "collision_length_m": None,
        "base_helped_tasks": 0,
        "timing": {
            "legs": p.stats.get("legs", []),
            "planning_ms": r(p.timings_ms.get("total"), 3),
            "stages_ms": {k: r(t, 3) for k, t in p.timings_ms.items() if k != "total"},
            "worker": f"{socket.gethostname()}:{os.getpid()}",
            "run": RUN_ID,
        },
    }
