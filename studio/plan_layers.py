"""The plan's layers: the A* path, the corridor polyhedra by kind, the approach, both
trajectories (coloured by speed), the collision loop's stretches and mirror points, and the
no-avoidance comparison. ``PlanLayers`` is a part of ``layers.LayerDrawer``; every ``draw_*``
replaces its layer's content (``retained.Batch``). The helpers are pure functions of a plan.
"""

from __future__ import annotations

import math

import numpy as np

from planner_core.plan import Manipulation, Plan

from . import palette as P
from .geometry import (
    arrow_segments,
    merge_meshes,
    mesh_feature_edges,
    obstacle_box_edges,
    points_in_obstacles,
    segments_of,
)
from .palette import rgb_tuple as _t
from .palette import shade, solid_colors
from .retained import Batch, MeshCache

MAX_LINE_POINTS = 400
CORRIDOR_KINDS = (
    ("moving", "corridor", P.CORRIDOR, P.CORRIDOR_OPACITY),
    ("manipulation", "manipulation", P.MANIPULATION, P.MANIPULATION_OPACITY),
    ("approach", "approach_tubes", P.APPROACH, P.APPROACH_OPACITY),
)
"""Corridor spans by ``kind``: the layer that draws them, its colour and opacity."""
CORRIDOR_EDGE_PX = 1.5
"""The moving-stage corridor's cell edges, in screen pixels: its translucent faces (the layer
``corridor_faces``, off by default) are overdrawn once per overlapping cell, which costs two thirds
of a frame in software WebGL (measured: 600 of 900 ms at 1280 x 800 under load, 330 ms quiet)."""


def decimate(n: int, keep: np.ndarray | None = None, limit: int = MAX_LINE_POINTS) -> np.ndarray:
    """Indices of at most about ``limit`` of ``n`` samples, always the last one, plus every index
    where ``keep`` is True (e.g. the short manipulation windows, drawn at full resolution)."""
    step = max(1, int(math.ceil(n / limit)))
    mask = np.zeros(n, bool)
    mask[::step] = True
    mask[-1] = True
    if keep is not None:  # the windows at a finer step, a quarter of the budget
        k = np.flatnonzero(keep)
        if len(k):
            mask[k[:: max(1, int(math.ceil(len(k) / (limit / 2))))]] = True
    return np.flatnonzero(mask)


def speed_colors(
    v: np.ndarray, lo: np.ndarray, hi: np.ndarray, v_ref: float | None = None
) -> np.ndarray:
    """Per-vertex colours (m-1, 2, 3) of a polyline from speeds ``|v|`` (m,), slow ``lo`` to fast
    ``hi``."""
    s = np.linalg.norm(np.asarray(v, float), axis=1)
    ref = v_ref if v_ref else max(float(s.max()) if len(s) else 0.0, 1e-6)
    c = P.ramp(lo, hi, s / ref)
    return np.stack([c[:-1], c[1:]], axis=1)


def collision_stretches(
    plan: Plan, ee: np.ndarray, windows: np.ndarray, n_along: int = 6
) -> np.ndarray:
    """Segments (k, 2, 3) of the end-effector trajectory ``ee`` (samples of ``plan``) along which
    the arm, approximated by the segment from the base to the end-effector, meets an obstacle.

    A cheap drawing aid for the studio (points in boxes), only inside ``windows`` (a mask of the
    samples of the reach and retract); the planner's GJK check is the authority."""
    s = plan.samples
    assert s is not None  # ``windows`` is a mask of the samples
    idx = np.flatnonzero(windows)
    if len(idx) < 2 or not plan.scene.obstacles:
        return np.zeros((0, 2, 3))
    pB, pE = s.base_position[idx], ee[idx]
    f = np.linspace(0.15, 1.0, n_along)
    pts = pB[:, None, :] + f[None, :, None] * (pE - pB)[:, None, :]
    hit = points_in_obstacles(pts.reshape(-1, 3), plan.scene.obstacles).reshape(len(idx), n_along)
    bad = np.any(hit >= 0, axis=1)
    seg = bad[:-1] & bad[1:] & (np.diff(idx) == 1)
    return np.stack([pE[:-1][seg], pE[1:][seg]], axis=1)


