"""The Delta arm: geometry, forward and inverse kinematics (paper Sec. III-A).

Frames, written once for the arm:

- **Arm frame D.** Origin at the centre of the fixed (top) base plate; z points *down*, from the
  base towards the end-effector, as in the paper's Fig. 2(a); x points from the base centre
  away from chain 1; y completes a right-handed frame. Chain ``i`` (``i = 1, 2, 3``) sits at
  the angle ``phi_i = 2 (i-1) pi / 3`` (the paper's ``(i-1) pi/3`` is a typo, READING-NOTES 6)
  and points along the unit vector ``u_i = [-cos phi_i, sin phi_i, 0]`` (the paper's form).
- **Body frame B.** The quadcopter's body frame, z-up, origin at the centre of gravity (CoG).
  ``p^B = R_D^B p^D + p_C^B`` (eq. kine_delta) with ``R_D^B = diag(1, -1, -1)``, a rotation by
  pi about x, and ``p_C^B`` the base-plate centre in B (below the CoG, so ``p_C^B[2] < 0``).
- **Joint angle q_i** [rad]: the angle of upper arm ``i`` below the base plane, measured in the
  vertical plane of chain ``i`` from the outward direction ``u_i``; ``q_i = 0`` is horizontal
  and outward, ``q_i > 0`` turns the arm down (towards +z of D), ``q_i < 0`` up.
- **End-effector point E**: the gripper tip, ``l_g`` below the centre of the moving platform:
  ``p_M^D = p_E^D - l_G`` with ``l_G = [0, 0, l_g]``.

Kinematics (eq. forward_kine, with the signs of this frame): for every chain

    || p_E^D - l_G - h_i(q_i) ||^2 = l_L^2,
    h_i(q_i) = (r_F - r_M + l_U cos q_i) u_i + l_U sin q_i e_z,

``h_i`` being the elbow shifted inwards by the platform radius ``r_M`` (so the three lower-arm
spheres share the platform centre). The paper writes ``+ l_G``; with its own z-down frame D the
tip lies below the platform, so the sign is ``-`` here.

**Working mode.** Of the two assembly branches, ``fk`` takes the one with the platform *below*
the plane of the three shifted elbows (larger z in D); of the two solutions per chain, ``ik``
takes the *elbow-out* one (the elbow on the outer side of the line from shoulder to platform
joint). A configuration is in the working mode when both hold; ``fk_many`` and ``ik_many``
report anything else as not ``ok``, so that ``ik(fk(q)) = q`` and ``fk(ik(p)) = p`` wherever
``ok``. Joint limits ``q_min <= q_i <= q_max`` are the same for the three chains.

Functions taking one point raise ``PlanningError(stage="workspace")`` when it is unreachable;
the ``*_many`` variants never raise for unreachable points, they return NaN rows and an ``ok``
mask.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, fields
from pathlib import Path
from types import SimpleNamespace
from typing import Any, Iterator

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planner_core.errors import PlanningError, SceneError

#: Rotation from the arm frame D (z down) to the body frame B (z up): pi about x.
R_D_B = np.diag([1.0, -1.0, -1.0])
R_D_B.setflags(write=False)

#: Chain angles phi_i = 2 (i-1) pi / 3 [rad].
CHAIN_ANGLES = tuple(2.0 * i * math.pi / 3.0 for i in range(3))

#: Outward unit vectors u_i of the chains in D, shape (3, 3), one row per chain.
CHAIN_DIRS = np.array([[-math.cos(a), math.sin(a), 0.0] for a in CHAIN_ANGLES])
CHAIN_DIRS.setflags(write=False)

#: Unit vectors in the base plane perpendicular to u_i (v_i = e_z x u_i), shape (3, 3).
_CHAIN_PERP = np.cross(np.array([0.0, 0.0, 1.0]), CHAIN_DIRS)
_E_Z = np.array([0.0, 0.0, 1.0])

# Tolerance on joint limits [rad] and on the working-mode tests (dimensionless / [m]).
_LIMIT_TOL = 1e-9
_MODE_TOL = 1e-12

_LENGTH_FIELDS = ("l_U", "l_L", "r_F", "r_M", "l_g")


@dataclass(frozen=True)
class DeltaArm:
    """Geometry of a Delta arm mounted under the quadcopter. Immutable and hashable.

    Fields (SI units, radians):

    - ``l_U`` upper (driven) arm length [m]
    - ``l_L`` lower (parallelogram) arm length [m]
    - ``r_F`` circumradius of the fixed base: base centre to each motor axis [m]
    - ``r_M`` circumradius of the moving platform: platform centre to each lower-arm joint [m]
    - ``l_g`` gripper length: platform centre to the gripper tip E, along +z of D [m]
    - ``p_C_B`` position ``p_C^B`` of the base centre in the body frame (z-up, from the CoG) [m]
    - ``q_min``, ``q_max`` joint limits of every upper arm [rad] (see the module docstring for
      how ``q`` is measured)
    """

    l_U: float
    l_L: float
    r_F: float
    r_M: float
    l_g: float
    p_C_B: tuple[float, float, float]
    q_min: float
    q_max: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "p_C_B", tuple(float(x) for x in self.p_C_B))
        for name in _LENGTH_FIELDS + ("q_min", "q_max"):
            object.__setattr__(self, name, float(getattr(self, name)))
        for location, problem in _problems(self):
            raise ValueError(f"DeltaArm.{location}: {problem}")

    # ----------------------------------------------------------------- frames
    @property
    def p_C(self) -> NDArray[np.float64]:
        """``p_C^B`` as an array, shape (3,) [m]."""
        return np.array(self.p_C_B)

    def to_body(self, p_D: ArrayLike) -> NDArray[np.float64]:
        """Arm frame to body frame: ``p^B = R_D^B p^D + p_C^B``; shape (3,) or (N, 3) [m]."""
        p_B: NDArray[np.float64] = np.asarray(p_D, dtype=float) @ R_D_B.T + self.p_C
        return p_B

    def to_arm(self, p_B: ArrayLike) -> NDArray[np.float64]:
        """Body frame to arm frame: ``p^D = R_D^B^T (p^B - p_C^B)``; shape (3,) or (N, 3) [m]."""
        p_D: NDArray[np.float64] = (np.asarray(p_B, dtype=float) - self.p_C) @ R_D_B
        return p_D

    # ------------------------------------------------------------- kinematics
    def elbows(self, Q: ArrayLike) -> NDArray[np.float64]:
        """Shifted elbow points ``h_i(q_i)`` in D, shape (N, 3 chains, 3) for ``Q`` of shape
        (N, 3)."""
        Q = np.asarray(Q, dtype=float)
        radial = self.r_F - self.r_M + self.l_U * np.cos(Q)  # (N, 3)
        H: NDArray[np.float64] = (
            radial[..., None] * CHAIN_DIRS + (self.l_U * np.sin(Q))[..., None] * _E_Z
        )
        return H

    def within_limits(self, Q: ArrayLike) -> NDArray[np.bool_]:
        """Mask of rows of ``Q`` (N, 3) [rad] with every joint inside ``[q_min, q_max]``."""
        Q = np.asarray(Q, dtype=float)
        each = (Q >= self.q_min - _LIMIT_TOL) & (Q <= self.q_max + _LIMIT_TOL)
        if each.ndim == 2 and each.shape[1] == 3:
            return _rows_all(each)
        inside: NDArray[np.bool_] = np.all(each, axis=-1)
        return inside

    def fk_many(self, Q: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """Forward kinematics of many joint vectors.

        ``Q`` (N, 3) [rad] -> ``(P, ok)``: ``P`` (N, 3) the tip positions ``p_E^D`` [m], ``ok``
        (N,) bool. A row is ``ok`` when the three lower-arm spheres meet, the joints are within
        limits and the configuration is in the working mode (platform below the elbow plane,
        every chain elbow-out); other rows of ``P`` are NaN.
        """
        Q_in = np.atleast_2d(np.asarray(Q, dtype=float))
        finite = _rows_all(np.isfinite(Q_in))
        Q = np.where(finite[:, None], Q_in, 0.0)
        # The shifted elbows per axis, (N, 3 chains) each, as ``elbows`` computes them.
        radial = self.r_F - self.r_M + self.l_U * np.cos(Q)
        lift = self.l_U * np.sin(Q)
        h = [radial * CHAIN_DIRS[:, k] + lift * _E_Z[k] for k in range(3)]
        # Circumcentre of the three shifted elbows, via the plane they span.
        a = [x[:, 1] - x[:, 0] for x in h]
        b = [x[:, 2] - x[:, 0] for x in h]
        n = _cross_columns(a, b)
        nn, aa, bb = _dot_columns(n, n), _dot_columns(a, a), _dot_columns(b, b)
        with np.errstate(invalid="ignore", divide="ignore"):
            na, bn = _cross_columns(n, a), _cross_columns(b, n)
            centre = [x[:, 0] + (na[k] * bb + bn[k] * aa) / (2.0 * nn) for k, x in enumerate(h)]
            off = [centre[k] - h[k][:, 0] for k in range(3)]
            depth2 = self.l_L**2 - _dot_columns(off, off)
            root, norm = np.sqrt(np.where(depth2 >= 0.0, depth2, np.nan)), np.sqrt(nn)
            normal = [n[k] / norm for k in range(3)]
            down = np.where(normal[2] < 0.0, -1.0, 1.0)  # the normal points down (+z of D)
            platform = np.stack([centre[k] + root * (normal[k] * down) for k in range(3)], axis=1)
        P = platform + self.l_g * _E_Z
        ok = finite & _rows_all(np.isfinite(P)) & (depth2 > _MODE_TOL) & self.within_limits(Q)
        ok &= self._elbow_out(Q, platform)
        P[~ok] = np.nan
        return P, ok

    def fk(self, q: ArrayLike) -> NDArray[np.float64]:
        """Forward kinematics of one joint vector ``q`` (3,) [rad] -> ``p_E^D`` (3,) [m].

        Raises ``PlanningError(stage="workspace")`` when ``q`` is outside the joint limits, the
        arm cannot assemble, or the configuration leaves the working mode.
        """
        q = _vec3(q, "q")
        P, ok = self.fk_many(q[None])
        if not ok[0]:
            raise PlanningError(
                "workspace",
                f"joint vector q = {np.round(np.degrees(q), 4).tolist()} deg is not a valid "
                f"configuration: "
                f"outside the limits [{math.degrees(self.q_min):.2f}, "
                f"{math.degrees(self.q_max):.2f}] deg, "
                f"unassembled, or outside the working mode",
            )
        p_E: NDArray[np.float64] = P[0]
        return p_E

    def ik_many(self, P: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """Exact inverse kinematics of many tip positions.

        ``P`` (N, 3) positions ``p_E^D`` [m] -> ``(Q, ok)``: ``Q`` (N, 3) [rad], ``ok`` (N,) bool.
        Per chain, with ``s``, ``w``, ``t`` the platform joint's coordinates along ``u_i``, ``v_i``
        and ``e_z`` relative to the shoulder, the constraint reads ``A cos q + B sin q = C`` with
        ``A = s``, ``B = t``, ``C = (s^2 + w^2 + t^2 + l_U^2 - l_L^2) / (2 l_U)``; the elbow-out
        root is ``q = atan2(B, A) - acos(C / sqrt(A^2 + B^2))`` (evaluated through its cosine and
        sine, without inverse trigonometry but one ``atan2``). A row is ``ok`` when every chain has
        a root, every joint is within limits and the platform lies below the elbow plane (the
        branch ``fk`` takes); other rows of ``Q`` are NaN. Written on (N, 3) arrays of the three
        chains (no (N, 3, 3) stacks, no reductions over a short axis).
        """
        P = np.atleast_2d(np.asarray(P, dtype=float))
        finite = _rows_all(np.isfinite(P))
        M = np.where(finite[:, None], P, 0.0) - self.l_g * _E_Z  # platform centre, (N, 3)
        s = M @ CHAIN_DIRS.T - (self.r_F - self.r_M)  # (N, 3 chains)
        w = M @ _CHAIN_PERP.T
        t = np.repeat(M[:, 2:3], 3, axis=1)
        rho2 = s * s + t * t
        C = (rho2 + w * w + self.l_U**2 - self.l_L**2) / (2.0 * self.l_U)
        disc = rho2 - C * C  # rho^2 sin^2(gamma): negative when out of reach
        reach = (disc >= 0.0) & (rho2 > 0.0)
        S = np.sqrt(np.where(reach, disc, 0.0))
        rho2 = np.where(reach, rho2, 1.0)
        # q = atan2(t, s) - gamma with cos(gamma) = C / rho, sin(gamma) = S / rho >= 0 (elbow out)
        cos_q = (s * C + t * S) / rho2
        sin_q = (t * C - s * S) / rho2
        Q = np.arctan2(sin_q, cos_q)  # in (-pi, pi]
        ok = _rows_all(reach) & finite & self.within_limits(Q)
        ok &= self._below_elbows(M, cos_q, sin_q)
        Q[~ok] = np.nan
        return Q, ok

    def ik(self, p: ArrayLike) -> NDArray[np.float64]:
        """Inverse kinematics of one tip position ``p_E^D`` (3,) [m] -> ``q`` (3,) [rad].

        Raises ``PlanningError(stage="workspace")`` naming the cause when ``p`` is unreachable.
        """
        p = _vec3(p, "p")
        Q, ok = self.ik_many(p[None])
        if not ok[0]:
            raise PlanningError(
                "workspace", self._why_unreachable(p), point=tuple(float(x) for x in p)
            )
        q: NDArray[np.float64] = Q[0]
        return q

    def fk_body_many(self, Q: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """``fk_many`` with the tip in the body frame: ``Q`` (N, 3) [rad] ->
        ``(P^B (N, 3) [m], ok)``."""
        P, ok = self.fk_many(Q)
        return self.to_body(P), ok

    def fk_body(self, q: ArrayLike) -> NDArray[np.float64]:
        """Forward kinematics to the body frame: ``q`` (3,) [rad] -> ``p_E^B`` (3,) [m]."""
        return self.to_body(self.fk(q))

    def ik_body_many(self, P_B: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """``ik_many`` of tip positions in the body frame ``P_B`` (N, 3) [m] -> ``(Q, ok)``."""
        return self.ik_many(self.to_arm(np.atleast_2d(np.asarray(P_B, dtype=float))))

    def ik_body(self, p_B: ArrayLike) -> NDArray[np.float64]:
        """Inverse kinematics of one tip position in the body frame ``p_E^B`` (3,) [m] -> ``q``."""
        p_B = _vec3(p_B, "p_B")
        try:
            return self.ik(self.to_arm(p_B))
        except PlanningError as e:
            raise PlanningError(
                "workspace",
                f"body-frame point {np.round(p_B, 6).tolist()} m: {e.failure.reason}",
                point=tuple(float(x) for x in p_B),
            ) from None

    # ---------------------------------------------------------------- helpers
    def _below_elbows(
        self, M: NDArray[np.float64], cos_q: NDArray[np.float64], sin_q: NDArray[np.float64]
    ) -> NDArray[np.bool_]:
        """Mask: the platform centres ``M`` (N, 3) lie below the plane of the shifted elbows
        ``h_i`` of the joint angles given by ``cos_q``, ``sin_q`` (N, 3) (the branch ``fk`` takes):
        ``(M - h_1) . n > 0`` with ``n = (h_2 - h_1) x (h_3 - h_1)`` turned to point down (+z of
        D). Per chain column, as ``elbows`` and ``np.cross`` would compute it."""
        radial = self.r_F - self.r_M + self.l_U * cos_q  # (N, 3 chains)
        lift = self.l_U * sin_q
        h = [radial * CHAIN_DIRS[:, a] + lift * _E_Z[a] for a in range(3)]  # (N, 3) per axis
        d = [x[:, 1] - x[:, 0] for x in h]  # h_2 - h_1, per axis
        e = [x[:, 2] - x[:, 0] for x in h]  # h_3 - h_1
        n = _cross_columns(d, e)
        flip = np.where(n[2] < 0.0, -1.0, 1.0)
        v = [(M[:, a] - h[a][:, 0]) * (n[a] * flip) for a in range(3)]
        below: NDArray[np.bool_] = (v[0] + v[2]) + v[1] > _MODE_TOL  # einsum's order of the sum
        return below

    def _elbow_out(
        self, Q: NDArray[np.float64], platform: NDArray[np.float64]
    ) -> NDArray[np.bool_]:
        """Mask: every chain elbow-out, i.e. the platform joint, seen from the shoulder in the
        chain's vertical plane, lies at a larger angle than the upper arm: cross(U, T) > 0."""
        s = platform @ CHAIN_DIRS.T - (self.r_F - self.r_M)
        t = platform[:, 2:3]
        with np.errstate(invalid="ignore"):
            cross = np.cos(Q) * t - np.sin(Q) * s
            out: NDArray[np.bool_] = np.all(cross > _MODE_TOL, axis=1)
            return out

    def _why_unreachable(self, p: NDArray[np.float64]) -> str:
        if not np.isfinite(p).all():
            return f"point p_E^D = {p.tolist()} is not finite"
        M = p - self.l_g * _E_Z
        s = M @ CHAIN_DIRS.T - (self.r_F - self.r_M)
        w = M @ _CHAIN_PERP.T
        t = np.full(3, M[2])
        C = (s * s + w * w + t * t + self.l_U**2 - self.l_L**2) / (2.0 * self.l_U)
        rho = np.hypot(s, t)
        where = f"point p_E^D = {np.round(p, 6).tolist()} m"
        for i in range(3):
            if not abs(C[i]) <= rho[i]:
                side = "too far" if C[i] < 0 else "too close"
                return (
                    f"{where} is out of reach of chain {i + 1} "
                    f"({side} for l_U = {self.l_U}, l_L = {self.l_L} m)"
                )
        q = np.arctan2(t, s) - np.arctan2(np.sqrt(np.maximum(rho * rho - C * C, 0.0)), C)
        q = (q + math.pi) % (2.0 * math.pi) - math.pi
        for i in range(3):
            if not self.q_min - _LIMIT_TOL <= q[i] <= self.q_max + _LIMIT_TOL:
                return (
                    f"{where} needs q_{i + 1} = {math.degrees(q[i]):.2f} deg, outside the joint "
                    f"limits "
                    f"[{math.degrees(self.q_min):.2f}, {math.degrees(self.q_max):.2f}] deg"
                )
        return (
            f"{where} would put the platform above the plane of the elbows "
            f"(outside the working mode)"
        )

    def to_dict(self) -> dict[str, Any]:
        """The arm as in its JSON file: lengths [m], ``p_C_B`` [m], joint limits in degrees."""
        d: dict[str, Any] = {name: getattr(self, name) for name in _LENGTH_FIELDS}
        d["p_C_B"] = list(self.p_C_B)
        d["q_min_deg"] = round(math.degrees(self.q_min), 9)
        d["q_max_deg"] = round(math.degrees(self.q_max), 9)
        return d


