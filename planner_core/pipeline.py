"""The one entry point: ``plan(scene) -> Plan`` (paper Sec. II-B, Fig. "structure").

Stages, each timed: workspace -> grasp positions -> grid -> path (A*) -> corridor -> base trajectory
-> end-effector trajectory with the collision loop -> samples -> verification. A ``PlanningError``
in any stage becomes a failed ``Plan`` that names the stage and cause and keeps every intermediate
computed so far (the studio draws them; the plan file records them).
"""

from __future__ import annotations

import time
from contextlib import contextmanager
from dataclasses import replace
from typing import Any

import numpy as np

from . import corridor as corridor_mod
from .base_trajectory import Cell, Leg, YawProfile, solve_leg
from .collision import ObstacleSet, collision_loop, local_obstacles
from .delta import DEFAULT_ARM
from .ee_trajectory import FAMILY_WORDS, EEProblem, EEQP, ee_flight_states, fit_base, initial_condition, top_point
from .errors import STAGES, Failure, PlanningError
from .frames import flatness_attitude, wrap_angle
from .grasp import check_grasp_clearance, entry_point, grasp_base_position
from .grid import grid_from_scene
from .params import Params
from .plan import CorridorSpan, Manipulation, Plan, Samples
from .scene import Scene
from .search import plan_legs
from .trajectory import PiecewiseBezier
from .workspace import revised_workspace


CORRIDOR_POINT_SPACING = 0.5
"""Spacing of the obstacle face points the corridor sees, in grid cells. 0.5 gives a 3.5 cm margin;
1.0 quarters the points but doubles the margin (7.1 cm), which narrows the passages the A* must
find and made the path stage slower on the paper scenes than the corridor saved."""


class _Timer:
    def __init__(self):
        self.ms: dict[str, float] = {}
        self.current: list[str] = []

    @contextmanager
    def stage(self, name: str):
        t0 = time.perf_counter()
        self.current.append(name)
        try:
            yield
        finally:
            self.ms[name] = self.ms.get(name, 0.0) + (time.perf_counter() - t0) * 1e3
        self.current.pop()


def _fmt(p) -> str:
    return "[" + ", ".join(f"{float(x):.2f}" for x in p) + "]"


def plan(scene: Scene, params: Params | None = None, *, avoidance: bool = True) -> Plan:
    """Plan the whole task of ``scene``. ``params`` (default: the paper's) is overridden by the
    scene's own ``params``. ``avoidance=False`` runs the end-effector QP once, without the collision
    loop (for comparison, as in the paper's example 1). Never raises for a valid scene."""
    timer = _Timer()
    out: dict[str, Any] = {}
    t_all = time.perf_counter()
    params = scene.planner_params(params)
    failure: Failure | None = None
    try:
        _run(scene, params, timer, out, avoidance)
    except PlanningError as e:
        failure = e.failure
    except Exception as e:  # a bug must not take the studio down: report it as a failure of its stage
        stage = timer.current[-1] if timer.current and timer.current[-1] in STAGES else "verify"
        failure = Failure(stage, f"internal error in stage '{stage}': {type(e).__name__}: {e} "
                          "(please report it with the scene file)", details={"internal": True})
    timer.ms["total"] = (time.perf_counter() - t_all) * 1e3
    verification = out.get("verification")
    if failure is None and out.get("collision_failure") is not None:
        failure = out["collision_failure"]  # the loop's own account names the obstacle and stretch
    if failure is None and verification is not None and not verification["ok"]:
        bad = [k for k, v in verification["checks"].items() if not v["ok"]]
        details = "; ".join(f"{k}: {verification['checks'][k].get('detail', '')}" for k in bad)
        failure = Failure("verify", "the independent verifier rejected the plan: " + details,
                          details={"failed_checks": bad})
    return Plan(status="failed" if failure else "ok", failure=failure, scene=scene, params=params,
                timings_ms=timer.ms, no_avoidance=not avoidance, **{k: v for k, v in out.items()
                                                                   if k in _PLAN_KEYS})


