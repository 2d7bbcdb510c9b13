"""The independent verifier: does the sampled plan do what the paper promises?

It shares no code with the constraint builders (corridor, trajectories, collision loop): it reads
only the scene, the parameters, the Delta arm kinematics and the plan's *samples* (the true base and
end-effector curves, not the Bezier fits the QPs used), and re-derives everything else itself (the
flatness attitude, the yaw rotation, the shape polyhedron, point-to-box distances). A plan is "ok"
only if every check below passes; the report goes into the plan (``Plan.verification``).

Conventions: world frame z-up, SI units, yaw in radians, half-spaces ``A p <= b``.
``R_psi`` is the rotation by the task yaw ``psi`` about z. The *manipulation samples* are those
whose phase is "reaching", "gripping" or "retracting", or whose time lies in some manipulation's
``[t_B, t_retracted]``; every other sample is *flying*.

Checks (``CHECK_NAMES``), each ``{"ok", "worst", "at_t", "detail"}``. ``worst`` is the *excess*
over the bound (positive = violated by that much, zero or negative = slack) unless said otherwise;
``at_t`` [s] is the time of the worst sample (``None`` when no sample is in scope):

- ``sample_step``: every step ``t[k+1] - t[k]`` lies in ``(0, 0.01 + 1e-9]`` s. worst = max step
  - 0.01 [s].
- ``base_in_corridor``: each base sample ``p`` satisfies ``A p <= b + tol`` of at least one span
  whose ``[t_start, t_end]`` contains its time. The violation of a span is its largest row of
  ``(A p - b) / ||A_row||`` (a distance [m]); a sample takes its best covering span; a sample that
  no span covers fails (its violation is then measured against every span, so it stays finite).
  worst = max violation [m].
- ``base_velocity``, ``base_acceleration``: every sample, per axis ``|v_k| <= base_v_max + tol``,
  ``|a_k| <= base_a_max + tol``. worst = max ``|component|`` - limit [m/s, m/s^2].
- ``ee_velocity``, ``ee_acceleration``: the same with ``ee_v_max``, ``ee_a_max``, over the
  manipulation samples only: while flying the arm is held rigid at its top point, so the
  end-effector moves with the base and the base limits govern it.
- ``geometric_feasibility``: over ``[t_B, t_retracted]`` of each manipulation,
  ``w_min - tol <= R_psi^T (p_E - p_B) <= w_max + tol`` with the true sampled base. worst = max
  excess over the box [m].
- ``reachability``: every sample's end-effector in the body frame, ``R_B^T (p_E - p_B)`` with
  ``R_B`` from differential flatness of the sampled base acceleration and yaw
  (``r3 = (a + g e3)/||a + g e3||``, ``r_g = [cos yaw, sin yaw, 0]``, ``r2 = r3 x r_g`` normalised,
  ``r1 = r2 x r3``), has an exact IK solution within the joint limits. worst = the *number* of
  failing samples; ``at_t`` the first failure.
- ``grasp_hold``: over ``[t_G, t_G + t_grip]``: ``||p_E - p_O|| <= 1e-3`` m and
  ``||v_E|| <= 1e-3`` m/s. worst = max of (position error - 1e-3, speed - 1e-3) [m resp. m/s].
- ``grasp_cone``: over ``[t_B + tau_C (t_G - t_B), t_G]`` and the mirrored retract window
  ``[t_G + t_grip, t_G + t_grip + (1 - tau_C)(t_retracted - t_G - t_grip)]``, with
  ``l = R_psi^T (p_E - p_O)``: ``|l_x| <= tan(gamma) l_z + tol`` and the same for ``l_y``.
  worst = max of ``|l_x| - tan(gamma) l_z`` and ``|l_y| - tan(gamma) l_z`` [m].
- ``collision``: flying samples: the sphere of radius ``r_S`` about the base; manipulation
  samples: the shape polyhedron (upper vertices ``p_B + R_psi [r_S cos phi_i, r_S sin phi_i, 0]``,
  lower ``p_E + R_psi [l_C cos phi_i, l_C sin phi_i, -l_C]``, ``phi_i = 2 (i-1) pi / 3``), against
  every obstacle box. worst = the minimum signed distance [m] (negative = penetration; passes when
  ``>= -tol``); ``detail`` names the obstacle and the model (sphere or polyhedron).

Collision distances. The sphere's signed distance is exact, in numpy (signed point-to-box distance
of the base minus ``r_S``). For the polyhedron, numpy gives two bounds per (sample, obstacle) pair:
a lower bound ``L`` (the gap between the box and the axis-aligned box of the vertices in the
obstacle's own frame; 0 when they overlap) and an upper bound ``U`` (the smallest signed
point-to-box distance of a vertex: a vertex at depth ``d`` inside needs a translation of at least
``d`` to get out). python-fcl's signed distance (GJK / EPA) is then computed, in increasing ``L``,
for every pair with ``L <= max(best, 0)``, ``best`` being the smallest distance known so far
(initially the smallest ``U`` and sphere distance). Every pair that may touch (``L <= 0``) is so
decided by fcl, and every pair left out has ``L > best``: ``min_clearance_m`` is the exact minimum
over all samples and obstacles, not a prefiltered bound. It is ``None`` when the scene has no
obstacles (then the collision check passes with worst ``None``), so that the report stays
JSON-safe.
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import fcl
import numpy as np

from planner_core.delta import DEFAULT_ARM, DeltaArm

CHECK_NAMES = (
    "sample_step",
    "base_in_corridor",
    "base_velocity",
    "base_acceleration",
    "ee_velocity",
    "ee_acceleration",
    "geometric_feasibility",
    "reachability",
    "grasp_hold",
    "grasp_cone",
    "collision",
)

MAX_SAMPLE_DT = 0.01
"""Largest allowed step between samples [s]."""
STEP_TOL = 1e-9
"""Tolerance on the sample step [s]."""
TIME_TOL = 1e-9
"""Tolerance on the ends of time windows and corridor spans [s]."""
HOLD_POSITION_TOL = 1e-3
"""Largest distance of the end-effector from the object while gripping [m]."""
HOLD_SPEED_TOL = 1e-3
"""Largest end-effector speed while gripping [m/s]."""

MANIPULATION_PHASES = frozenset({"reaching", "gripping", "retracting"})

_PHI = 2.0 * np.pi * np.arange(3) / 3.0
# Faces of the shape polyhedron, outward, as fcl wants them: [3, i, j, k, ...]. Vertices 0..2 are
# the upper triangle, 3..5 the lower one, both in counter-clockwise order seen from above.
_PRISM_TRIANGLES = [(0, 1, 2), (3, 5, 4)] + [
    tri for i in range(3) for tri in ((i, 3 + i, (i + 1) % 3), ((i + 1) % 3, 3 + i, 3 + (i + 1) % 3))]
_PRISM_FACES = [x for tri in _PRISM_TRIANGLES for x in (3, *tri)]


# ----------------------------------------------------------------------------- geometry
def yaw_rotation(psi: float) -> np.ndarray:
    """``R_psi`` (3, 3): rotation by ``psi`` [rad] about z."""
    c, s = math.cos(psi), math.sin(psi)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def flatness_attitude(acceleration: np.ndarray, yaw: np.ndarray, gravity: float) -> np.ndarray:
    """Body attitudes ``R_B = [r1 r2 r3]`` (N, 3, 3) from base accelerations (N, 3) [m/s^2] and
    yaws (N,) [rad] by differential flatness (z-up, gravity ``-g e3``)."""
    a = np.atleast_2d(np.asarray(acceleration, float))
    yaw = np.broadcast_to(np.asarray(yaw, float), (len(a),))
    f = a + np.array([0.0, 0.0, gravity])
    norm = np.linalg.norm(f, axis=1, keepdims=True)
    r3 = np.where(norm > 1e-9, f / np.where(norm > 1e-9, norm, 1.0), np.array([0.0, 0.0, 1.0]))
    r_g = np.stack([np.cos(yaw), np.sin(yaw), np.zeros_like(yaw)], axis=1)
    r2 = np.cross(r3, r_g)
    r2 /= np.linalg.norm(r2, axis=1, keepdims=True)
    r1 = np.cross(r2, r3)
    return np.stack([r1, r2, r3], axis=2)


def point_box_signed_distance(points: np.ndarray, center: np.ndarray, half: np.ndarray, yaw: float) -> np.ndarray:
    """Signed distance [m] of points (..., 3) to the box ``center`` (3,), half edges ``half`` (3,),
    rotated by ``yaw`` [rad] about z: the Euclidean distance outside, minus the depth inside."""
    R = yaw_rotation(yaw)
    local = (np.asarray(points, float) - center) @ R  # rows: R^T (p - c)
    return _box_sdf_local(local, np.asarray(half, float))


def _box_sdf_local(local: np.ndarray, half: np.ndarray) -> np.ndarray:
    q = np.abs(local) - half
    outside = np.linalg.norm(np.maximum(q, 0.0), axis=-1)
    inside = np.minimum(q.max(axis=-1), 0.0)
    return outside + inside


def shape_polyhedron_vertices(p_B: np.ndarray, p_E: np.ndarray, yaw: np.ndarray, r_S: float, l_C: float) -> np.ndarray:
    """Vertices (N, 6, 3) [m] of the shape polyhedron: the upper triangle (rotor disk of radius
    ``r_S`` about the base ``p_B``) then the lower one (``l_C`` about and ``l_C`` below the
    end-effector ``p_E``), both turned by ``yaw`` (N,) [rad]."""
    p_B = np.atleast_2d(p_B)
    p_E = np.atleast_2d(p_E)
    ang = np.asarray(yaw, float)[:, None] + _PHI[None, :]  # (N, 3)
    ring = np.stack([np.cos(ang), np.sin(ang), np.zeros_like(ang)], axis=2)  # (N, 3, 3)
    upper = p_B[:, None, :] + r_S * ring
    lower = p_E[:, None, :] + l_C * ring + np.array([0.0, 0.0, -l_C])
    return np.concatenate([upper, lower], axis=1)


# ------------------------------------------------------------------------------ helpers
def _check(ok: bool, worst: float | None, at_t: float | None, detail: str) -> dict[str, Any]:
    return {"ok": bool(ok), "worst": None if worst is None else float(worst),
            "at_t": None if at_t is None else float(at_t), "detail": detail}


def _window(t: np.ndarray, lo: float, hi: float) -> np.ndarray:
    return (t >= lo - TIME_TOL) & (t <= hi + TIME_TOL)


def _array(x: Any, shape_tail: tuple[int, ...], name: str, m: int) -> np.ndarray:
    a = np.asarray(x, float)
    if a.shape != (m, *shape_tail):
        raise ValueError(f"samples.{name} must have shape {(m, *shape_tail)}, got {a.shape}")
    return a


def _limit_check(values: np.ndarray, t: np.ndarray, mask: np.ndarray, limit: float, tol: float,
                 what: str, unit: str, scope: str) -> dict[str, Any]:
    if not mask.any():
        return _check(True, -limit, None, f"no {scope} samples")
    mag = np.abs(values[mask])
    k, axis = np.unravel_index(int(np.argmax(mag)), mag.shape)
    peak = float(mag[k, axis])
    t_k = float(t[mask][k])
    n_bad = int(np.any(mag > limit + tol, axis=1).sum())
    ok = n_bad == 0
    detail = (f"max |{what}_{'xyz'[axis]}| = {peak:.4g} {unit} at t = {t_k:.3f} s (limit {limit:g} {unit})"
              + ("" if ok else f"; {n_bad} samples over the limit"))
    return _check(ok, peak - limit, t_k, detail)


def _missing_ee(manipulations: Sequence[Any]) -> dict[str, Any]:
    if manipulations:
        return _check(False, None, None, "no end-effector samples, but the plan has manipulations")
    return _check(True, None, None, "no end-effector samples and no manipulations: nothing to check")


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


def _base_in_corridor(t: np.ndarray, p: np.ndarray, corridor: Sequence[Any], tol: float) -> dict[str, Any]:
    if len(t) == 0:
        return _check(True, 0.0, None, "no samples")
    if not corridor:
        return _check(False, 0.0, None, "the corridor is empty")
    best = np.full(len(t), np.inf)  # per sample: smallest violation over the spans covering it
    any_span = np.full(len(t), np.inf)  # per sample: smallest violation over every span
    for span in corridor:
        A = np.atleast_2d(np.asarray(span.A, float))
        b = np.asarray(span.b, float).reshape(-1)
        norms = np.linalg.norm(A, axis=1)
        norms = np.where(norms > 0.0, norms, 1.0)
        viol = ((p @ A.T - b) / norms).max(axis=1) if len(b) else np.full(len(t), -np.inf)
        any_span = np.minimum(any_span, viol)
        inside = _window(t, float(span.t_start), float(span.t_end))
        best[inside] = np.minimum(best[inside], viol[inside])
    uncovered = ~np.isfinite(best) & (best > 0)
    best = np.where(uncovered, any_span, best)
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


def _geometric_feasibility(t, p_B, p_E, manipulations, w_min, w_max, tol) -> dict[str, Any]:
    worst, at_t, where = -math.inf, None, ""
    n_bad, n_in = 0, 0
    for m in manipulations:
        sel = _window(t, m.t_B, m.t_retracted)
        if not sel.any():
            continue
        local = (p_E[sel] - p_B[sel]) @ yaw_rotation(m.yaw)  # rows: R_psi^T (p_E - p_B)
        excess = np.maximum(w_min - local, local - w_max)  # (k, 3)
        n_in += int(sel.sum())
        n_bad += int((excess.max(axis=1) > tol).sum())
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


def _reachability(t, p_B, a_B, yaw_B, p_E, arm: DeltaArm, gravity: float) -> dict[str, Any]:
    R_B = flatness_attitude(a_B, yaw_B, gravity)
    body = np.einsum("nji,nj->ni", R_B, p_E - p_B)  # rows: R_B^T (p_E - p_B)
    _, ok = arm.ik_body_many(body)
    bad = ~np.asarray(ok, bool)
    n_bad = int(bad.sum())
    if n_bad == 0:
        return _check(True, 0.0, None, f"all {len(t)} samples reachable within the joint limits")
    k = int(np.argmax(bad))
    return _check(False, float(n_bad), t[k],
                  f"{n_bad} samples unreachable (exact IK, joint limits), first at t = {t[k]:.3f} s "
                  f"with the body-frame point {np.round(body[k], 4).tolist()} m")


def _grasp_hold(t, p_E, v_E, manipulations) -> dict[str, Any]:
    worst, at_t, where, n_bad = -math.inf, None, "", 0
    empty = []
    for m in manipulations:
        sel = _window(t, m.t_G, m.t_G + m.t_grip)
        if not sel.any():
            empty.append(m.index)
            continue
        err = np.linalg.norm(p_E[sel] - np.asarray(m.position, float), axis=1)
        speed = np.linalg.norm(v_E[sel], axis=1)
        excess = np.maximum(err - HOLD_POSITION_TOL, speed - HOLD_SPEED_TOL)
        n_bad += int((excess > 0.0).sum())
        k = int(np.argmax(excess))
        if excess[k] > worst:
            worst, at_t = float(excess[k]), float(t[sel][k])
            where = f"task {m.index}: max |p_E - p_O| = {err.max():.3g} m, max |v_E| = {speed.max():.3g} m/s"
    if not manipulations:
        return _check(True, 0.0, None, "no manipulations")
    if at_t is None:
        return _check(False, 0.0, None, f"no samples in the grip window of task(s) {empty}")
    detail = f"worst excess {worst:.3g} at t = {at_t:.3f} s ({where}; limits {HOLD_POSITION_TOL:g} m, {HOLD_SPEED_TOL:g} m/s)"
    if n_bad:
        detail += f"; {n_bad} samples fail"
    if empty:
        detail += f"; no samples in the grip window of task(s) {empty}"
    return _check(n_bad == 0 and not empty, worst, at_t, detail)


def _grasp_cone(t, p_E, manipulations, gamma: float, tau_C: float, tol: float) -> dict[str, Any]:
    tan_g = math.tan(gamma)
    worst, at_t, where, n_bad, n_in = -math.inf, None, "", 0, 0
    for m in manipulations:
        t_open = m.t_G + m.t_grip
        windows = (("approach", m.t_B + tau_C * (m.t_G - m.t_B), m.t_G),
                   ("departure", t_open, t_open + (1.0 - tau_C) * (m.t_retracted - t_open)))
        R = yaw_rotation(m.yaw)
        for name, lo, hi in windows:
            sel = _window(t, lo, hi)
            if not sel.any():
                continue
            local = (p_E[sel] - np.asarray(m.position, float)) @ R  # rows: R_psi^T (p_E - p_O)
            excess = np.maximum(np.abs(local[:, 0]), np.abs(local[:, 1])) - tan_g * local[:, 2]
            n_in += int(sel.sum())
            n_bad += int((excess > tol).sum())
            k = int(np.argmax(excess))
            if excess[k] > worst:
                worst, at_t = float(excess[k]), float(t[sel][k])
                where = f"task {m.index}, {name}, local {np.round(local[k], 4).tolist()} m"
    if n_in == 0:
        return _check(not manipulations, 0.0, None, "no samples in any cone window")
    detail = f"max excess {worst:.3g} m at t = {at_t:.3f} s ({where}; gamma = {math.degrees(gamma):.1f} deg)"
    if n_bad:
        detail += f"; {n_bad} samples outside the cone"
    return _check(n_bad == 0, worst, at_t, detail)


def _collision(t, p_B, p_E, manip, yaw_manip, obstacles, r_S: float, l_C: float, tol: float,
               ) -> tuple[dict[str, Any], float | None, dict[str, Any]]:
    """The collision check, ``min_clearance_m`` and statistics (fcl query count)."""
    stats = {"fcl_queries": 0, "pairs": 0}
    if not obstacles:
        return _check(True, None, None, "no obstacles"), None, stats
    n_obs = len(obstacles)
    C = np.array([o.center for o in obstacles], float)  # (n, 3)
    H = 0.5 * np.array([o.size for o in obstacles], float)
    yaws = np.array([o.yaw for o in obstacles], float)
    Rs = np.stack([yaw_rotation(y) for y in yaws])  # (n, 3, 3)
    names = [o.name for o in obstacles]

    d = np.full((len(t), n_obs), np.inf)  # exact signed distance per sample and obstacle
    fly = ~manip
    if fly.any():  # sphere: exact, numpy
        local = np.einsum("kni,nij->knj", p_B[fly][:, None, :] - C[None], Rs)
        d[fly] = _box_sdf_local(local, H[None]) - r_S

    idx = np.flatnonzero(manip)
    if len(idx):
        V = shape_polyhedron_vertices(p_B[idx], p_E[idx], yaw_manip[idx], r_S, l_C)  # (k, 6, 3)
        local = np.einsum("kvi,nij->knvj", V, Rs) - np.einsum("ni,nij->nj", C, Rs)[None, :, None, :]
        upper = _box_sdf_local(local, H[None, :, None, :]).min(axis=2)  # (k, n) upper bound
        gap = np.maximum(np.maximum(local.min(axis=2) - H[None], -H[None] - local.max(axis=2)), 0.0)
        lower = np.linalg.norm(gap, axis=2)  # (k, n) lower bound; 0 when the boxes overlap
        best = min(float(upper.min()), float(np.min(d[fly])) if fly.any() else math.inf)
        order = np.argsort(lower, axis=None, kind="stable")
        flat_lower = lower.reshape(-1)
        exact = upper.copy()  # replaced by fcl where computed; elsewhere lower > best
        boxes = [fcl.CollisionObject(fcl.Box(*(2.0 * H[j])), fcl.Transform(Rs[j], C[j])) for j in range(n_obs)]
        request = fcl.DistanceRequest(enable_signed_distance=True)
        convex: dict[int, fcl.CollisionObject] = {}
        cache: dict[tuple[int, bytes], float] = {}
        for flat in order:
            if flat_lower[flat] > max(best, 0.0):
                break
            k, j = divmod(int(flat), n_obs)
            key = (j, np.round(V[k], 12).tobytes())
            dist = cache.get(key)
            if dist is None:
                obj = convex.get(k)
                if obj is None:
                    obj = fcl.CollisionObject(fcl.Convex(V[k], len(_PRISM_TRIANGLES), _PRISM_FACES), fcl.Transform())
                    convex[k] = obj
                dist = float(fcl.distance(obj, boxes[j], request, fcl.DistanceResult()))
                stats["fcl_queries"] += 1
                cache[key] = dist
            dist = min(dist, float(upper[k, j]))
            if flat_lower[flat] > 0.0:
                dist = max(dist, float(flat_lower[flat]))
            exact[k, j] = dist
            best = min(best, dist)
        stats["pairs"] = int(lower.size)
        d[idx] = exact

    k, j = np.unravel_index(int(np.argmin(d)), d.shape)
    worst = float(d[k, j])
    model = "shape polyhedron" if manip[k] else "sphere"
    colliding = d < -tol
    if not colliding.any():
        detail = (f"free: min clearance {worst:.4f} m to '{names[j]}' ({model}) at t = {t[k]:.3f} s; "
                  f"{stats['fcl_queries']} fcl distance queries")
        return _check(True, worst, t[k], detail), worst, stats
    hit = [names[i] for i in np.flatnonzero(colliding.any(axis=0))]
    rows = np.flatnonzero(colliding.any(axis=1))
    detail = (f"collision with '{names[j]}' ({model}): depth {-worst:.4f} m at t = {t[k]:.3f} s; "
              f"{len(rows)} colliding samples from t = {t[rows[0]]:.3f} s to {t[rows[-1]]:.3f} s; "
              f"obstacles hit: {', '.join(hit)}")
    return _check(False, worst, t[k], detail), worst, stats


# ------------------------------------------------------------------------------ verify
def verify(scene, params, w_min, w_max, samples, manipulations, corridor, arm: DeltaArm = DEFAULT_ARM,
           tol: float = 1e-6) -> dict[str, Any]:
    """Check the sampled plan against every requirement; see the module docstring for each check.

    ``scene``: a ``planner_core.scene.Scene`` (its obstacles); ``params``: a
    ``planner_core.params.Params``; ``w_min``, ``w_max`` (3,): the revised workspace in the
    yaw-aligned body frame [m]; ``samples``: ``t`` (m,) [s], ``base_position``, ``base_velocity``,
    ``base_acceleration`` (m, 3), ``base_yaw`` (m,) [rad], ``ee_position``, ``ee_velocity``,
    ``ee_acceleration`` (m, 3) or ``None``, ``phase`` (m strings, or empty); ``manipulations``: objects
    with ``index``, ``kind``, ``position`` (3,), ``yaw`` [rad], ``t_B``, ``t_G``, ``t_grip``,
    ``t_retracted`` [s]; ``corridor``: spans with ``A`` (r, 3), ``b`` (r,), ``t_start``, ``t_end`` [s],
    ``kind``. ``tol`` is the tolerance of the limit, workspace, corridor, cone and collision checks.

    Returns ``{"ok", "checks": {name: {"ok", "worst", "at_t", "detail"}}, "min_clearance_m"}``,
    JSON-safe; ``ok`` is the conjunction of the checks' ``ok``.
    """
    t = np.asarray(samples.t, float).reshape(-1)
    m = len(t)
    p_B = _array(samples.base_position, (3,), "base_position", m)
    v_B = _array(samples.base_velocity, (3,), "base_velocity", m)
    a_B = _array(samples.base_acceleration, (3,), "base_acceleration", m)
    yaw_B = _array(samples.base_yaw, (), "base_yaw", m)
    has_ee = getattr(samples, "ee_position", None) is not None
    if has_ee:
        p_E = _array(samples.ee_position, (3,), "ee_position", m)
        v_E = _array(samples.ee_velocity, (3,), "ee_velocity", m)
        a_E = _array(samples.ee_acceleration, (3,), "ee_acceleration", m)
    manipulations = list(manipulations)
    corridor = list(corridor)
    if m == 0:
        checks = {name: _check(False, None, None, "the plan has no samples") for name in CHECK_NAMES}
        return {"ok": False, "checks": checks, "min_clearance_m": None}
    w_min = np.asarray(w_min, float)
    w_max = np.asarray(w_max, float)

    # Manipulation samples: by phase label or by time; their yaw is the task's.
    phase = tuple(getattr(samples, "phase", ()) or ())
    manip = np.zeros(m, dtype=bool)
    if len(phase) == m:
        manip |= np.array([ph in MANIPULATION_PHASES for ph in phase], dtype=bool)
    yaw_manip = yaw_B.copy()
    assigned = np.zeros(m, dtype=bool)
    for mp in manipulations:
        sel = _window(t, mp.t_B, mp.t_retracted) & ~assigned
        yaw_manip[sel] = mp.yaw
        assigned |= sel
    manip |= assigned

    checks: dict[str, dict[str, Any]] = {}
    checks["sample_step"] = _sample_step(t)
    checks["base_in_corridor"] = _base_in_corridor(t, p_B, corridor, tol)
    checks["base_velocity"] = _limit_check(v_B, t, np.ones(m, bool), params.base_v_max, tol, "v", "m/s", "")
    checks["base_acceleration"] = _limit_check(a_B, t, np.ones(m, bool), params.base_a_max, tol, "a", "m/s^2", "")
    if has_ee:
        checks["ee_velocity"] = _limit_check(v_E, t, manip, params.ee_v_max, tol, "v_E", "m/s", "manipulation")
        checks["ee_acceleration"] = _limit_check(a_E, t, manip, params.ee_a_max, tol, "a_E", "m/s^2", "manipulation")
        checks["geometric_feasibility"] = _geometric_feasibility(t, p_B, p_E, manipulations, w_min, w_max, tol)
        checks["reachability"] = _reachability(t, p_B, a_B, yaw_B, p_E, arm, params.gravity)
        checks["grasp_hold"] = _grasp_hold(t, p_E, v_E, manipulations)
        checks["grasp_cone"] = _grasp_cone(t, p_E, manipulations, params.grasp_cone, params.tau_C, tol)
    else:
        for name in ("ee_velocity", "ee_acceleration", "geometric_feasibility", "reachability", "grasp_hold",
                     "grasp_cone"):
            checks[name] = _missing_ee(manipulations)
    if has_ee or not manip.any():
        checks["collision"], clearance, _ = _collision(
            t, p_B, p_E if has_ee else p_B, manip, yaw_manip, list(scene.obstacles), params.r_S, params.l_C, tol)
    else:
        checks["collision"], clearance = _check(False, None, None, "no end-effector samples for the shape polyhedron"), None
    return {"ok": all(c["ok"] for c in checks.values()), "checks": {k: checks[k] for k in CHECK_NAMES},
            "min_clearance_m": clearance}
