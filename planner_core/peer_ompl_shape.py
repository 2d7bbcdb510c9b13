"""The OMPL peer's validity checker: the robot's real shape at many configurations at once.

A configuration is ``q = (x, y, z, psi, q1, q2, q3)``: the base position [m], the yaw [rad] and
the three Delta-arm joints [rad] (``peer_ompl``). Its shape is the verifier's real shape, made
here again from the scene and the parameters (sharing no code with the verifier, which checks the
result): the rotor disk, a cylinder of radius ``r_S`` and thickness ``rotor_thickness`` about the
base, and the shape polyhedron, the hull of the upper triangle ``p_B + R_psi r_S [cos phi_i,
sin phi_i, 0]`` and the lower one ``p_E + R_psi l_C [cos phi_i, sin phi_i, -1]`` with the
end-effector ``p_E = p_B + R_psi p_E^B(q_arm)`` (the arm holds its point in the yaw frame while
the body tilts, as our planner's arm does; docs/deviations.md).

In flight the body tilts by up to ``tilt_max`` (the peer's time scaling keeps it there), so the
flight checker takes the disk as the upright cylinder that holds every such tilt: radius
``r_S + h sin(tilt)`` and half height ``h cos(tilt) + r_S sin(tilt)``, ``h`` the half thickness.
A configuration is valid when

- the arm's point ``p_E^B`` lies in the revised workspace box ``[w_min, w_max]`` (reachable at
  every tilt up to ``tilt_max``: the verifier's ``reachability`` and ``geometric_feasibility``);
- the shape stays inside the room (the lowest vertex above the floor, the disk below the ceiling;
  the walls by the state space's bounds);
- the disk and the polyhedron keep ``margin`` [m] from every obstacle box (mesh obstacles as their
  conservative cover, ``Scene.planning_boxes``). The disk against a box turned about z is exact
  (both are a 2-D shape times an interval of z); the polyhedron against a box is the separating
  axis test on their 18 candidate axes with every gap asked to exceed ``margin``: conservative
  (a pair it passes is at least ``margin`` apart).

Everything is vectorised over the configurations (``valid(Q)``, Q of shape (N, 7)): a broad
phase of bounding boxes keeps the (configuration, box) pairs that can touch.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from .delta import DEFAULT_ARM, DeltaArm
from .frames import yaw_matrices

if TYPE_CHECKING:
    from .params import Params
    from .scene import Scene

F64 = NDArray[np.float64]
PHI = 2.0 * np.pi * np.arange(3) / 3.0
"""Angles of the shape polyhedron's vertices about the base and the end-effector [rad]."""
W_TOL = 1e-9


@dataclass(frozen=True)
class Obstacles:
    """The boxes as arrays: centres ``C``, half edges ``H`` (M, 3) [m], yaw cosines and sines
    (M,), world bounding boxes ``lo``, ``hi`` (M, 3) [m]."""

    C: F64
    H: F64
    cos: F64
    sin: F64
    lo: F64
    hi: F64

    @classmethod
    def of(cls, scene: Scene) -> Obstacles:
        boxes = scene.planning_boxes()
        C = np.array([b.center for b in boxes], float).reshape(-1, 3)
        H = 0.5 * np.array([b.size for b in boxes], float).reshape(-1, 3)
        yaw = np.array([b.yaw for b in boxes], float)
        c, s = np.cos(yaw), np.sin(yaw)
        ext = np.stack(
            [np.abs(c) * H[:, 0] + np.abs(s) * H[:, 1], np.abs(s) * H[:, 0] + np.abs(c) * H[:, 1]]
            + [H[:, 2]],
            axis=1,
        )
        return cls(C, H, c, s, C - ext, C + ext)