_PLAN_KEYS = {"w_min", "w_max", "grid_stats", "waypoints", "paths", "corridor", "manipulations", "base",
              "ee_pieces", "samples", "verification"}


def _run(scene: Scene, params: Params, timer: _Timer, out: dict[str, Any], avoidance: bool) -> None:
    with timer.stage("workspace"):
        ws = revised_workspace(params)
        w_min, w_max = np.asarray(ws.w_min, float), np.asarray(ws.w_max, float)
    out["w_min"], out["w_max"] = w_min, w_max

    # The corridor treats the obstacles as points on their faces, ``h`` apart; any face point is within
    # ``margin = h / sqrt(2)`` of one, so the flying sphere needs ``r_S + margin`` of clearance from
    # the points everywhere: the A* inflation and the grasp check use the same radius.
    h = CORRIDOR_POINT_SPACING * scene.resolution
    margin = h / np.sqrt(2.0)
    r_fly = params.r_S + margin
    # The moving stage of each task ends at its entry point p_in (above p_Bf, inside the
    # manipulation polyhedron); the base descends to p_Bf while the arm reaches (docs/deviations.md).
    with timer.stage("grasp"):
        grasp, entry, blocked = [], [], []
        for i, task in enumerate(scene.tasks):
            p_Bf = grasp_base_position(np.asarray(task.position), task.yaw, w_min, w_max)
            p_in = entry_point(p_Bf, task.yaw, w_min, w_max, params.approach_offset)
            blocked.append(check_grasp_clearance(scene, i, p_Bf, p_in, params, margin))
            grasp.append(p_Bf)
            entry.append(p_in)
    rests = np.array([scene.start] + grasp + [scene.end], float)  # the base is at rest here
    waypoints = np.array([scene.start] + entry + [scene.end], float)  # the A* legs join these
    out["waypoints"] = waypoints
    labels = ["start"] + [f"the {t.kind} at {_fmt(t.position)}" for t in scene.tasks] + ["end"]

    with timer.stage("path"):
        with timer.stage("grid"):
            grid = grid_from_scene(scene)
            free = _free_space(scene, params, grid, waypoints, r_fly)
        out["grid_stats"] = grid.stats()
        paths = plan_legs(grid, free, waypoints, labels, robot_radius=r_fly)
    out["paths"] = tuple(paths)

    with timer.stage("corridor"):
        obstacle_points = grid.surface_points(h)
        manip = [corridor_mod.manipulation_polytope(np.asarray(t.position), t.yaw, w_min, w_max)
                 for t in scene.tasks]
        leg_cells = []
        for li, path in enumerate(paths):
            if len(path) < 2 or np.linalg.norm(path[-1] - path[0]) < 1e-9:
                leg_cells.append([])
                continue
            cells = corridor_mod.decompose(
                # decompose() adds sqrt(3)/2 * voxel to the radius: pass the voxel that makes it ``margin``.
                path, obstacle_points, scene.bounds.min, scene.bounds.max, params.r_S, 2.0 * margin / np.sqrt(3.0),
                local_box=params.corridor_local_box, overlap_radius=params.corridor_overlap_radius)
            for c in cells:
                if c.deficit > 1e-9:
                    raise PlanningError(
                        "corridor", f"the corridor around {labels[li]} -> {labels[li + 1]} is too thin for the "
                        f"robot sphere near {_fmt(c.segment[0])} (short by {c.deficit:.3f} m)",
                        point=tuple(c.segment[0]))
            leg_cells.append(cells)

    with timer.stage("base_trajectory"):
        # The arm travels from its top point to the workspace centre relative to the base, and the
        # base descends from the entry point: the EE's travel in the world is about the sum.
        travel = float(np.linalg.norm(top_point(w_min, w_max) - 0.5 * (w_min + w_max))) + max(
            (float(np.linalg.norm(a - b)) for a, b in zip(entry, grasp)), default=0.0)
        base, yaw, spans, manipulations = _plan_base(scene, params, rests, paths, leg_cells, manip, labels,
                                                     params.reach_time(travel))
    out["corridor"], out["manipulations"], out["base"] = tuple(spans), tuple(manipulations), base

    with timer.stage("ee_trajectory"):
        manipulations = _plan_arm(scene, params, base, yaw, manipulations, w_min, w_max, avoidance, out, blocked)
    out["manipulations"] = tuple(manipulations)

    with timer.stage("samples"):
        out["samples"] = _samples(params, base, yaw, manipulations, out["ee_pieces"], w_min, w_max)

    with timer.stage("verify"):
        from .verify import verify

        out["verification"] = verify(scene, params, w_min, w_max, out["samples"], out["manipulations"],
                                     out["corridor"])