def _problems(arm: Any) -> Iterator[tuple[str, str]]:
    """Every way the geometry is invalid, as ``(field, problem)``."""
    for name in _LENGTH_FIELDS:
        v = getattr(arm, name)
        if not math.isfinite(v) or v <= 0.0:
            yield name, f"must be a positive, finite length in metres, got {v}"
    if not all(math.isfinite(x) for x in arm.p_C_B) or len(arm.p_C_B) != 3:
        yield "p_C_B", f"must be three finite numbers [m], got {list(arm.p_C_B)}"
    for name in ("q_min", "q_max"):
        v = getattr(arm, name)
        if not math.isfinite(v) or abs(v) >= math.pi:
            yield (
                name,
                f"must be a finite angle within (-180, 180) degrees, got {math.degrees(v)} deg",
            )
    if arm.q_min >= arm.q_max:
        yield (
            "q_min",
            f"must be below q_max ({math.degrees(arm.q_min)} >= {math.degrees(arm.q_max)} deg)",
        )
    if arm.r_M >= arm.r_F:
        yield "r_M", f"the platform ({arm.r_M} m) must be smaller than the base (r_F = {arm.r_F} m)"


def _rows_all(mask: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """``mask.all(axis=1)`` of an (N, 3) mask, a column at a time (numpy's reduction over a short
    last axis runs a loop per row)."""
    out: NDArray[np.bool_] = mask[:, 0] & mask[:, 1] & mask[:, 2]
    return out


def _cross_columns(
    a: list[NDArray[np.float64]], b: list[NDArray[np.float64]]
) -> list[NDArray[np.float64]]:
    """``np.cross`` of vectors given as their three component arrays ``a``, ``b`` (the same
    products and differences, so the same bits), as component arrays."""
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def _dot_columns(a: list[NDArray[np.float64]], b: list[NDArray[np.float64]]) -> NDArray[np.float64]:
    """``np.einsum("ij,ij->i", a, b)`` of vectors given as component arrays, in einsum's order of
    the sum for three terms, ``(a_0 b_0 + a_2 b_2) + a_1 b_1``: the same bits (einsum starts from
    +0, which only the sign of a zero sum could tell; here every use is a squared norm)."""
    out: NDArray[np.float64] = (a[0] * b[0] + a[2] * b[2]) + a[1] * b[1]
    return out


def _vec3(x: ArrayLike, name: str) -> NDArray[np.float64]:
    a = np.asarray(x, dtype=float)
    if a.shape != (3,):
        raise ValueError(f"{name} must have shape (3,), got {a.shape}")
    return a


#: Default arm: a Delta arm sized for a 0.65 m wheelbase quadcopter, chosen so that the
#: computed revised workspace at 8 deg tilt lies within 2 cm of the paper's w_min, w_max and
#: the whole joint box stays clear of singularities (docs/delta-arm.md explains the choice).
DEFAULT_ARM = DeltaArm(
    l_U=0.21,
    l_L=0.41,
    r_F=0.09,
    r_M=0.035,
    l_g=0.06,
    p_C_B=(0.0, 0.0, -0.06),
    q_min=math.radians(-40.0),
    q_max=math.radians(66.0),
)


_JSON_FIELDS = {f.name for f in fields(DeltaArm) if f.name not in ("q_min", "q_max")} | {
    "q_min_deg",
    "q_max_deg",
}


MAX_ARM_BYTES = 1_000_000
"""Largest arm file [bytes] (one is about 300)."""


def load_arm(path: str | Path) -> DeltaArm:
    """Read a ``DeltaArm`` from a JSON object with the field names of the dataclass.

    Lengths and ``p_C_B`` are in metres, the joint limits in degrees (``q_min_deg``,
    ``q_max_deg``). Every key is required and no other key is allowed. Raises ``SceneError``
    naming the file, the field and the problem.
    """
    from .jsonfile import check_decoded, read_text

    source = str(path)
    try:
        text = read_text(path, MAX_ARM_BYTES, "arm")  # a regular file, not /dev/zero or a pipe
    except SceneError as e:
        raise SceneError(
            source, "", e.problem.replace("cannot read file", "cannot read the arm file")
        ) from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as e:
        raise SceneError(
            source, f"line {e.lineno} column {e.colno}", f"invalid JSON: {e.msg}"
        ) from None
    except (RecursionError, ValueError) as e:  # nested too deep; an integer of thousands of digits
        raise SceneError(source, "", f"invalid JSON: {str(e).split(';')[0]}") from None
    check_decoded(data, source)
    if not isinstance(data, dict):
        raise SceneError(
            source, "", f"expected a JSON object with the fields {sorted(_JSON_FIELDS)}"
        )
    unknown = sorted(set(data) - _JSON_FIELDS)
    if unknown:
        raise SceneError(
            source, unknown[0], f"unknown field; the fields are {sorted(_JSON_FIELDS)}"
        )
    missing = sorted(_JSON_FIELDS - set(data))
    if missing:
        raise SceneError(source, missing[0], "missing field")

    def number(key: str, value: Any) -> float:
        if (
            isinstance(value, bool)
            or not isinstance(value, (int, float))
            or not math.isfinite(value)
        ):
            raise SceneError(source, key, f"must be a finite number, got {json.dumps(value)}")
        return float(value)

    values: dict[str, Any] = {}
    for key in sorted(_JSON_FIELDS - {"p_C_B"}):
        values[key] = number(key, data[key])
    p = data["p_C_B"]
    if not isinstance(p, list) or len(p) != 3:
        raise SceneError(
            source, "p_C_B", f"must be a list of three numbers [m], got {json.dumps(p)}"
        )
    values["p_C_B"] = tuple(number(f"p_C_B[{i}]", x) for i, x in enumerate(p))
    values["q_min"] = math.radians(values.pop("q_min_deg"))
    values["q_max"] = math.radians(values.pop("q_max_deg"))

    for location, problem in _problems(SimpleNamespace(**values)):
        location = {"q_min": "q_min_deg", "q_max": "q_max_deg"}.get(location, location)
        raise SceneError(source, location, problem)
    return DeltaArm(**values)