class ShapeChecker:
    """``valid(Q)``: which configurations (N, 7) are valid (see the module docstring), for a scene
    and its parameters; ``tilted`` takes the flight's disk envelope (else the upright disk, for a
    base at rest), ``margin`` [m] the clearance asked of every obstacle."""

    def __init__(
        self,
        scene: Scene,
        params: Params,
        w_min: F64,
        w_max: F64,
        margin: float,
        tilted: bool,
        arm: DeltaArm = DEFAULT_ARM,
    ) -> None:
        self.obstacles = Obstacles.of(scene)
        self.room_lo = np.asarray(scene.bounds.min, float)
        self.room_hi = np.asarray(scene.bounds.max, float)
        self.w_min, self.w_max = np.asarray(w_min, float), np.asarray(w_max, float)
        self.r_S, self.l_C, self.margin, self.arm = params.r_S, params.l_C, margin, arm
        tilt = params.tilt_max if tilted else 0.0
        h = 0.5 * params.rotor_thickness
        self.disk_r = params.r_S + h * math.sin(tilt)
        self.disk_h = h * math.cos(tilt) + params.r_S * math.sin(tilt)

    def arm_points(self, Q: F64) -> tuple[F64, NDArray[np.bool_]]:
        """The end-effector in the yaw frame ``p_E^B`` (N, 3) [m] and whether it is in W."""
        P, ok = self.arm.fk_body_many(Q[:, 4:7])
        inside = np.all((P >= self.w_min - W_TOL) & (P <= self.w_max + W_TOL), axis=1)
        return P, ok & inside

    def vertices(self, Q: F64, e_B: F64) -> F64:
        """The shape polyhedron's six vertices (N, 6, 3) [m] for arm points ``e_B`` (N, 3)."""
        p_B, psi = Q[:, :3], Q[:, 3]
        p_E = p_B + np.einsum("nij,nj->ni", yaw_matrices(psi), e_B)
        ang = psi[:, None] + PHI[None, :]
        ring = np.stack([np.cos(ang), np.sin(ang), np.zeros_like(ang)], axis=2)
        upper = p_B[:, None, :] + self.r_S * ring
        lower = p_E[:, None, :] + self.l_C * ring + np.array([0.0, 0.0, -self.l_C])
        return np.concatenate([upper, lower], axis=1)

    def valid(self, Q: F64) -> NDArray[np.bool_]:
        """Mask (N,) of the valid configurations among ``Q`` (N, 7)."""
        Q = np.atleast_2d(np.asarray(Q, float))
        e_B, ok = self.arm_points(Q)
        e_B = np.where(ok[:, None], e_B, 0.0)
        V = self.vertices(Q, e_B)
        ok &= V[:, :, 2].min(axis=1) >= self.room_lo[2]
        ok &= Q[:, 2] + self.disk_h <= self.room_hi[2]
        lo = np.minimum(V.min(axis=1), Q[:, :3] - [self.disk_r, self.disk_r, self.disk_h])
        hi = np.maximum(V.max(axis=1), Q[:, :3] + [self.disk_r, self.disk_r, self.disk_h])
        ob, m = self.obstacles, self.margin
        near = np.all(
            (lo[:, None, :] <= ob.hi[None] + m) & (hi[:, None, :] >= ob.lo[None] - m), axis=2
        )
        near &= ok[:, None]
        i, j = np.nonzero(near)
        if len(i):
            hit = ~self._disk_clear(Q[i, :3], j) | ~self._polyhedron_clear(V[i], j)
            ok[np.unique(i[hit])] = False
        return ok

    def _local(self, P: F64, j: NDArray[np.intp]) -> F64:
        """Points ``P`` (K, ..., 3) in the frames of boxes ``j`` (K,)."""
        ob = self.obstacles
        extra = (slice(None),) + (None,) * (P.ndim - 2)
        d = P - ob.C[j][extra]
        c, s = ob.cos[j][extra], ob.sin[j][extra]
        return np.stack(
            [c * d[..., 0] + s * d[..., 1], c * d[..., 1] - s * d[..., 0], d[..., 2]], -1
        )

    def _disk_clear(self, p_B: F64, j: NDArray[np.intp]) -> NDArray[np.bool_]:
        """The disk envelope about each base ``p_B`` (K, 3) at least ``margin`` from box ``j``."""
        x = self._local(p_B, j)
        H = self.obstacles.H[j]
        qx = np.maximum(np.abs(x[:, 0]) - H[:, 0], 0.0)
        qy = np.maximum(np.abs(x[:, 1]) - H[:, 1], 0.0)
        gxy = np.maximum(np.hypot(qx, qy) - self.disk_r, 0.0)
        gz = np.maximum(np.abs(x[:, 2]) - H[:, 2] - self.disk_h, 0.0)
        clear: NDArray[np.bool_] = np.hypot(gxy, gz) >= self.margin
        return clear

    def _polyhedron_clear(self, V: F64, j: NDArray[np.intp]) -> NDArray[np.bool_]:
        """The separating axis test, each gap at least ``margin``: polyhedra ``V`` (K, 6, 3)
        against boxes ``j`` (K,)."""
        L = self._local(V, j)  # (K, 6, 3)
        axes = _candidate_axes(L)  # (K, 18, 3)
        proj = np.einsum("kvd,kad->kva", L, axes)
        r = np.einsum("kad,kd->ka", np.abs(axes), self.obstacles.H[j])
        gap = np.maximum(proj.min(axis=1) - r, -r - proj.max(axis=1))
        clear: NDArray[np.bool_] = np.any(gap >= self.margin, axis=1)
        return clear


def _cross(a: F64, b: F64) -> F64:
    """``np.cross`` over the last axis, without its axis bookkeeping (a tenth of its time)."""
    a, b = np.broadcast_arrays(a, b)
    return np.stack(
        [
            a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
            a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
            a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0],
        ],
        axis=-1,
    )


def _candidate_axes(L: F64) -> F64:
    """The 18 axes (K, 18, 3), unit (a degenerate one is replaced by z) of the separating axis
    test of the polyhedra ``L`` (K, 6, 3) against an axis-aligned box: its 3 face normals, the
    polyhedron's 3 side normals and 3 horizontal cross edges, and its 3 lateral edges crossed with
    the 3 box axes (the caps are horizontal: their normal is z)."""
    upper, lower = L[:, :3], L[:, 3:]
    horizontal = np.roll(upper, -1, axis=1) - upper  # (K, 3, 3)
    lateral = upper - lower
    eye = np.broadcast_to(np.eye(3), (len(L), 3, 3))
    parts = [
        eye,
        _cross(horizontal, lateral),
        _cross(horizontal, eye[:, 2:3]),
        _cross(lateral[:, :, None, :], eye[:, None, :, :]).reshape(len(L), 9, 3),
    ]
    A = np.concatenate(parts, axis=1)
    n = np.linalg.norm(A, axis=2, keepdims=True)
    return np.where(n > 1e-12, A / np.where(n > 1e-12, n, 1.0), np.array([0.0, 0.0, 1.0]))