def _free_space(scene: Scene, params: Params, grid, waypoints: np.ndarray, r_fly: float) -> np.ndarray:
    """Cells the A* may use: clear of every box by ``r_fly`` plus the corridor overlap radius (so
    consecutive cells can share a ball), and of the room's walls, floor and ceiling by ``r_S``."""
    free = ~grid.inflate_exact(r_fly + params.corridor_overlap_radius)
    centres = [grid.origin[a] + (np.arange(grid.shape[a]) + 0.5) * grid.resolution for a in range(3)]
    lo, hi = np.asarray(scene.bounds.min), np.asarray(scene.bounds.max)
    for a in range(3):
        idx = [slice(None)] * 3
        idx[a] = (centres[a] < lo[a] + params.r_S) | (centres[a] > hi[a] - params.r_S)
        free[tuple(idx)] = False
    for w, name in ((scene.start, "start"), (scene.end, "end")):
        w = np.asarray(w, float)
        if np.any(w < lo + params.r_S - 1e-9) or np.any(w > hi - params.r_S + 1e-9):
            raise PlanningError("path", f"the {name} {_fmt(w)} is closer than the robot radius "
                                f"{params.r_S:.2f} m to the room's walls, floor or ceiling",
                                point=tuple(float(x) for x in w))
    # A waypoint whose own clearance is enough may sit in a cell whose centre is not: free that
    # cell so the search starts from the exact point (the corridor checks the segments again).
    for w in waypoints:
        inside = np.all(w >= lo + params.r_S) and np.all(w <= hi - params.r_S)
        if inside and grid.contains(w) and grid.nearest_obstacle(w)[1] >= r_fly:
            free[grid.index_of(w)] = True
    return free