def manipulation_mask(plan: Plan) -> np.ndarray | None:
    s = plan.samples
    if s is None:
        return None
    m = np.zeros(len(s.t), bool)
    for man in plan.manipulations:
        m |= (s.t >= man.t_B) & (s.t <= man.t_retracted)
    return m


def approach_arrows(m: Manipulation) -> tuple[np.ndarray, np.ndarray]:
    """The ways in and out of a manipulation ``m``, segments (k, 2, 3) each: the arrow from the
    hover point to the base grasp position ``base_position`` (the base flies in), and the arrow from
    ``base_position`` to the depart point (it flies out). Empty without the points."""
    none = np.zeros((0, 2, 3))
    p = np.asarray(m.base_position, float)
    h, d = getattr(m, "hover_point", None), getattr(m, "depart_point", None)
    way_in = arrow_segments(np.asarray(h, float), p) if h is not None else none
    way_out = arrow_segments(p, np.asarray(d, float)) if d is not None else none
    return way_in, way_out


class PlanLayers:
    """The plan's ``draw_*`` methods of ``layers.LayerDrawer``."""

    _meshes: MeshCache

    def layer(self, key: str) -> Batch:
        raise NotImplementedError

    def clear_plan(self) -> None:
        for key in (
            "path",
            "corridor",
            "corridor_faces",
            "manipulation",
            "approach",
            "approach_tubes",
            "base",
            "ee",
            "collision",
        ):
            with self.layer(key):
                pass

    def draw_plan(self, plan: Plan, dimmed: bool = False, speed_as_color: bool = True) -> None:
        """Every plan layer of ``plan`` (whatever fields it has), dimmed for a superseded plan."""
        self._draw_path(plan, dimmed)
        self._draw_corridor(plan, dimmed)
        self.draw_approach(plan, dimmed)
        self._draw_base(plan, dimmed, speed_as_color)
        self._draw_ee(plan, dimmed, speed_as_color)
        self.draw_collision(plan, dimmed)

    def _draw_path(self, plan: Plan, dimmed: bool) -> None:
        """The A* path and the grasp base positions."""
        c = shade(dimmed)
        with self.layer("path") as L:
            segs = [segments_of(q) for q in plan.paths if len(q) >= 2]
            if segs:
                s = np.concatenate(segs)
                L.lines("lines", s, solid_colors(len(s), c(P.PATH)), thickness=0.012)
            if plan.waypoints is not None and len(plan.waypoints) > 2:
                L.points(
                    "waypoints",
                    np.asarray(plan.waypoints[1:-1]),
                    c(P.WAYPOINT),
                    point_size=0.06,
                    point_shape="circle",
                )

    def _draw_corridor(self, plan: Plan, dimmed: bool) -> None:
        """The corridor polyhedra: one batched (merged) mesh per kind, duplicates drawn once; the
        moving stage's cells as their edges, their faces in a layer of their own."""
        c, op = shade(dimmed), P.DIM_OPACITY if dimmed else 1.0
        for kind, key, color, opacity in CORRIDOR_KINDS:
            meshes = self._span_meshes(plan, kind)
            if kind == "moving":
                self._draw_cell_edges(meshes, c(color))
                key = "corridor_faces"
            merged = merge_meshes(meshes)
            with self.layer(key) as L:
                if (
                    merged is not None
                ):  # side="front": "double" halves the frame rate in software WebGL
                    L.mesh(
                        "mesh",
                        merged[0],
                        merged[1],
                        color=_t(c(color)),
                        opacity=opacity * op,
                        flat_shading=True,
                        side="front",
                        cast_shadow=False,
                        receive_shadow=False,
                    )

    def _span_meshes(self, plan: Plan, kind: str) -> list[tuple[np.ndarray, np.ndarray]]:
        """The meshes of ``plan``'s corridor spans of ``kind``, each polyhedron once."""
        seen, meshes = set(), []
        for span in plan.corridor:
            if span.kind != kind:
                continue
            k = span.A.tobytes() + span.b.tobytes()
            if k in seen:
                continue
            seen.add(k)
            m = self._meshes.mesh(span.A, span.b)
            if m is not None:
                meshes.append(m)
        return meshes

    def _draw_cell_edges(self, meshes: list[tuple[np.ndarray, np.ndarray]], color) -> None:
        """The edges of the corridor's cells (a flat face's diagonals left out), thin lines."""
        with self.layer("corridor") as L:
            if meshes:
                e = np.concatenate([mesh_feature_edges(v, f) for v, f in meshes])
                L.lines(
                    "edges",
                    e,
                    solid_colors(len(e), color),
                    thickness=CORRIDOR_EDGE_PX,
                    thickness_units="screen",
                )

    def _draw_base(self, plan: Plan, dimmed: bool, speed_as_color: bool) -> None:
        c, s = shade(dimmed), plan.samples
        with self.layer("base") as L:
            if s is not None and len(s.t) >= 2:
                idx = decimate(len(s.t))
                pts = s.base_position[idx]
                cols = (
                    speed_colors(s.base_velocity[idx], P.BASE_SLOW, P.BASE_FAST)
                    if speed_as_color
                    else solid_colors(len(idx) - 1, P.BASE_SLOW)
                )
                L.lines("line", segments_of(pts), c(cols), thickness=0.04)
            elif plan.base is not None:
                pts = plan.base.evaluate(np.linspace(0.0, plan.base.t_end, 400))
                L.lines(
                    "line",
                    segments_of(pts),
                    c(solid_colors(len(pts) - 1, P.BASE_SLOW)),
                    thickness=0.04,
                )

    def _draw_ee(self, plan: Plan, dimmed: bool, speed_as_color: bool) -> None:
        """The end-effector trajectory, the manipulation windows at full resolution."""
        c, s = shade(dimmed), plan.samples
        with self.layer("ee") as L:
            if s is not None and s.ee_position is not None and len(s.t) >= 2:
                idx = decimate(len(s.t), keep=manipulation_mask(plan))
                ee = np.asarray(s.ee_position)
                idx = idx[np.all(np.isfinite(ee[idx]), axis=1)]
                if len(idx) >= 2:
                    v = s.ee_velocity[idx] if s.ee_velocity is not None else np.zeros((len(idx), 3))
                    cols = (
                        speed_colors(v, P.EE_SLOW, P.EE_FAST)
                        if speed_as_color
                        else solid_colors(len(idx) - 1, P.EE_SLOW)
                    )
                    L.lines("line", segments_of(ee[idx]), c(cols), thickness=0.025)

    def draw_approach(self, plan: Plan, dimmed: bool = False) -> None:
        """Per manipulation: a marker at the hover point (solid, where the base switches from the
        sphere to its real shape on the way in) and at the depart point (a ring, where it switches
        back), and arrows along the straight ways in and out of ``base_position``."""
        c = shade(dimmed)
        with self.layer("approach") as L:
            ins, outs = [], []
            for k, m in enumerate(plan.manipulations):
                way_in, way_out = approach_arrows(m)
                ins.append(way_in)
                outs.append(way_out)
                hover = getattr(m, "hover_point", None)
                if hover is not None:
                    L.sphere(
                        f"hover{k}",
                        radius=0.045,
                        color=_t(c(P.APPROACH)),
                        position=tuple(float(x) for x in hover),
                        cast_shadow=False,
                        receive_shadow=False,
                    )
                depart = getattr(m, "depart_point", None)
                if depart is not None:
                    L.sphere(
                        f"depart{k}",
                        radius=0.075,
                        color=_t(c(P.DEPART)),
                        wireframe=True,
                        position=tuple(float(x) for x in depart),
                        cast_shadow=False,
                        receive_shadow=False,
                    )
            for name, segs, color in (("way_in", ins, P.APPROACH), ("way_out", outs, P.DEPART)):
                e = np.concatenate(segs) if segs else np.zeros((0, 2, 3))
                if len(e):
                    L.lines(name, e, solid_colors(len(e), c(color)), thickness=0.016)

    def draw_collision(self, plan: Plan, dimmed: bool = False) -> None:
        """The collision loop of ``plan``: arm-obstacle stretches along its end-effector trajectory,
        the mirror points, and the obstacles the loop fought with."""
        c = shade(dimmed)
        s = plan.samples
        with self.layer("collision") as L:
            if s is not None and s.ee_position is not None and len(s.t) >= 2:
                windows = manipulation_mask(plan)
                assert windows is not None  # the plan has samples
                stretches = collision_stretches(plan, np.asarray(s.ee_position), windows)
                if len(stretches):
                    L.lines(
                        "stretches",
                        stretches,
                        solid_colors(len(stretches), c(P.COLLISION)),
                        thickness=0.03,
                    )
            mirrors = [p for m in plan.manipulations for p in m.mirror_points]
            if mirrors:
                L.points(
                    "mirrors",
                    np.asarray(mirrors),
                    c(P.MIRROR),
                    point_size=0.05,
                    point_shape="diamond",
                )
            names = {n for m in plan.manipulations for n in m.colliding_obstacles}
            boxes = [obstacle_box_edges(o) for o in plan.scene.obstacles if o.name in names]
            if boxes:
                e = np.concatenate(boxes)
                L.lines("obstacles", e, solid_colors(len(e), c(P.MIRROR)), thickness=0.012)

    def draw_ghost(self, plan: Plan | None) -> None:
        """The plan drawn before the one shown (``Plans.previous``), faint: its base trajectory
        and its end-effector's manipulation windows, thin and in one pale colour each (nothing
        when there is none)."""
        with self.layer("ghost") as L:
            s = getattr(plan, "samples", None)
            if plan is None or s is None or len(s.t) < 2:
                return
            base = segments_of(np.asarray(s.base_position)[decimate(len(s.t))])
            L.lines("base", base, solid_colors(len(base), P.GHOST_BASE), thickness=0.015)
            if s.ee_position is None:
                return
            ee = np.asarray(s.ee_position)
            idx = np.flatnonzero(manipulation_mask(plan) & np.all(np.isfinite(ee), axis=1))
            seg = np.stack([ee[idx[:-1]], ee[idx[1:]]], axis=1)[np.diff(idx) == 1]
            if len(seg):
                L.lines("ee", seg, solid_colors(len(seg), P.GHOST_EE), thickness=0.012)

    def draw_no_avoidance(self, plan: Plan | None) -> None:
        """The end-effector trajectory planned without the collision loop, for comparison (grey),
        and where it collides: the planner's ``collision_stretches`` of each manipulation, thick
        red from ``T_L`` to ``T_R`` along the trajectory, their ends marked, and the obstacle
        named."""
        with self.layer("no_avoidance") as L:
            s = getattr(plan, "samples", None) if plan is not None else None
            if plan is None or s is None or s.ee_position is None:
                return
            ee = np.asarray(s.ee_position)
            finite = np.all(np.isfinite(ee), axis=1)
            idx = np.flatnonzero(manipulation_mask(plan) & finite)
            if len(idx) >= 2:
                seg = np.stack([ee[idx[:-1]], ee[idx[1:]]], axis=1)[np.diff(idx) == 1]
                L.lines("line", seg, solid_colors(len(seg), P.NO_AVOIDANCE), thickness=0.02)
            # named: obstacle -> (where to label it, the time spans)
            hits, ends = [], []
            named: dict[str, tuple[np.ndarray, list[str]]] = {}
            for st in (
                x for m in plan.manipulations for x in getattr(m, "collision_stretches", ())
            ):
                t0, t1 = float(st["t_start"]), float(st["t_end"])
                inside = ee[(s.t > t0) & (s.t < t1) & finite]
                pts = np.vstack(
                    [np.reshape(st["T_L"], (1, 3)), inside, np.reshape(st["T_R"], (1, 3))]
                )
                hits.append(segments_of(pts))
                ends += [st["T_L"], st["T_R"]]
                named.setdefault(str(st["obstacle"]), (pts[len(pts) // 2], []))[1].append(
                    f"{t0:.2f}-{t1:.2f} s"
                )
            for k, (name, (p, spans)) in enumerate(named.items()):  # one label per obstacle
                L.label(
                    f"hit{k}",
                    f"no avoidance: hits {name} (t {', '.join(spans)})",
                    position=tuple(float(x) for x in p + [0.0, 0.0, 0.12]),
                )
            if hits:
                e = np.concatenate(hits)
                L.lines("stretches", e, solid_colors(len(e), P.COLLISION), thickness=0.05)
                L.points(
                    "stretch_ends",
                    np.asarray(ends, float),
                    P.COLLISION,
                    point_size=0.05,
                    point_shape="circle",
                )
