"""The one entry point: ``plan(scene) -> Plan`` (paper Sec. II-B, Fig. "structure").

Stages, each timed: workspace -> grasp positions -> grid -> path (A*) -> corridor -> base trajectory
-> end-effector trajectory with the collision loop -> samples -> verification. A ``PlanningError``
in any stage becomes a failed ``Plan`` that names the stage and cause and keeps every intermediate
computed so far (the studio draws them; the plan file records them).
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import corridor as corridor_mod
from .approach import Approach, BaseChoice, base_grasp_position, find_approach, helper_choices
from .base_trajectory import Cell, Leg, LegSolution, YawProfile, check_duration, solve_leg
from .collision import (
    LoopResult,
    ObstacleSet,
    colliding,
    collision_loop,
    local_obstacles,
    shape_vertices,
)
from .delta import DEFAULT_ARM
from .ee_trajectory import (
    EEQP,
    FAMILY_WORDS,
    EEProblem,
    YawFunction,
    ee_flight_states,
    fit_base,
    initial_condition,
    top_point,
)
from .errors import STAGES, Failure, Margin, PlanningError, point_words
from .frames import flatness_attitude, wrap_angle, yaw_matrix
from .grasp import check_grasp_clearance
from .grid import grid_from_scene
from .params import Params
from .plan import CorridorSpan, Manipulation, Phase, Plan, Samples, Verification
from .plan_cache import NO_CACHE, PlanCache, digest, frozen
from .quality import arm_bound, flight_quality
from .scene import Scene
from .search import plan_legs
from .trajectory import PiecewiseBezier, evaluate_pieces
from .workspace import revised_workspace

if TYPE_CHECKING:
    from .corridor import CorridorCell
    from .grid import OccupancyGrid
    from .polytope import Polytope
    from .workspace import RevisedWorkspace

CORRIDOR_POINT_SPACING = 0.5
"""Spacing of the obstacle face points the corridor sees, in grid cells. 0.5 gives a 3.5 cm margin;
1.0 quarters the points but doubles the margin (7.1 cm), which narrows the passages the A* must
find and made the path stage slower on the paper scenes than the corridor saved."""


class _Timer:
    def __init__(self) -> None:
        self.ms: dict[str, float] = {}
        self.current: list[str] = []

    @contextmanager
    def stage(self, name: str) -> Iterator[None]:
        t0 = time.perf_counter()
        self.current.append(name)
        try:
            yield
        finally:
            self.ms[name] = self.ms.get(name, 0.0) + (time.perf_counter() - t0) * 1e3
        self.current.pop()


def plan(
    scene: Scene,
    params: Params | None = None,
    *,
    avoidance: bool = True,
    base_helps: bool = True,
    cache: PlanCache | None = None,
) -> Plan:
    """Plan the whole task of ``scene``. ``params`` (default: the paper's) is overridden by the
    scene's own ``params``. ``avoidance=False`` runs the end-effector QP once, without the collision
    loop (for comparison, as in the paper's example 1). ``base_helps=False`` leaves the base where
    the paper puts it (``p_Bf``, the first valid approach, the task's yaw) even when the arm alone
    cannot clear an obstacle. ``cache`` (a ``plan_cache.PlanCache`` kept between calls) reuses the
    legs and arm phases whose inputs an edit left alone: the plan is the same as without it. Never
    raises for a valid scene."""
    cache = NO_CACHE if cache is None else cache
    t_all = time.perf_counter()
    params = scene.planner_params(params)
    result = _attempt(scene, params, avoidance, {}, cache)
    tries = 0
    if base_helps and avoidance and params.base_helps_candidates > 0:
        result, tries = _base_helps(scene, params, result, cache)
    timings = dict(result.timings_ms)
    timings["total"] = (time.perf_counter() - t_all) * 1e3
    if tries:
        timings["base_helps"] = timings["total"] - result.timings_ms.get("total", 0.0)
    return replace(result, timings_ms=timings)


_HELPABLE = {"grasp", "ee_trajectory", "collision", "verify"}


def _base_helps(scene: Scene, params: Params, first: Plan, cache: PlanCache) -> tuple[Plan, int]:
    """Beyond the paper (its conclusion names the limit): when a task fails because the arm alone
    cannot clear an obstacle, or no straight way in is clear, move the base: other approach
    directions, other base positions inside the manipulation polyhedron, other yaws within the
    task's ``yaw_tolerance_deg``. Among the candidates that verify, the one with the largest
    clearance near the task wins; each task that fails is helped in turn, keeping earlier choices.
    Returns the plan (the first one, its reason extended, when nothing helps) and the tries."""
    choices: dict[int, BaseChoice] = {}
    result, tries = first, 0
    helped: set[int] = set()
    while (k := _task_to_help(scene, result, helped)) is not None:
        assert result.failure is not None  # ``_task_to_help`` found a failed task
        helped.add(k)
        trials = _try_candidates(scene, params, k, choices, cache, tries)
        tries = trials.tries
        if not trials.verified and not trials.moved_on:
            return _nothing_helped(result, result.failure, tries), tries
        best, choices, note = _best_candidate(k, trials)
        result = _explain_choice(best, k, result.failure.reason, note, tries)
    return result, tries


def _task_to_help(scene: Scene, result: Plan, helped: set[int]) -> int | None:
    """The task whose failure the base-helps step takes on next, or None to stop: the plan did not
    fail at a task of a helpable stage, that task was helped already (or is not a task), or an
    obstacle reaches into the open gripper at the object itself while the yaw is fixed."""
    f = result.failure
    if f is None or f.stage not in _HELPABLE or f.task is None:
        return None
    k = f.task
    if k in helped or not 0 <= k < len(scene.tasks):
        return None
    if f.details.get("under_the_gripper") and scene.tasks[k].yaw_tolerance == 0.0:
        # the gripper itself meets it at the object: no base position or approach can help
        return None
    return k


@dataclass(frozen=True)
class _Trials:
    """The base-helps candidates tried for one task (``_try_candidates``): the plans that verified
    with their clearance near the task [m] and choices, those where the task cleared but a later
    one failed, and the tries so far (over every task helped)."""

    verified: tuple[tuple[float, Plan, dict[int, BaseChoice]], ...]
    moved_on: tuple[tuple[Plan, dict[int, BaseChoice]], ...]  # task k fixed, a later one fails
    tries: int


def _try_candidates(
    scene: Scene,
    params: Params,
    k: int,
    choices: dict[int, BaseChoice],
    cache: PlanCache,
    tries: int,
) -> _Trials:
    """Plan with each of ``helper_choices`` for task ``k`` (earlier tasks keep ``choices``), until
    three verify."""
    verified: list[tuple[float, Plan, dict[int, BaseChoice]]] = []
    moved_on: list[tuple[Plan, dict[int, BaseChoice]]] = []
    for cand in helper_choices(scene.tasks[k], params, choices.get(k, BaseChoice())):
        trial = {**choices, k: replace(cand, reason=f"base helps: {cand.reason}")}
        attempt = _attempt(scene, params, True, trial, cache)
        tries += 1
        if attempt.failure is None:
            verified.append((_near_task_clearance(attempt), attempt, trial))
            if len(verified) >= 3:
                break
        elif attempt.failure.task is not None and attempt.failure.task != k:
            moved_on.append((attempt, trial))
    return _Trials(tuple(verified), tuple(moved_on), tries)


def _best_candidate(k: int, trials: _Trials) -> tuple[Plan, dict[int, BaseChoice], str]:
    """The candidate kept for task ``k``, its choices and a note why: the verified one with the
    largest clearance near the task, else the first that moved on to a later task."""
    if trials.verified:
        clear, best, choices = max(trials.verified, key=lambda c: c[0])
        note = (
            f"{len(trials.verified)} of {trials.tries} candidates verified; "
            f"this one keeps the largest clearance near "
            f"the task ({clear:.3f} m)"
        )
        return best, choices, note
    best, choices = trials.moved_on[0]
    return best, choices, f"task {k} clears; another task still fails"


def _nothing_helped(result: Plan, failure: Failure, tries: int) -> Plan:
    """``result`` failed, its reason extended with the candidates tried in vain."""
    failure = replace(
        failure,
        reason=failure.reason
        + (
            f"; the base-helps step tried {tries} other base positions, approaches and "
            f"yaws: none verified"
        ),
        details={**failure.details, "base_helps_tried": tries},
    )
    return replace(result, status="failed", failure=failure)


def _explain_choice(best: Plan, k: int, paper_reason: str, note: str, tries: int) -> Plan:
    """``best`` with its manipulation ``k`` saying why the base moved (``paper_reason``: the failure
    with the paper's choice), the ``note`` and the tries."""
    mans = list(best.manipulations)
    # An attempt that failed at an earlier task (moved_on) has no manipulation k to annotate.
    if k < len(mans):
        why = (
            f"{mans[k].base_choice.get('reason', '')}, "
            f"because with the paper's choice: {paper_reason}"
        )
        mans[k] = replace(
            mans[k],
            base_choice={
                **mans[k].base_choice,
                "reason": why,
                "note": note,
                "candidates_tried": tries,
            },
        )
    return replace(best, manipulations=tuple(mans))


def _near_task_clearance(p: Plan) -> float:
    """The verifier's smallest clearance [m] near a task (else over the whole plan; inf if none)."""
    v: Mapping[str, Any] = p.verification or {}
    by = v.get("min_clearance_by_phase") or {}
    c = by.get("near_task", v.get("min_clearance_m"))
    return math.inf if c is None else float(c)


def _attempt(
    scene: Scene, params: Params, avoidance: bool, choices: dict[int, BaseChoice], cache: PlanCache
) -> Plan:
    """One plan of ``scene`` with the base ``choices``: the stages (``_run``) and the first failure,
    be it a stage's, a bug's (``_internal_failure``), the collision loop's or the verifier's."""
    timer = _Timer()
    done = _Progress()
    t_all = time.perf_counter()
    failure: Failure | None = None
    try:
        _run(scene, params, timer, done, avoidance, choices, cache)
    except PlanningError as e:
        failure = e.failure
    except Exception as e:  # a bug must not take the studio down: a failure of its stage
        failure = _internal_failure(e, timer)
    timer.ms["total"] = (time.perf_counter() - t_all) * 1e3
    verification = done.verification
    if failure is None and done.arm is not None and done.arm.failure is not None:
        failure = done.arm.failure  # the loop's own account names the obstacle and stretch
    if failure is None and verification is not None and not verification.ok:
        failure = _rejection(verification, done.manipulations)
    return Plan(
        status="failed" if failure else "ok",
        failure=failure,
        scene=scene,
        params=params,
        timings_ms=timer.ms,
        no_avoidance=not avoidance,
        **done.plan_fields(),
    )


def _internal_failure(e: Exception, timer: _Timer) -> Failure:
    """A bug ``e`` as a failure of the stage it happened in (the innermost timed one; "verify" when
    none is a planning stage). An interrupt that surfaced as ``e``'s cause is raised again."""
    cause = e.__cause__ or e.__context__
    if isinstance(cause, BaseException) and not isinstance(cause, Exception):
        # Ctrl-C or a SIGTERM handler's exit that surfaced in compiled code as a SystemError: it
        # must stop the command, not become a failed plan.
        raise cause from None
    stage = timer.current[-1] if timer.current and timer.current[-1] in STAGES else "verify"
    return Failure(
        stage,
        f"internal error in stage '{stage}': {type(e).__name__}: {e} "
        "(please report it with the scene file)",
        details={"internal": True},
    )


def _rejection(verification: Verification, manipulations: Sequence[Manipulation]) -> Failure:
    """The verifier's rejection as a failure: its failed checks in words, and the task whose window
    holds the worst collision, if one does."""
    bad = verification.failed
    details = "; ".join(f"{k}: {verification.checks[k].get('detail', '')}" for k in bad)
    task = _failing_task(verification, manipulations)
    return Failure(
        "verify",
        "the independent verifier rejected the plan: " + details,
        task=task,
        details={"failed_checks": bad},
    )


def _failing_task(
    verification: Mapping[str, Any], manipulations: Sequence[Manipulation]
) -> int | None:
    """The task whose near-task window holds the verifier's worst collision, if it is there."""
    c = verification["checks"].get("collision", {})
    t = c.get("at_t")
    if c.get("ok", True) or t is None:
        return None
    for m in manipulations:
        t0 = m.t_approach if m.t_approach is not None else m.t_B
        t1 = m.t_depart if m.t_depart is not None else m.t_retracted
        if t0 - 1e-9 <= t <= t1 + 1e-9:
            return m.index
    return None


# ------------------------------------------------------------------ stage results
@dataclass(frozen=True)
class _Grasps:
    """Per task: its yaw [rad], the base grasp position [m], the obstacles the arm's shape meets at
    the grasp pose, the way in and the way out (``approach.find_approach``)."""

    yaws: tuple[float, ...]
    positions: tuple[np.ndarray, ...]
    blocked: tuple[tuple[str, ...], ...]
    ins: tuple[Approach, ...]
    outs: tuple[Approach, ...]


@dataclass(frozen=True)
class _Paths:
    """The A* legs: the waypoints in pairs (start of leg, end of leg), the grid's statistics, the
    paths [m], and the free space the search used."""

    waypoints: np.ndarray
    grid_stats: dict[str, Any]
    paths: tuple[np.ndarray, ...]
    grid: OccupancyGrid
    free: np.ndarray


@dataclass(frozen=True)
class _Base:
    """The base trajectory, its yaw, the corridor spans with their times and the manipulations'
    timing (``_plan_base``)."""

    curve: PiecewiseBezier
    yaw: YawProfile
    spans: tuple[CorridorSpan, ...]
    manipulations: tuple[Manipulation, ...]


@dataclass(frozen=True)
class _Arm:
    """Reach and retract of every manipulation (``_plan_arm``): the manipulations with their arm
    timing and collision accounts, the EE curves ``(t0, t1, curve)``, and the collision failure the
    loop reported, if any."""

    manipulations: tuple[Manipulation, ...]
    pieces: tuple[tuple[float, float, PiecewiseBezier], ...]
    failure: Failure | None


@dataclass
class _Progress:
    """What the stages have produced so far, each stage's own result (a failed plan keeps them)."""

    workspace: RevisedWorkspace | None = None
    grasps: _Grasps | None = None
    paths: _Paths | None = None
    leg_cells: tuple[list[CorridorCell], ...] | None = None
    base: _Base | None = None
    arm: _Arm | None = None
    samples: Samples | None = None
    quality: dict[str, Any] | None = None
    verification: Verification | None = None

    @property
    def manipulations(self) -> tuple[Manipulation, ...]:
        return self.arm.manipulations if self.arm else self.base.manipulations if self.base else ()

    def plan_fields(self) -> dict[str, Any]:
        """The ``Plan`` fields the stages so far give."""
        ws, pa, base, arm = self.workspace, self.paths, self.base, self.arm
        return {
            "w_min": None if ws is None else np.asarray(ws.w_min, float),
            "w_max": None if ws is None else np.asarray(ws.w_max, float),
            "grid_stats": pa.grid_stats if pa else {},
            "waypoints": pa.waypoints if pa else None,
            "paths": pa.paths if pa else (),
            "corridor": base.spans if base else (),
            "manipulations": self.manipulations,
            "base": base.curve if base else None,
            "ee_pieces": arm.pieces if arm else (),
            "samples": self.samples,
            "verification": self.verification,
            "quality": self.quality,
        }


# ------------------------------------------------------------------------- stages
def _run(
    scene: Scene,
    params: Params,
    timer: _Timer,
    done: _Progress,
    avoidance: bool,
    choices: dict[int, BaseChoice],
    cache: PlanCache,
) -> None:
    """The stages in order, each result kept in ``done`` as soon as it exists."""
    with timer.stage("workspace"):
        done.workspace = ws = revised_workspace(params)
        w_min, w_max = np.asarray(ws.w_min, float), np.asarray(ws.w_max, float)
    fly = _fly_margins(scene, params)
    tasks = [f"the {t.kind} at {point_words(t.position)}" for t in scene.tasks]
    labels = ["start", *tasks, "end"]
    with timer.stage("grasp"):
        done.grasps = g = _grasp_stage(scene, params, choices, w_min, w_max, fly.clearance)
    rests = np.array([scene.start, *g.positions, scene.end], float)  # the base is at rest here
    with timer.stage("path"):
        # The legs' ends and the grid are kept if the search fails.
        done.paths = sp = _search_space(scene, params, timer, g, rests, fly.r_fly)
        done.paths = replace(sp, paths=_search_legs(sp, labels, fly.clearance, cache))
    with timer.stage("corridor"):
        done.leg_cells = cells = _corridor_stage(scene, params, done.paths, labels, fly, cache)
        manip = _manipulation_polytopes(scene, g, w_min, w_max)
    with timer.stage("base_trajectory"):
        reach = params.reach_time(_reach_travel(w_min, w_max))
        route = _Route(
            scene, params, rests, done.paths.paths, cells, manip, labels, reach, g, choices
        )
        done.base = base = _plan_base(route, cache)
    with timer.stage("ee_trajectory"):
        done.arm = arm = _plan_arm(
            scene, params, base, w_min, w_max, avoidance, list(g.blocked), cache
        )
    with timer.stage("samples"):
        done.samples = samples = _samples(
            params, base.curve, base.yaw, arm.manipulations, arm.pieces, w_min, w_max
        )
        done.quality = flight_quality(samples, arm.manipulations, params, scene.start, scene.end)
    with timer.stage("verify"):
        done.verification = _verify_stage(scene, params, w_min, w_max, samples, base, arm)


@dataclass(frozen=True)
class _FlyMargins:
    """The clearances of the flight (``_fly_margins``): the face-point spacing ``h`` [m], the
    ``margin = h / sqrt(2)`` [m] it costs, the radius ``r_fly = r_S + margin`` [m] the A* and the
    hover points keep, and what the A* keeps from every box, in parts."""

    h: float
    margin: float
    r_fly: float
    clearance: Margin


def _fly_margins(scene: Scene, params: Params) -> _FlyMargins:
    """The corridor treats the obstacles as points on their faces, ``h`` apart; any face point is
    within ``margin = h / sqrt(2)`` of one, so the flying sphere needs ``r_S + margin`` of clearance
    from the points everywhere: the A* inflation and the hover points use the same radius."""
    h = CORRIDOR_POINT_SPACING * scene.resolution
    margin = h / np.sqrt(2.0)
    r_fly = params.r_S + margin
    # In parts, so that a failure can say why it is not r_S.
    clearance = Margin(
        (
            ("the robot's sphere r_S", params.r_S),
            (f"half the diagonal of the {h:g} m face-point lattice", margin),
            ("the corridor overlap radius", params.corridor_overlap_radius),
        )
    )
    return _FlyMargins(h, margin, r_fly, clearance)


def _manipulation_polytopes(
    scene: Scene, g: _Grasps, w_min: NDArray[np.float64], w_max: NDArray[np.float64]
) -> list[Polytope]:
    """Per task, the base positions [m] from which the EE reaches the object at the task's yaw
    (``corridor.manipulation_polytope``): the base holds inside it during the grip."""
    return [
        corridor_mod.manipulation_polytope(np.asarray(t.position), g.yaws[i], w_min, w_max)
        for i, t in enumerate(scene.tasks)
    ]


def _reach_travel(w_min: NDArray[np.float64], w_max: NDArray[np.float64]) -> float:
    """The EE's travel in the world over a reach [m]: the arm travels from its top point to the
    workspace centre relative to the base, and the base comes in while it does (about the sum)."""
    return (
        float(np.linalg.norm(top_point(w_min, w_max) - 0.5 * (w_min + w_max))) + REACH_BASE_TRAVEL
    )


def _verify_stage(
    scene: Scene,
    params: Params,
    w_min: NDArray[np.float64],
    w_max: NDArray[np.float64],
    samples: Samples,
    base: _Base,
    arm: _Arm,
) -> Verification:
    """The independent verifier (``verify.verify``) on the samples, the manipulations, the corridor
    spans and the base curve."""
    from .verify import verify

    return Verification(
        verify(
            scene,
            params,
            w_min,
            w_max,
            samples,
            arm.manipulations,
            base.spans,
            base_trajectory=base.curve,
        )
    )


def _grasp_stage(
    scene: Scene,
    params: Params,
    choices: dict[int, BaseChoice],
    w_min: NDArray[np.float64],
    w_max: NDArray[np.float64],
    clearance: Margin,
) -> _Grasps:
    """Near a task the robot is its real shape (approach.py): the flight ends at a hover point where
    the sphere is clear, and the base flies straight in from there (docs/deviations.md)."""
    p_top = top_point(w_min, w_max)
    chosen = [choices.get(i, BaseChoice()).yaw for i in range(len(scene.tasks))]
    yaws = [t.yaw if y is None else y for t, y in zip(scene.tasks, chosen)]
    grasp = [
        base_grasp_position(
            np.asarray(t.position), yaws[i], w_min, w_max, choices.get(i, BaseChoice()).offset
        )
        for i, t in enumerate(scene.tasks)
    ]
    rests = [np.asarray(scene.start, float)] + grasp + [np.asarray(scene.end, float)]
    # The hover point is an A* waypoint: clear of the inflated grid by a cell more.
    r_hover = Margin(clearance.parts + (("a grid cell", scene.resolution),))
    ins: list[Approach] = []
    outs: list[Approach] = []
    blocked: list[tuple[str, ...]] = []
    for i in range(len(scene.tasks)):
        blocked.append(check_grasp_clearance(scene, i, grasp[i], params, yaws[i]))
        rank = choices.get(i, BaseChoice()).direction_rank
        way = _GraspPose(i, grasp[i], yaws[i], p_top, r_hover, blocked[i])
        ins.append(_way(scene, params, way, rests[i], rank, "approach"))
        # Coming from and going to the same place (start == end, say): the same way out.
        same = rank == 0 and np.allclose(
            rests[i + 2][:2] - grasp[i][:2], rests[i][:2] - grasp[i][:2]
        )
        outs.append(ins[i] if same else _way(scene, params, way, rests[i + 2], 0, "leave"))
    return _Grasps(tuple(yaws), tuple(grasp), tuple(blocked), tuple(ins), tuple(outs))


@dataclass(frozen=True)
class _GraspPose:
    """Task ``index``'s grasp pose as ``_way`` reads it: the base grasp position [m], the yaw [rad],
    the EE's top point in the body frame [m], the hover points' clearance and the obstacles the
    arm's shape meets there."""

    index: int
    position: NDArray[np.float64]
    yaw: float
    p_top: NDArray[np.float64]
    r_hover: Margin
    blocked: tuple[str, ...]


def _way(
    scene: Scene, params: Params, pose: _GraspPose, rest: NDArray[np.float64], rank: int, what: str
) -> Approach:
    """The straight way into (``what == "approach"``, from ``rest``) or out of (``"leave"``, towards
    ``rest``) the grasp pose, the ``rank``-th clear direction (``approach.find_approach``)."""
    return find_approach(
        scene,
        pose.index,
        pose.position,
        pose.yaw,
        rest,
        pose.p_top,
        params,
        pose.r_hover,
        rank,
        what,
        pose.blocked,
    )


def _search_space(
    scene: Scene, params: Params, timer: _Timer, g: _Grasps, rests: np.ndarray, r_fly: float
) -> _Paths:
    """The A* legs' ends (start -> hover of task 0, departure point of task i -> hover of task
    i + 1, ...), the grid and its free space; no paths yet."""
    n = len(scene.tasks)
    leg_ends = [
        (rests[0] if i == 0 else g.outs[i - 1].p_H, rests[-1] if i == n else g.ins[i].p_H)
        for i in range(n + 1)
    ]
    waypoints = np.array([p for pair in leg_ends for p in pair], float)
    with timer.stage("grid"):
        grid = grid_from_scene(scene)
        free = _free_space(scene, params, grid, waypoints, r_fly)
    return _Paths(waypoints, grid.stats(), (), grid, free)


def _search_legs(
    sp: _Paths, labels: list[str], clearance: Margin, cache: PlanCache
) -> tuple[np.ndarray, ...]:
    """One A* path per leg between consecutive pairs of ``sp.waypoints``."""
    grid, free, n = sp.grid, sp.free, len(sp.waypoints) // 2 - 1
    free_key = digest(free, grid.origin, grid.resolution)
    paths: list[np.ndarray] = []
    for li in range(n + 1):
        a, b = sp.waypoints[2 * li], sp.waypoints[2 * li + 1]
        la = labels[li] if li == 0 else f"the departure from {labels[li]}"
        lb = labels[li + 1] if li == n else f"the hover point above {labels[li + 1]}"
        # A success reads the free mask and, at the two ends, the occupancy (a failure is not kept).
        ends_occupied = [
            bool(grid.occupied[grid.index_of(p)]) if grid.contains(p) else None for p in (a, b)
        ]
        key = digest("path", free_key, a, b, la, lb, clearance.parts, ends_occupied)
        paths += cache.get(
            "path",
            key,
            lambda: [
                frozen(q) for q in plan_legs(grid, free, [a, b], [la, lb], robot_radius=clearance)
            ],
        )
    return tuple(paths)


def _corridor_stage(
    scene: Scene,
    params: Params,
    pa: _Paths,
    labels: list[str],
    fly: _FlyMargins,
    cache: PlanCache,
) -> tuple[list[CorridorCell], ...]:
    """The corridor cells of every leg (``corridor.decompose``); a cell too thin for the robot's
    sphere fails the stage, naming the leg and the place."""
    faces = _face_points(pa.grid, fly.h)
    leg_cells: list[list[CorridorCell]] = []
    for li, path in enumerate(pa.paths):
        if len(path) < 2 or np.linalg.norm(path[-1] - path[0]) < 1e-9:
            leg_cells.append([])
            continue
        cells = _leg_corridor(scene, params, path, faces, fly.margin, cache)
        for c in cells:
            if c.deficit > 1e-9:
                raise PlanningError(
                    "corridor",
                    f"the corridor around {labels[li]} -> {labels[li + 1]} is too thin for the "
                    f"robot sphere near {point_words(c.segment[0])} (short by {c.deficit:.3f} m)",
                    point=tuple(c.segment[0]),
                )
        leg_cells.append(cells)
    return tuple(leg_cells)


@dataclass(frozen=True)
class _FacePoints:
    """The obstacles as the corridor sees them: points on their faces ``h`` apart [m], the box each
    belongs to (so that a failure can name the obstacles), the boxes' names, and a digest of all
    three for the corridor's cache key."""

    points: np.ndarray
    owners: np.ndarray
    names: tuple[str, ...]
    key: bytes


def _face_points(grid: OccupancyGrid, h: float) -> _FacePoints:
    """The face points of ``grid``'s obstacles, ``h`` [m] apart (``grid.surface_points``)."""
    points = grid.surface_points(h)
    owners = grid.surface_point_owners(h)
    key = digest(points, owners, grid.obstacle_names)
    return _FacePoints(points, owners, tuple(grid.obstacle_names), key)


def _leg_corridor(
    scene: Scene,
    params: Params,
    path: np.ndarray,
    faces: _FacePoints,
    margin: float,
    cache: PlanCache,
) -> list[CorridorCell]:
    """The corridor cells around one leg's A* ``path`` (``corridor.decompose``), through the cache
    under everything ``decompose`` reads but the owners and names (they only word a failure)."""
    # decompose() adds sqrt(3)/2 * voxel to the radius: pass the voxel that makes it ``margin``.
    voxel = 2.0 * margin / np.sqrt(3.0)
    # Any: the room's bounds are tuples, which corridor.decompose takes though its annotation
    # says np.ndarray
    args: tuple[Any, ...] = (
        path,
        faces.points,
        scene.bounds.min,
        scene.bounds.max,
        params.r_S,
        voxel,
    )
    kw: dict[str, Any] = {
        "local_box": params.corridor_local_box,
        "overlap_radius": params.corridor_overlap_radius,
        "point_owner": faces.owners,
        "obstacle_names": faces.names,
    }
    key = digest(
        "corridor",
        path,
        faces.key,
        *args[2:],
        {k: v for k, v in kw.items() if k not in ("point_owner", "obstacle_names")},
    )
    return cache.get("corridor", key, lambda: corridor_mod.decompose(*args, **kw))


FIRST_WINDOW = 1.3
"""The first arm window tried, as a multiple of the EE's per-axis bound (the QPs become feasible at
about 1.29 times it on the paper's scenes, with the limits on 4 de Casteljau pieces)."""
WINDOW_GROWTH = 1.2
"""Factor by which an arm window grows when its QP is infeasible, its retracted stretch touches
something, or the collision loop could not clear it."""
QUICK_LOOP_ITERATIONS = 6
"""Collision-loop iterations an arm window shorter than its tube gets before a longer one is
tried."""


def warm_up() -> None:
    """Load every compiled kernel (the grid, the A*, the corridor, the collision cull) from numba's
    cache, or compile it once, so the first plan after start-up does not pay for it."""
    from . import collision_kernel, corridor_kernel, grid, search

    grid.warm_up()
    search.warm_up()
    corridor_kernel.warm_up()
    collision_kernel.warm_up()


REACH_BASE_TRAVEL = 0.08
"""How far [m] the reach time allows the base to come in while the arm reaches (with the arm's own
travel, it sets ``Params.reach_time``)."""


def _free_space(
    scene: Scene, params: Params, grid: OccupancyGrid, waypoints: np.ndarray, r_fly: float
) -> np.ndarray:
    """Cells the A* may use: clear of every box by ``r_fly`` plus the corridor overlap radius (so
    consecutive cells can share a ball), and of the room's walls, floor and ceiling by ``r_S``."""
    free: NDArray[np.bool_] = ~grid.inflate_exact(r_fly + params.corridor_overlap_radius)
    centres = [
        grid.origin[a] + (np.arange(grid.shape[a]) + 0.5) * grid.resolution for a in range(3)
    ]
    lo, hi = np.asarray(scene.bounds.min), np.asarray(scene.bounds.max)
    for a in range(3):
        idx = [slice(None)] * 3
        idx[a] = (centres[a] < lo[a] + params.r_S) | (centres[a] > hi[a] - params.r_S)
        free[tuple(idx)] = False
    for rest, name in ((scene.start, "start"), (scene.end, "end")):
        w = np.asarray(rest, float)
        if np.any(w < lo + params.r_S - 1e-9) or np.any(w > hi - params.r_S + 1e-9):
            raise PlanningError(
                "path",
                f"the {name} {point_words(w)} is closer than the robot radius "
                f"{params.r_S:.2f} m to the room's walls, floor or ceiling",
                point=tuple(float(x) for x in w),
            )
    # A waypoint whose own clearance is enough may sit in a cell whose centre is not: free that
    # cell so the search starts from the exact point (the corridor checks the segments again).
    for w in waypoints:
        inside = np.all(w >= lo + params.r_S) and np.all(w <= hi - params.r_S)
        if inside and grid.contains(w) and grid.nearest_obstacle(w)[1] >= r_fly:
            free[grid.index_of(w)] = True
    return free


@dataclass(frozen=True)
class _Route:
    """What the base trajectory flies through (``_plan_base``): the rests [m] (start, the base grasp
    positions, end), each leg's A* path [m], corridor cells and label, each task's manipulation
    polyhedron, ways in and out and base choice, and the shortest reach [s]. Leg ``li`` runs from
    rest ``li`` to rest ``li + 1``: out of task ``li - 1``, into task ``li``."""

    scene: Scene
    params: Params
    rests: NDArray[np.float64]
    paths: tuple[np.ndarray, ...]
    leg_cells: tuple[list[CorridorCell], ...]
    manip: list[Polytope]
    labels: list[str]
    reach: float
    g: _Grasps
    choices: dict[int, BaseChoice]

    def prev_task(self, li: int) -> int | None:
        """The task leg ``li`` leaves, if any."""
        return li - 1 if li >= 1 else None

    def next_task(self, li: int) -> int | None:
        """The task leg ``li`` flies to, if any."""
        return li if li < len(self.scene.tasks) else None

    def leg_name(self, li: int) -> str:
        """Leg ``li`` in words (failures quote it)."""
        return f"{self.labels[li]} -> {self.labels[li + 1]}"


@dataclass(frozen=True)
class _Flown:
    """The base's flight so far, leg by leg (``_plan_base``): where it ends in time ``t`` [s] and
    its yaw there [rad], the curve's parts, the corridor spans with their times, the manipulations
    (their retract still open), the yaw turns ``(t0, t1, psi0, psi1)`` [s, rad], and per task the
    time [s] the base leaves its departure tube, known once the leg after it is flown."""

    t: float
    yaw: float
    parts: tuple[PiecewiseBezier, ...] = ()
    spans: tuple[CorridorSpan, ...] = ()
    manipulations: tuple[Manipulation, ...] = ()
    yaw_pieces: tuple[tuple[float, float, float, float], ...] = ()
    t_depart: Mapping[int, float] = field(default_factory=dict)


def _plan_base(route: _Route, cache: PlanCache) -> _Base:
    """One QP per leg, joined by the holds at the grasps (Sec. IV, docs/deviations.md): returns the
    base curve, its yaw profile, the corridor spans with their times and the manipulations' timing.

    A leg into task ``i`` ends with one segment in its approach tube: the base flies in from the
    hover point, for at least ``reach`` [s], while the arm reaches (one Bezier segment, so the EE
    QP's fit of the base is exact); a leg out of it starts with one segment in its departure tube,
    flown while the arm retracts. So the arm works over the whole window in which the robot is its
    real shape, ``[t_approach, t_depart] = [t_B, t_retracted]``; the grasp cone holds over the last
    ``(1 - tau_C) reach`` seconds of the reach (``t_cone_reach``) and the first of the retract."""
    g = route.g
    flown = _Flown(t=0.0, yaw=g.yaws[0] if g.yaws else 0.0)
    for li in range(len(route.paths)):
        leg = _leg(route, li)
        if leg is None:  # start == end with nothing to do
            continue
        sol = _solved_leg(leg, route.params, route.leg_name(li), flown.t, cache)
        curve = sol.curve.shifted(flown.t)
        flown = _fly_leg(route, flown, li, leg, sol, curve)
        k = route.next_task(li)
        if k is not None:
            flown = _at_task(route, flown, li, k, float(curve.knots[-2]))
    return _finish_base(route, flown)


def _leg(route: _Route, li: int) -> Leg | None:
    """Leg ``li`` from rest to rest as ``solve_leg`` takes it (None when it has no cell): the
    departure tube of the task before it, the corridor's moving cells around the A* path, the
    approach tube of the task after it; each tube lasts at least ``reach`` [s] and starts at its
    hover point."""
    prev_task, next_task = route.prev_task(li), route.next_task(li)
    rests, reach = route.rests, route.reach
    cells: list[Cell] = []
    minimum: dict[int, float] = {}
    via: dict[int, np.ndarray] = {}
    polyline = [np.asarray(p, float) for p in route.paths[li]]
    if prev_task is not None:  # the way out while the arm retracts, in the departure tube
        out = route.g.outs[prev_task]
        minimum[len(cells)] = reach
        cells.append(Cell(out.A, out.b, "approach", prev_task))
        via[len(cells)] = out.p_H
        polyline = [rests[li]] + polyline
    cells += [Cell(c.polytope.A, c.polytope.b, "moving") for c in route.leg_cells[li]]
    if next_task is not None:  # the way in while the arm reaches, in the approach tube
        way_in = route.g.ins[next_task]
        minimum[len(cells)] = reach
        via[len(cells)] = way_in.p_H
        cells.append(Cell(way_in.A, way_in.b, "approach", next_task))
        polyline = polyline + [rests[li + 1]]
    if not cells:
        return None
    return Leg(
        rests[li],
        rests[li + 1],
        tuple(cells),
        _dedupe(np.array(polyline)),
        min_durations=minimum,
        via={k: v for k, v in via.items() if k < len(cells)},
    )


def _solved_leg(leg: Leg, params: Params, name: str, t: float, cache: PlanCache) -> LegSolution:
    """``solve_leg`` through the cache: solved from ``t = 0`` and kept so, flown from ``t`` [s] (the
    same solution whenever the leg starts), so the plan's length limit is checked at ``t``."""
    sol = cache.get("leg", _leg_key(leg, params, name), lambda: solve_leg(leg, params, 0.0, name))
    check_duration(t + sol.longest_tried, params, name)
    return sol


def _fly_leg(
    route: _Route, flown: _Flown, li: int, leg: Leg, sol: LegSolution, curve: PiecewiseBezier
) -> _Flown:
    """``flown`` followed by leg ``li`` (``curve``: its solution ``sol`` flown from ``flown.t``):
    its cells' spans, its yaw turn (over the moving cells only: the yaw is constant near a task, and
    a leg without a moving cell cannot turn) and the departure time of the task before it."""
    prev_task, next_task = route.prev_task(li), route.next_task(li)
    spans = (*flown.spans, *_leg_spans(leg, sol, curve, li))
    i0 = 1 if prev_task is not None else 0
    i1 = len(sol.cells) - (1 if next_task is not None else 0)
    yaw_next = route.g.yaws[next_task] if next_task is not None else flown.yaw
    yaw_target = flown.yaw + wrap_angle(yaw_next - flown.yaw)
    yaw_pieces = flown.yaw_pieces
    if i1 > i0:
        turn = (float(curve.knots[i0]), float(curve.knots[i1]), flown.yaw, yaw_target)
        yaw_pieces = (*yaw_pieces, turn)
    elif abs(yaw_target - flown.yaw) > 1e-12:
        raise PlanningError(
            "base_trajectory",
            f"no moving stage between {route.labels[li]} and {route.labels[li + 1]} "
            "to turn the base's yaw in",
            task=next_task,
        )
    t_depart = dict(flown.t_depart)
    if prev_task is not None:
        t_depart[prev_task] = float(curve.knots[1])
    return replace(
        flown,
        t=curve.t_end,
        yaw=yaw_target,
        parts=(*flown.parts, curve),
        spans=spans,
        yaw_pieces=yaw_pieces,
        t_depart=t_depart,
    )


def _leg_spans(
    leg: Leg, sol: LegSolution, curve: PiecewiseBezier, li: int
) -> tuple[CorridorSpan, ...]:
    """One span per cell of leg ``li`` over all its segments of ``curve`` (a moving cell may hold an
    accelerate, a cruise and a brake segment)."""
    owner = np.asarray(sol.cell_of_segment)
    spans: list[CorridorSpan] = []
    for k, cell in enumerate(leg.cells):
        segs = np.flatnonzero(owner == k)
        spans.append(
            CorridorSpan(
                cell.A,
                cell.b,
                float(curve.knots[segs[0]]),
                float(curve.knots[segs[-1] + 1]),
                cell.kind,
                li,
                cell.task,
            )
        )
    return tuple(spans)


def _at_task(route: _Route, flown: _Flown, li: int, k: int, t_approach: float) -> _Flown:
    """``flown`` followed by the hold at task ``k``'s grasp position for ``t_grip`` [s] (its span
    the manipulation polyhedron), and the manipulation, entered into its approach tube at
    ``t_approach`` [s]."""
    params, rest, manip = route.params, route.rests[li + 1], route.manip[k]
    t_G = flown.t
    hold = PiecewiseBezier.hold(rest, t_G, t_G + params.t_grip, params.base_degree)
    span = CorridorSpan(manip.A, manip.b, t_G, t_G + params.t_grip, "manipulation", li, k)
    t = t_G + params.t_grip
    m = _manipulation(route, k, rest, t_approach, t_G, t)
    return replace(
        flown,
        t=t,
        parts=(*flown.parts, hold),
        spans=(*flown.spans, span),
        manipulations=(*flown.manipulations, m),
    )


def _manipulation(
    route: _Route, k: int, rest: NDArray[np.float64], t_approach: float, t_G: float, t: float
) -> Manipulation:
    """Task ``k`` as the base flies it: into its approach tube at ``t_approach`` [s], at rest at
    ``rest`` [m] over the grip ``[t_G, t]`` [s], the grasp cone ``(1 - tau_C) reach`` [s] either
    side of the grip; ``t_retracted`` is set once the leg after it is flown (``_finish_base``)."""
    params, reach, g = route.params, route.reach, route.g
    task, way_in, way_out = route.scene.tasks[k], g.ins[k], g.outs[k]
    return Manipulation(
        index=k,
        kind=task.kind,
        position=np.asarray(task.position, float),
        yaw=g.yaws[k],
        base_position=rest,
        t_B=t_approach,
        t_G=t_G,
        t_grip=params.t_grip,
        t_retracted=math.nan,
        t_approach=t_approach,
        t_cone_reach=t_G - (1.0 - params.tau_C) * reach,
        t_cone_retract=t + (1.0 - params.tau_C) * reach,
        hover_point=way_in.p_H,
        depart_point=way_out.p_H,
        approach_direction=way_in.direction,
        depart_direction=way_out.direction,
        base_choice={
            **route.choices.get(k, BaseChoice()).describe(),
            "base_position": [float(x) for x in rest],
            "approach_direction": [float(x) for x in way_in.direction],
            "approach_clearance_m": way_in.clearance,
            "depart_clearance_m": way_out.clearance,
            "approach_arm_sweep_m": way_in.arm_clearance,
            "depart_arm_sweep_m": way_out.arm_clearance,
        },
    )


def _finish_base(route: _Route, flown: _Flown) -> _Base:
    """The base of the whole flight: its curve (a hold at the start when it never moves), its yaw
    profile, and the manipulations with their retract, which lasts the flight out along the
    departure tube (known from the next leg)."""
    manipulations = [
        replace(m, t_retracted=flown.t_depart[m.index], t_depart=flown.t_depart[m.index])
        for m in flown.manipulations
    ]
    parts = list(flown.parts)
    if not parts:
        parts.append(PiecewiseBezier.hold(route.rests[0], 0.0, 1.0, route.params.base_degree))
    base = PiecewiseBezier.concatenate(parts)
    turns = flown.yaw_pieces if flown.yaw_pieces else ((0.0, 0.0, flown.yaw, flown.yaw),)
    yaw = YawProfile(np.array(turns, float))
    return _Base(base, yaw, flown.spans, tuple(manipulations))


def _leg_key(leg: Leg, params: Params, name: str) -> bytes:
    """Everything ``solve_leg`` reads (the name appears in its messages)."""
    return digest(
        "leg",
        leg.p_start,
        leg.p_end,
        [(c.A, c.b, c.kind, c.task) for c in leg.cells],
        leg.path,
        leg.fixed_durations,
        leg.min_durations,
        leg.via,
        params,
        name,
    )


def _dedupe(polyline: np.ndarray) -> np.ndarray:
    """``polyline`` without repeated points (at least its first two)."""
    keep = [0] + [
        i for i in range(1, len(polyline)) if np.linalg.norm(polyline[i] - polyline[i - 1]) > 1e-9
    ]
    return polyline[keep] if len(keep) > 1 else polyline[:2]


def _plan_arm(
    scene: Scene,
    params: Params,
    flight: _Base,
    w_min: NDArray[np.float64],
    w_max: NDArray[np.float64],
    avoidance: bool,
    blocked: list[tuple[str, ...]],
    cache: PlanCache,
) -> _Arm:
    """Reach and retract of every manipulation: EE QP plus the collision loop (Sec. V).

    ``blocked[i]`` names the obstacles the shape polyhedron meets at task ``i``'s grasp pose: no
    iteration can clear those, so that task gets one QP and a failure that says why."""
    p_top = top_point(w_min, w_max)
    # A window shorter than its tube gets a few collision-loop iterations, the whole tube all of
    # them.
    quick = params.model_copy(
        update={
            "collision_max_iterations": min(QUICK_LOOP_ITERATIONS, params.collision_max_iterations)
        }
    )
    arm_in = _ArmInputs(flight.curve, flight.yaw, params, quick, w_min, w_max, p_top, avoidance)
    pieces: list[tuple[float, float, PiecewiseBezier]] = []
    done: list[Manipulation] = []
    failure: Failure | None = None
    for m in flight.manipulations:
        obs = _arm_obstacles(scene, params, flight.curve, m)
        phases: list[_ArmPhase] = []
        for phase in ("reach", "retract"):
            ph = _cached_phase(arm_in, phase, m, obs, blocked[m.index], cache)
            pieces.append((ph.t0, ph.t1, ph.curve))
            phases.append(ph)
            if not ph.loop.collision_free and avoidance and failure is None:
                failure = _collision_failure(scene, params, m, phase, ph.loop, blocked[m.index])
        done.append(_with_arm(m, obs, phases[0], phases[1]))
    return _Arm(tuple(done), tuple(pieces), failure)


@dataclass(frozen=True)
class _ArmInputs:
    """What every reach and retract reads besides its manipulation (``_plan_arm``): the base curve
    and its yaw, the parameters (``quick``: with the few collision-loop iterations a window shorter
    than its tube gets), the revised workspace [m], the EE's top point in the body frame [m], and
    whether the collision loop avoids obstacles."""

    base: PiecewiseBezier
    yaw: YawProfile
    params: Params
    quick: Params
    w_min: NDArray[np.float64]
    w_max: NDArray[np.float64]
    p_top: NDArray[np.float64]
    avoidance: bool


def _cached_phase(
    a: _ArmInputs,
    phase: str,
    m: Manipulation,
    obs: ObstacleSet,
    blocked: tuple[str, ...],
    cache: PlanCache,
) -> _ArmPhase:
    """The ``phase`` of ``m`` (``_arm_phase``) through the cache, under ``_arm_key``; no collision
    loop can clear a ``blocked`` grasp pose, so it gets one QP."""
    key = _arm_key(phase, a.base, a.yaw, m, obs, a.params, a.w_min, a.w_max, a.avoidance, blocked)
    return cache.get(
        "arm",
        key,
        lambda: _arm_phase(
            phase,
            a.base,
            a.yaw,
            m,
            obs,
            a.params,
            a.quick,
            a.w_min,
            a.w_max,
            a.p_top,
            a.avoidance and not blocked,
        ),
    )


def _arm_obstacles(
    scene: Scene, params: Params, base: PiecewiseBezier, m: Manipulation
) -> ObstacleSet:
    """Everything the arm's shape can touch during ``m``: the boxes within ``l_S + r_S`` [m] of the
    base over the reach and the retract, or of the object (a mesh as its cover of boxes, each named
    after it)."""
    # set for every manipulation by ``_plan_base``
    assert m.t_approach is not None and m.t_depart is not None
    t_rel = m.t_G + m.t_grip
    window = np.concatenate(
        [np.linspace(m.t_approach, m.t_G, 50), np.linspace(t_rel, m.t_depart, 50)]
    )
    boxes = scene.planning_boxes()
    near = _segments_near(base, m.t_approach, m.t_depart)  # the same values, fewer segments
    local = local_obstacles(
        boxes, np.vstack([near.evaluate(window), m.position[None]]), params.l_S + params.r_S
    )
    return ObstacleSet(boxes, local)


def _collision_failure(
    scene: Scene,
    params: Params,
    m: Manipulation,
    phase: str,
    res: LoopResult,
    blocked: tuple[str, ...],
) -> Failure:
    """The collision the loop left in the ``phase`` of ``m``, naming the worst obstacle and why no
    arm motion avoided it (``blocked``: what the shape meets at the grasp pose itself)."""
    worst = (blocked or res.colliding or (None,))[0]
    why = (
        f"at the grasp pose itself the arm's shape polyhedron overlaps {worst!r}, "
        f"so no arm motion "
        f"can avoid it"
        if blocked
        else f"after {res.iterations} collision-loop iterations"
    )
    what = f"the {phase} of the {m.kind} at {point_words(m.position)} (task {m.index})"
    return Failure(
        "collision",
        f"the arm collides with obstacle {worst!r} over "
        f"{res.collision_length:.3f} m during {what}: {why}",
        obstacle=worst,
        task=m.index,
        point=(float(m.position[0]), float(m.position[1]), float(m.position[2])),
        details={
            "colliding": list(res.colliding),
            "under_the_gripper": _under_gripper(scene, m, params),
        },
    )


def _with_arm(
    m: Manipulation, obs: ObstacleSet, reach: _ArmPhase, retract: _ArmPhase
) -> Manipulation:
    """``m`` with its arm timing (the reach from ``t_B``, retracted at ``t_retracted``, the grasp
    cone's times [s]) and the collision loop's account of both phases, summed."""
    stats: dict[str, Any] = {"local_map": list(dict.fromkeys(obs.names))}
    total_len, iters, free = 0.0, 0, True
    met: set[str] = set()
    mirrors: list[tuple[float, float, float]] = []
    stretches: list[dict[str, Any]] = []
    for phase, ph in (("reach", reach), ("retract", retract)):
        res = ph.loop
        iters += res.iterations
        total_len += res.collision_length
        met |= set(res.colliding)
        mirrors += list(res.mirrors)
        stretches += list(res.stretches)
        free &= res.collision_free
        stats[phase] = _phase_stats(ph)
    return replace(
        m,
        t_B=reach.t0,
        t_retracted=retract.t1,
        t_cone_reach=m.t_G - reach.cone_time,
        t_cone_retract=m.t_G + m.t_grip + retract.cone_time,
        collision_iterations=iters,
        collision_free=free,
        collision_length_m=total_len,
        colliding_obstacles=tuple(sorted(met)),
        mirror_points=tuple(mirrors),
        collision_stretches=tuple(stretches),
        ee_stats=stats,
    )


def _phase_stats(ph: _ArmPhase) -> dict[str, Any]:
    """One phase's account in the plan file: the loop's iterations and timings [ms], the fit error
    of the base [m], the collision length [m], the obstacles met, the multipliers and the history
    of the collision length [m]."""
    res = ph.loop
    return {
        "iterations": res.iterations,
        "qp_ms": round(res.qp_ms, 3),
        "check_ms": round(res.check_ms, 3),
        "fit_error_m": ph.fit_error,
        "collision_length_m": res.collision_length,
        "colliding": list(res.colliding),
        "lambdas": list(res.lambdas),
        "history_m": list(res.history),
    }


@dataclass(frozen=True)
class _ArmPhase:
    """One reach or retract: its window [s], the EE curve, the collision loop's account."""

    t0: float
    t1: float
    curve: PiecewiseBezier
    loop: LoopResult
    cone_time: float
    fit_error: float


def _arm_phase(
    phase: str,
    base: PiecewiseBezier,
    yaw: YawProfile,
    m: Manipulation,
    obs: ObstacleSet,
    params: Params,
    quick: Params,
    w_min: NDArray[np.float64],
    w_max: NDArray[np.float64],
    p_top: NDArray[np.float64],
    loop_avoid: bool,
) -> _ArmPhase:
    """The reach (``phase == "reach"``) or the retract of manipulation ``m``: the shortest window
    whose EE QP is feasible and whose collision loop clears it (Sec. V). Reads the base and its yaw
    over the phase's tube only (``_arm_key`` lists what it reads)."""
    assert m.t_approach is not None and m.t_depart is not None  # set by ``_plan_base``
    span = (m.t_approach, m.t_G) if phase == "reach" else (m.t_G + m.t_grip, m.t_depart)
    near, steady = _segments_near(base, *span), _yaw_near(yaw, span[0])
    tube = _phase_tube(phase, near, steady, m, obs, params, w_min, w_max, p_top)
    qp, res = _clear_window(tube, quick, loop_avoid)
    if res.ctrl is None:
        what = f"the {phase} of the {m.kind} at {point_words(m.position)} (task {m.index})"
        raise PlanningError(
            "ee_trajectory",
            f"no feasible end-effector trajectory for {what}: infeasible "
            f"because of {FAMILY_WORDS.get(res.infeasible_family, res.infeasible_family)}",
            task=m.index,
            point=tuple(m.position),
            details={"family": res.infeasible_family},
        )
    assert qp.prob.cone_time is not None  # ``_ee_problem`` sets it
    return _ArmPhase(
        qp.prob.t0, qp.prob.t1, qp.curve(res.ctrl), res, qp.prob.cone_time, qp.prob.fit_error
    )


@dataclass(frozen=True)
class _PhaseTube:
    """One reach (``reach``) or retract of ``m`` as its window search reads it (``_arm_phase``),
    with what follows from it: the release time ``t_rel = t_G + t_grip`` [s], the whole tube's
    duration ``longest`` [s] (the longest window), the sweep [m] of the retracted arm along the way
    in or out (negative: it dipped into an obstacle), and the longest and shortest time [s] the
    grasp cone may hold."""

    reach: bool
    m: Manipulation
    base: PiecewiseBezier
    yaw: YawFunction
    obs: ObstacleSet
    params: Params
    w_min: NDArray[np.float64]
    w_max: NDArray[np.float64]
    p_top: NDArray[np.float64]
    t_rel: float
    longest: float
    sweep: float
    cone_most: float
    cone_least: float


def _phase_tube(
    phase: str,
    base: PiecewiseBezier,
    yaw: YawFunction,
    m: Manipulation,
    obs: ObstacleSet,
    params: Params,
    w_min: NDArray[np.float64],
    w_max: NDArray[np.float64],
    p_top: NDArray[np.float64],
) -> _PhaseTube:
    """The ``phase`` of ``m`` (see ``_PhaseTube``). The cone holds over the last ``(1 - tau_C)`` of
    the window, never longer than it would over a reach of the formula's length (``_plan_base``
    set that), nor shorter than the paper's shortest reach gives it."""
    # set for every manipulation by ``_plan_base``
    assert m.t_approach is not None and m.t_depart is not None
    assert m.t_cone_reach is not None and m.t_cone_retract is not None
    reach = phase == "reach"
    t_rel = m.t_G + m.t_grip
    return _PhaseTube(
        reach,
        m,
        base,
        yaw,
        obs,
        params,
        w_min,
        w_max,
        p_top,
        t_rel,
        longest=(m.t_G - m.t_approach) if reach else (m.t_depart - t_rel),
        sweep=m.base_choice.get("approach_arm_sweep_m" if reach else "depart_arm_sweep_m", 0.0),
        cone_most=(m.t_G - m.t_cone_reach) if reach else (m.t_cone_retract - t_rel),
        cone_least=(1.0 - params.tau_C) * params.reach_time(0.0),
    )


def _ee_problem(tube: _PhaseTube, s: float) -> EEProblem:
    """The EE QP of the window of ``s`` [s] that ends at the grasp (reach) or starts at the release
    (retract): from or to the EE's top point on the flying base, at rest at the object, the base
    fitted over the window, the EE's jerk while flying the base's (the yaw is constant near a
    task)."""
    m, base, params, reach = tube.m, tube.base, tube.params, tube.reach
    t0, t1 = (m.t_G - s, m.t_G) if reach else (tube.t_rel, tube.t_rel + s)
    if reach:
        p0, v0, a0 = initial_condition(base, tube.yaw, t0, tube.p_top)
        p1, v1, a1 = m.position, np.zeros(3), np.zeros(3)
    else:
        p0, v0, a0 = m.position, np.zeros(3), np.zeros(3)
        p1, v1, a1 = initial_condition(base, tube.yaw, t1, tube.p_top)
    c_B, fit_err = fit_base(base, t0, t1, params.ee_degree)
    j_fly = base.evaluate([t0 if reach else t1], 3)[0]
    return EEProblem(
        t0,
        t1,
        np.asarray(p0),
        np.asarray(v0),
        np.asarray(a0),
        np.asarray(p1),
        np.asarray(v1),
        np.asarray(a1),
        c_B,
        fit_err,
        m.yaw,
        m.position,
        reach,
        tube.w_min,
        tube.w_max,
        cone_time=min(max((1.0 - params.tau_C) * s, tube.cone_least), tube.cone_most, s),
        j0=j_fly if reach else np.zeros(3),
        j1=np.zeros(3) if reach else j_fly,
    )


def _shortest_window(tube: _PhaseTube) -> float:
    """The arm works over the last part of the tube, retracted before it. No window [s] is shorter
    than the EE's own per-axis bound from where it starts: the bound at the longest window that
    equals its bound (from the whole tube down, a few steps)."""
    m, params, reach = tube.m, tube.params, tube.reach
    lo = tube.longest
    for _ in range(6):
        t_move = m.t_G - lo if reach else tube.t_rel + lo
        p_move, v_move, _ = initial_condition(tube.base, tube.yaw, t_move, tube.p_top)
        bound = arm_bound(
            p_move, v_move if reach else -v_move, m.position, params.ee_v_max, params.ee_a_max
        )
        if bound >= 0.98 * lo:
            break
        lo = bound
    return lo


def _clear_window(tube: _PhaseTube, quick: Params, loop_avoid: bool) -> tuple[EEQP, LoopResult]:
    """Windows from ``FIRST_WINDOW`` times the shortest, growing by ``WINDOW_GROWTH``, up to the
    whole tube (``_candidate_windows``): the first whose QP is feasible (and, when the approach's
    sweep of the retracted arm dipped into an obstacle, whose retracted stretch before it touches
    nothing), and that the collision loop clears in a few iterations (``quick``, giving up when
    stuck); the whole tube gets all of them."""
    params = tube.params
    windows = _candidate_windows(tube)
    clear = _RetractedStretches(tube, windows[:-1]) if tube.sweep < 0.0 else None
    qp: EEQP | None = None  # the last window's, whose solver set-up the next one takes
    for k, s in enumerate(windows):
        last = k == len(windows) - 1
        if not last and clear is not None and not clear(k):
            continue
        try:
            qp = EEQP(_ee_problem(tube, s), params, reuse=qp)
        except PlanningError:
            if last:
                raise
            continue
        if last or qp.solve()[0].ok:
            res = collision_loop(
                qp,
                tube.base,
                tube.obs,
                params if last or not loop_avoid else quick,
                loop_avoid,
                give_up=not last,
            )
            if last or not loop_avoid or (res.ctrl is not None and res.collision_free):
                return qp, res
    raise AssertionError("unreachable: the last window always returns")


def _candidate_windows(tube: _PhaseTube) -> list[float]:
    """The windows [s] ``_clear_window`` tries, in order: from ``FIRST_WINDOW`` times the shortest
    (at least half the paper's reach time) growing by ``WINDOW_GROWTH`` to the whole tube, the
    last."""
    longest = tube.longest
    s = min(max(FIRST_WINDOW * _shortest_window(tube), tube.params.reach_time(0.0) * 0.5), longest)
    out = [s]
    while s < longest:
        s = min(WINDOW_GROWTH * s, longest)
        out.append(s)
    return out


class _RetractedStretches:
    """Whether the retracted stretch before window ``k`` of ``windows`` [s] (the base flying with
    the arm retracted, from the tube's start to the window's, or from its end to the tube's)
    touches nothing (``_retracted_clear``): the first window alone, the others all at once when
    it is asked about the second (one evaluation of the base, one collision check)."""

    def __init__(self, tube: _PhaseTube, windows: list[float]) -> None:
        m = tube.m
        assert m.t_approach is not None and m.t_depart is not None  # set by ``_plan_base``
        self.tube = tube
        self.spans = [
            (m.t_approach, m.t_G - s) if tube.reach else (tube.t_rel + s, m.t_depart)
            for s in windows
        ]
        self.flags: list[bool] = []

    def __call__(self, k: int) -> bool:
        t = self.tube
        while k >= len(self.flags):
            todo = self.spans[len(self.flags) :] if self.flags else self.spans[:1]
            self.flags += _retracted_clear_many(t.base, t.m.yaw, todo, t.obs, t.params, t.p_top)
        return self.flags[k]


def _window(
    curve: PiecewiseBezier, t0: float, t1: float
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """The knots and control points of the segments of ``curve`` that meet ``[t0, t1]``: all that
    evaluating it there reads."""
    k = np.flatnonzero((curve.knots[1:] >= t0) & (curve.knots[:-1] <= t1))
    return curve.knots[k], curve.knots[k + 1], curve.ctrl[k]


def _segments_near(curve: PiecewiseBezier, t0: float, t1: float) -> PiecewiseBezier:
    """The segments of ``curve`` that meet ``[t0, t1]`` [s], and one more on either side so that a
    time rounded just past the span's ends finds its own segment: at every time of the span the
    same values as ``curve``, bit for bit, at the cost of a few segments instead of the whole
    plan's (each evaluation differentiates all the segments it has)."""
    k = np.flatnonzero((curve.knots[1:] >= t0) & (curve.knots[:-1] <= t1))
    if not len(k):
        return curve
    lo, hi = max(int(k[0]) - 1, 0), min(int(k[-1]) + 1, len(curve.ctrl) - 1)
    return PiecewiseBezier(curve.knots[lo : hi + 2], curve.ctrl[lo : hi + 1])


@dataclass(frozen=True)
class _SteadyYaw:
    """A yaw profile seen from a time at which no piece turns (``_yaw_near``): over
    ``[lo, hi)`` [s] it holds the yaw [rad] and its first and second derivatives ``values``, the
    ones the profile gives at every time there, bit for bit; at other times it asks the profile."""

    profile: YawProfile
    lo: float
    hi: float
    values: tuple[float, float, float]

    def __call__(self, t: ArrayLike, order: int = 0) -> NDArray[np.float64]:
        tt = np.atleast_1d(np.asarray(t, float))
        if tt.size and (tt.min() < self.lo or tt.max() >= self.hi):
            return self.profile(tt, order)
        return np.full(tt.shape, self.values[order])


def _yaw_near(yaw: YawProfile, t0: float) -> YawFunction:
    """``yaw`` near ``t0`` [s]: a ``_SteadyYaw`` from the end of the last piece that ended by then
    (each ended piece gives its end value at every later time) to the start of the next piece,
    when no piece turns at ``t0``; else ``yaw`` itself."""
    starts, ends = yaw.pieces[:, 0], yaw.pieces[:, 1]
    begun = starts <= t0
    if np.any(begun & (ends > t0)):
        return yaw
    lo = float(ends[begun].max(initial=-np.inf))
    hi = float(starts[~begun].min(initial=np.inf))
    tt = np.array([t0])
    v = tuple(float(y[0]) for y in yaw.orders(tt, (0, 1, 2)))
    return _SteadyYaw(yaw, lo, hi, (v[0], v[1], v[2]))


def _arm_key(
    phase: str,
    base: PiecewiseBezier,
    yaw: YawProfile,
    m: Manipulation,
    obs: ObstacleSet,
    params: Params,
    w_min: NDArray[np.float64],
    w_max: NDArray[np.float64],
    avoidance: bool,
    blocked: tuple[str, ...],
) -> bytes:
    """What ``_arm_phase`` reads: the base and the yaw over the phase's tube, the manipulation's
    times, pose and sweep for this phase, the local obstacles, the parameters, the revised
    workspace."""
    # set for every manipulation by ``_plan_base``
    assert m.t_approach is not None and m.t_depart is not None
    reach = phase == "reach"
    t0, t1 = (m.t_approach, m.t_G) if reach else (m.t_G + m.t_grip, m.t_depart)
    p = yaw.pieces
    yaw_near = p[(p[:, 1] >= t0) & (p[:, 0] <= t1)]  # pieces that turn within the tube
    return digest(
        "arm",
        phase,
        _window(base, t0, t1),
        yaw(np.array([t0]), 0),
        yaw(np.array([t0]), 1),
        yaw(np.array([t0]), 2),
        yaw_near,
        m.t_G,
        m.t_grip,
        m.t_approach if reach else m.t_depart,
        m.t_cone_reach if reach else m.t_cone_retract,
        m.base_choice.get("approach_arm_sweep_m" if reach else "depart_arm_sweep_m", 0.0),
        m.position,
        m.yaw,
        m.kind,
        m.index,
        tuple(obs.obstacles),
        params,
        w_min,
        w_max,
        avoidance,
        tuple(blocked),
    )


def _retracted_clear(
    base: PiecewiseBezier,
    yaw: float,
    t0: float,
    t1: float,
    obs: ObstacleSet,
    params: Params,
    p_top: NDArray[np.float64],
) -> bool:
    """Whether the shape polyhedron with the arm retracted (the EE at ``p_top`` in the yaw frame)
    meets no obstacle while the base flies ``[t0, t1]`` [s], sampled every
    ``collision_sample_dt``."""
    return _retracted_clear_many(base, yaw, [(t0, t1)], obs, params, p_top)[0]


def _retracted_clear_many(
    base: PiecewiseBezier,
    yaw: float,
    spans: Sequence[tuple[float, float]],
    obs: ObstacleSet,
    params: Params,
    p_top: NDArray[np.float64],
) -> list[bool]:
    """``_retracted_clear`` of each span ``(t0, t1)`` [s], with one evaluation of the base and one
    collision check over all their samples (each sample's answer is the one it gets alone)."""
    ts = [
        np.linspace(t0, t1, max(2, int(math.ceil((t1 - t0) / params.collision_sample_dt)) + 1))
        if t1 > t0
        else np.zeros(0)
        for t0, t1 in spans
    ]
    every = np.concatenate(ts)
    if not len(every):
        return [True] * len(spans)
    p_B = base.evaluate(every)
    p_E = p_B + yaw_matrix(yaw) @ np.asarray(p_top, float)
    verts = shape_vertices(p_B, p_E, yaw, params.r_S, params.l_C)
    hit: NDArray[np.bool_] = np.asarray(colliding(verts, obs).any(axis=1))
    ends = np.cumsum([len(t) for t in ts])
    return [not hit[e - len(t) : e].any() for t, e in zip(ts, ends)]


def _under_gripper(scene: Scene, m: Manipulation, params: Params) -> list[str]:
    """Obstacles that reach into the open gripper at the object itself (a point of the gripper
    triangle, or the object, inside them): no base position helps against those."""
    from .grasp import box_distance

    phi = m.yaw + 2.0 * np.pi * np.arange(3) / 3.0
    tri = m.position + np.stack(
        [params.l_C * np.cos(phi), params.l_C * np.sin(phi), np.full(3, -params.l_C)], 1
    )
    pts = np.vstack(
        [m.position[None], tri, 0.5 * (tri + np.roll(tri, 1, axis=0)), tri.mean(axis=0)[None]]
    )
    return list(
        dict.fromkeys(
            ob.name for ob in scene.planning_boxes() if min(box_distance(p, ob) for p in pts) <= 0.0
        )
    )


def _samples(
    params: Params,
    base: PiecewiseBezier,
    yaw: YawProfile,
    manipulations: Sequence[Manipulation],
    pieces: Sequence[tuple[float, float, PiecewiseBezier]],
    w_min: NDArray[np.float64],
    w_max: NDArray[np.float64],
) -> Samples:
    """The plan every ``sample_dt``: base from its curve, EE from the arm's curves while
    manipulating and at the top point (rigid in the body frame) while flying, joint angles by exact
    IK."""
    dt = params.sample_dt
    n = int(np.floor(base.t_end / dt + 1e-9)) + 1
    ts = np.arange(n) * dt
    if ts[-1] < base.t_end - 1e-9:
        ts = np.append(ts, base.t_end)
    pB, vB, aB = base.evaluate_many(ts, (0, 1, 2))
    psi, dpsi, ddpsi = yaw.orders(ts, (0, 1, 2))
    p_top = top_point(w_min, w_max)
    g = params.gravity
    pE, vE, aE = ee_flight_states(pB, vB, aB, psi, dpsi, ddpsi, p_top)
    phase = _arm_samples(ts, manipulations, pieces, pE, vE, aE)
    R = flatness_attitude(aB, psi, g)
    local = np.einsum("mji,mj->mi", R, pE - pB)  # R_B^T (p_E - p_B)
    Q, ok = DEFAULT_ARM.ik_body_many(local)
    Q = np.where(ok[:, None], Q, np.nan)
    return Samples(
        dt=dt,
        t=ts,
        base_position=pB,
        base_velocity=vB,
        base_acceleration=aB,
        base_yaw=psi,
        ee_position=pE,
        ee_velocity=vE,
        ee_acceleration=aE,
        joint_angles=Q,
        phase=tuple(_SAMPLE_PHASES[phase].tolist()),
    )


def _arm_samples(
    ts: NDArray[np.floating[Any]],
    manipulations: Sequence[Manipulation],
    pieces: Sequence[tuple[float, float, PiecewiseBezier]],
    pE: NDArray[np.float64],
    vE: NDArray[np.float64],
    aE: NDArray[np.float64],
) -> NDArray[np.intp]:
    """The EE states (m, 3) ``pE``, ``vE``, ``aE`` at the times ``ts`` where the arm works, in
    place: held at the object through each grip, from the arm's curves over their pieces (every
    piece in one pass, each value its own curve's; where two pieces share a time the later
    wins). Returns each sample's phase as an index into ``_SAMPLE_PHASES``."""
    phase = np.zeros(len(ts), dtype=np.intp)
    for m in manipulations:
        grip = (ts >= m.t_G) & (ts <= m.t_G + m.t_grip)
        pE[grip], vE[grip], aE[grip] = m.position, 0.0, 0.0
        phase[(ts >= m.t_B) & (ts < m.t_G)] = 1
        phase[grip] = 2
        phase[(ts > m.t_G + m.t_grip) & (ts <= m.t_retracted)] = 3
    owner = np.full(len(ts), -1, dtype=np.intp)  # the arm's piece of each sample
    for i, (t0, t1, _) in enumerate(pieces):
        owner[(ts >= t0) & (ts <= t1)] = i
    sel = owner >= 0
    if sel.any():
        curves = [curve for _, _, curve in pieces]
        pE[sel], vE[sel], aE[sel] = evaluate_pieces(curves, owner[sel], ts[sel], (0, 1, 2))
    return phase


_SAMPLE_PHASES = np.array(
    [Phase.FLYING, Phase.REACHING, Phase.GRIPPING, Phase.RETRACTING], dtype=object
)
"""The phases a sample holds, by the index ``_samples`` gives them."""