def _plan_base(scene, params, rests, paths, leg_cells, manip, labels, reach):
    """One QP per leg, joined by the holds at the grasps (Sec. IV, docs/deviations.md): returns the
    base curve, its yaw profile, the corridor spans with their times and the manipulations' timing."""
    t = 0.0
    parts: list[PiecewiseBezier] = []
    spans: list[CorridorSpan] = []
    manipulations: list[Manipulation] = []
    yaw_pieces: list[tuple[float, float, float, float]] = []
    yaws = [task.yaw for task in scene.tasks]
    yaw_now = yaws[0] if yaws else 0.0
    for li in range(len(paths)):
        cells: list[Cell] = []
        fixed: dict[int, float] = {}
        prev_task = li - 1 if li >= 1 else None
        next_task = li if li < len(scene.tasks) else None
        if prev_task is not None:  # the retract, inside the previous task's polyhedron
            fixed[len(cells)] = reach
            cells.append(Cell(manip[prev_task].A, manip[prev_task].b, "manipulation", prev_task))
        cells += [Cell(c.polytope.A, c.polytope.b, "moving") for c in leg_cells[li]]
        if next_task is not None:  # the approach, inside the next task's polyhedron
            fixed[len(cells)] = reach
            cells.append(Cell(manip[next_task].A, manip[next_task].b, "manipulation", next_task))
        if not cells:  # start == end with nothing to do
            continue
        leg = Leg(rests[li], rests[li + 1], tuple(cells), paths[li], fixed)
        curve = solve_leg(leg, params, t, f"{labels[li]} -> {labels[li + 1]}").curve
        parts.append(curve)
        for k, cell in enumerate(cells):
            spans.append(CorridorSpan(cell.A, cell.b, float(curve.knots[k]), float(curve.knots[k + 1]),
                                      cell.kind, li, cell.task))
        # Yaw turns smoothly over the moving cells only; constant while manipulating.
        i0 = 1 if prev_task is not None else 0
        i1 = len(cells) - (1 if next_task is not None else 0)
        yaw_next = yaws[next_task] if next_task is not None else yaw_now
        yaw_target = yaw_now + wrap_angle(yaw_next - yaw_now)
        if i1 > i0:
            yaw_pieces.append((float(curve.knots[i0]), float(curve.knots[i1]), yaw_now, yaw_target))
        yaw_now = yaw_target
        t = curve.t_end
        if next_task is not None:
            task = scene.tasks[next_task]
            t_G = t
            parts.append(PiecewiseBezier.hold(rests[li + 1], t_G, t_G + params.t_grip, params.base_degree))
            spans.append(CorridorSpan(manip[next_task].A, manip[next_task].b, t_G, t_G + params.t_grip,
                                      "manipulation", li, next_task))
            t = t_G + params.t_grip
            manipulations.append(Manipulation(
                index=next_task, kind=task.kind, position=np.asarray(task.position, float), yaw=task.yaw,
                base_position=rests[li + 1], t_B=t_G - reach, t_G=t_G, t_grip=params.t_grip,
                t_retracted=t + reach))
    if not parts:
        parts.append(PiecewiseBezier.hold(rests[0], 0.0, 1.0, params.base_degree))
    base = PiecewiseBezier.concatenate(parts)
    yaw = YawProfile(np.array(yaw_pieces if yaw_pieces else [(0.0, 0.0, yaw_now, yaw_now)], float))
    return base, yaw, spans, manipulations


def _plan_arm(scene, params, base, yaw, manipulations, w_min, w_max, avoidance, out, blocked):
    """Reach and retract of every manipulation: EE QP plus the collision loop (Sec. V).

    ``blocked[i]`` names the obstacles the shape polyhedron meets at task ``i``'s grasp pose: no
    iteration can clear those, so that task gets one QP and a failure that says why."""
    p_top = top_point(w_min, w_max)
    pieces = []
    done = []
    failure = None
    for m in manipulations:
        t_rel = m.t_G + m.t_grip
        obs = ObstacleSet(scene.obstacles, local_obstacles(scene.obstacles, base.evaluate(m.t_B)[0], m.position,
                                                           params.l_S))
        stats: dict[str, Any] = {}
        total_len, colliding, mirrors, iters, free, stretches = 0.0, set(), [], 0, True, []
        for phase, (t0, t1) in (("reach", (m.t_B, m.t_G)), ("retract", (t_rel, m.t_retracted))):
            if phase == "reach":
                p0, v0, a0 = initial_condition(base, yaw, t0, p_top)
                p1, v1, a1 = m.position, np.zeros(3), np.zeros(3)
            else:
                p0, v0, a0 = m.position, np.zeros(3), np.zeros(3)
                p1, v1, a1 = initial_condition(base, yaw, t1, p_top)
            c_B, fit_err = fit_base(base, t0, t1, params.ee_degree)
            prob = EEProblem(t0, t1, np.asarray(p0), np.asarray(v0), np.asarray(a0), np.asarray(p1),
                             np.asarray(v1), np.asarray(a1), c_B, fit_err, m.yaw, m.position, phase == "reach",
                             w_min, w_max)
            qp = EEQP(prob, params)
            res = collision_loop(qp, base, obs, params, avoidance and not blocked[m.index])
            what = f"the {phase} of the {m.kind} at {_fmt(m.position)} (task {m.index})"
            if res.ctrl is None:
                raise PlanningError("ee_trajectory", f"no feasible end-effector trajectory for {what}: infeasible "
                                    f"because of {FAMILY_WORDS.get(res.infeasible_family, res.infeasible_family)}",
                                    task=m.index, point=tuple(m.position),
                                    details={"family": res.infeasible_family})
            pieces.append((t0, t1, qp.curve(res.ctrl)))
            iters += res.iterations
            total_len += res.collision_length
            colliding |= set(res.colliding)
            mirrors += list(res.mirrors)
            stretches += list(res.stretches)
            free &= res.collision_free
            stats[phase] = {"iterations": res.iterations, "qp_ms": round(res.qp_ms, 3),
                            "check_ms": round(res.check_ms, 3), "fit_error_m": fit_err,
                            "collision_length_m": res.collision_length, "colliding": list(res.colliding),
                            "lambdas": list(res.lambdas), "history_m": list(res.history)}
            if not res.collision_free and avoidance and failure is None:
                worst = (blocked[m.index] or res.colliding or (None,))[0]
                why = (f"at the grasp pose itself the arm's shape polyhedron overlaps {worst!r}, so no arm motion "
                       f"can avoid it" if blocked[m.index] else f"after {res.iterations} collision-loop iterations")
                failure = Failure("collision", f"the arm collides with obstacle {worst!r} over "
                                  f"{res.collision_length:.3f} m during {what}: {why}", obstacle=worst, task=m.index,
                                  point=tuple(float(x) for x in m.position),
                                  details={"colliding": list(res.colliding)})
        done.append(replace(m, collision_iterations=iters, collision_free=free, collision_length_m=total_len,
                            colliding_obstacles=tuple(sorted(colliding)), mirror_points=tuple(mirrors),
                            collision_stretches=tuple(stretches),
                            ee_stats=stats))
    out["ee_pieces"] = tuple(pieces)
    out["collision_failure"] = failure
    return done


def _samples(params, base, yaw, manipulations, pieces, w_min, w_max) -> Samples:
    """The plan every ``sample_dt``: base from its curve, EE from the arm's curves while manipulating
    and at the top point (rigid in the body frame) while flying, joint angles by exact IK."""
    dt = params.sample_dt
    n = int(np.floor(base.t_end / dt + 1e-9)) + 1
    ts = np.arange(n) * dt
    if ts[-1] < base.t_end - 1e-9:
        ts = np.append(ts, base.t_end)
    pB, vB, aB = base.evaluate_many(ts, (0, 1, 2))
    psi = yaw(ts)
    p_top = top_point(w_min, w_max)
    g = params.gravity
    pE, vE, aE = ee_flight_states(pB, vB, aB, psi, yaw(ts, 1), yaw(ts, 2), p_top)
    phase = np.array(["flying"] * len(ts), dtype=object)
    for m in manipulations:
        grip = (ts >= m.t_G) & (ts <= m.t_G + m.t_grip)
        pE[grip], vE[grip], aE[grip] = m.position, 0.0, 0.0
        phase[(ts >= m.t_B) & (ts < m.t_G)] = "reaching"
        phase[grip] = "gripping"
        phase[(ts > m.t_G + m.t_grip) & (ts <= m.t_retracted)] = "retracting"
    for t0, t1, curve in pieces:
        sel = (ts >= t0) & (ts <= t1)
        pE[sel], vE[sel], aE[sel] = curve.evaluate_many(ts[sel], (0, 1, 2))
    R = flatness_attitude(aB, psi, g)
    local = np.einsum("mji,mj->mi", R, pE - pB)  # R_B^T (p_E - p_B)
    Q, ok = DEFAULT_ARM.ik_body_many(local)
    Q = np.where(ok[:, None], Q, np.nan)
    return Samples(dt=dt, t=ts, base_position=pB, base_velocity=vB, base_acceleration=aB, base_yaw=psi,
                   ee_position=pE, ee_velocity=vE, ee_acceleration=aE, joint_angles=Q, phase=tuple(phase))
