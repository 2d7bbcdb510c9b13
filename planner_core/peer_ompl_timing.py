"""The OMPL peer's time scaling: its path of straight configuration-space segments (and its straight
reaches) played from rest to rest under the same limits as our planner's plans, and sampled as a
plan's samples.

Each piece runs along a straight line from rest to rest, ``x(t) = x0 + s(t) (x1 - x0)``, with the
same profile ``s(t)`` in ``[0, 1]`` (``Profile``): the speed ramps up and down along a quintic
smootherstep (``v = v_c (10u^3 - 15u^4 + 6u^5)``, ``u = t / T_a``), with a cruise at ``v_c``
between when the line is long enough. The acceleration and the jerk are continuous (both zero at
the ends and at the cruise: the flatness attitude does not jump, and the verifier's second
differences, which a jump of the jerk would throw off by ``h/3`` of it, agree); the acceleration
peaks at ``1.875 v_c / T_a``. A scalar limit on ``ds/dt`` and on
``d^2s/dt^2`` per piece carries every per-axis limit:

- a configuration segment (``JointLine``): per axis ``|v_B| <= base_v_max``, ``|a_B| <=
  base_a_max``; the tilt ``acos(r3 . e3)`` of the flatness attitude at most ``tilt_max``; the yaw's
  rate and acceleration those of the base's over ``r_S`` (the rotor's rim no faster than the base);
  the arm's point in the world relative to the base, ``R_psi p_E^B(q_arm)``, per axis within
  ``ee_v_max`` and ``ee_a_max`` (its derivatives along the line bounded on a fine grid);
- a reach or retract (``EELine``, base at rest): the end-effector per axis within ``ee_v_max``,
  ``ee_a_max``;
- a grip (``Hold``): nothing moves for ``t_grip``.

A piece stops at its end: the peer stops at every vertex of its (simplified) path. That is what
a first time scaling does; a blended one (TOPP-RA on a smoothed path) would fly faster, so the
flight times of the peer are an upper bound of what it could do.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol, Sequence

import numpy as np
from numpy.typing import NDArray

from .frames import yaw_matrices
from .plan import Phase, Samples

if TYPE_CHECKING:
    from .delta import DeltaArm
    from .params import Params

F64 = NDArray[np.float64]
GRID = 33
"""Points along a configuration segment where the arm's derivatives are bounded."""
DELTA = 1e-4
"""Step in ``s`` of the central differences of the arm's point."""
PEAK = 1.875
"""Peak acceleration of a ramp of the profile, in units of ``v_c / T_a``."""


@dataclass(frozen=True)
class Profile:
    """``s(t)`` on ``[0, T]`` from rest to rest over ``[0, 1]`` with ``|ds/dt| <= v`` and
    ``|d^2s/dt^2| <= a`` (see the module docstring)."""

    v_c: float
    T_a: float
    T_c: float

    @classmethod
    def limited(cls, v: float, a: float) -> Profile:
        v_c = v if PEAK * v * v / a <= 1.0 else math.sqrt(a / PEAK)
        T_a = PEAK * v_c / a
        return cls(v_c, T_a, max(0.0, (1.0 - v_c * T_a) / v_c))

    @property
    def T(self) -> float:
        return 2.0 * self.T_a + self.T_c

    def __call__(self, t: F64) -> tuple[F64, F64, F64]:
        """``(s, ds/dt, d^2s/dt^2)`` at the times ``t`` (clipped to ``[0, T]``)."""
        t = np.clip(np.asarray(t, float), 0.0, self.T)
        back = t > self.T_a + self.T_c
        tau = np.where(back, self.T - t, t)
        u = np.clip(tau / self.T_a, 0.0, 1.0)
        ramp = u < 1.0
        s1 = self.v_c * self.T_a * u**4 * (2.5 - 3.0 * u + u**2)
        s = np.where(ramp, s1, 0.5 * self.v_c * self.T_a + self.v_c * (tau - self.T_a))
        v = np.where(ramp, self.v_c * u**3 * (10.0 - 15.0 * u + 6.0 * u**2), self.v_c)
        a = np.where(ramp, self.v_c * 30.0 * u**2 * (1.0 - u) ** 2 / self.T_a, 0.0)
        return np.where(back, 1.0 - s, s), v, np.where(back, -a, a)


@dataclass(frozen=True)
class State:
    """Samples of a piece: base position, velocity, acceleration (K, 3), yaw (K,), end-effector
    position, velocity, acceleration (K, 3) [m, s, rad]."""

    p_B: F64
    v_B: F64
    a_B: F64
    yaw: F64
    p_E: F64
    v_E: F64
    a_E: F64


class Piece(Protocol):
    phase: Phase

    @property
    def T(self) -> float: ...

    def at(self, t: F64) -> State: ...


def _safe_ratio(limit: float, extent: float) -> float:
    return math.inf if extent <= 1e-12 else limit / extent


class JointLine:
    """The straight configuration segment ``q0 -> q1`` (7,) played from rest to rest."""

    phase = Phase.FLYING

    def __init__(self, q0: F64, q1: F64, params: Params, arm: DeltaArm) -> None:
        self.q0, self.dq, self.arm = np.asarray(q0, float), np.asarray(q1, float) - q0, arm
        dx, dpsi = self.dq[:3], abs(float(self.dq[3]))
        tan_t = math.tan(params.tilt_max)
        s = np.linspace(0.0, 1.0, GRID)
        r1, r2 = (np.abs(d).max() for d in self._rel_derivatives(s)[1:])
        ext = float(np.abs(dx).max())
        v = min(
            _safe_ratio(params.base_v_max, ext),
            _safe_ratio(params.base_v_max / params.r_S, dpsi),
            _safe_ratio(params.ee_v_max, float(r1)),
            math.sqrt(_safe_ratio(0.5 * params.ee_a_max, float(r2))),
        )
        a = min(
            _safe_ratio(params.base_a_max, ext),
            _safe_ratio(params.base_a_max / params.r_S, dpsi),
            _safe_ratio(tan_t * params.gravity, math.hypot(dx[0], dx[1]) + tan_t * abs(dx[2])),
            _safe_ratio(0.5 * params.ee_a_max, float(r1)),
        )
        self.profile = Profile.limited(min(v, 1e6), min(a, 1e6))

    @property
    def T(self) -> float:
        return self.profile.T

    def _rel(self, s: F64) -> F64:
        q = self.q0 + np.asarray(s)[:, None] * self.dq
        e_B, _ = self.arm.fk_body_many(q[:, 4:7])
        rel: F64 = np.einsum("nij,nj->ni", yaw_matrices(q[:, 3]), e_B)
        return rel

    def _rel_derivatives(self, s: F64) -> tuple[F64, F64, F64]:
        """The arm's point relative to the base in the world, ``R_psi p_E^B``, and its first and
        second derivatives in ``s`` (central differences a step ``DELTA`` inside the segment)."""
        c = np.clip(s, DELTA, 1.0 - DELTA)
        lo, mid, hi = self._rel(c - DELTA), self._rel(c), self._rel(c + DELTA)
        return self._rel(s), (hi - lo) / (2 * DELTA), (hi - 2 * mid + lo) / DELTA**2

    def at(self, t: F64) -> State:
        s, sd, sdd = self.profile(t)
        q = self.q0 + s[:, None] * self.dq
        rel, rel_s, rel_ss = self._rel_derivatives(s)
        v_B, a_B = sd[:, None] * self.dq[:3], sdd[:, None] * self.dq[:3]
        v_E = v_B + sd[:, None] * rel_s
        a_E = a_B + sdd[:, None] * rel_s + (sd * sd)[:, None] * rel_ss
        return State(q[:, :3], v_B, a_B, q[:, 3], q[:, :3] + rel, v_E, a_E)


class EELine:
    """A reach (or retract): the base at rest at ``p_B`` with yaw ``psi``, the end-effector
    straight from ``p0`` to ``p1`` [m] in the world, from rest to rest."""

    def __init__(
        self, p_B: F64, psi: float, p0: F64, p1: F64, params: Params, phase: Phase
    ) -> None:
        self.p_B, self.psi, self.p0 = np.asarray(p_B, float), psi, np.asarray(p0, float)
        self.d, self.phase = np.asarray(p1, float) - self.p0, phase
        ext = float(np.abs(self.d).max())
        self.profile = Profile.limited(
            min(_safe_ratio(params.ee_v_max, ext), 1e6), min(_safe_ratio(params.ee_a_max, ext), 1e6)
        )

    @property
    def T(self) -> float:
        return self.profile.T

    def at(self, t: F64) -> State:
        s, sd, sdd = self.profile(t)
        k = len(s)
        zero = np.zeros((k, 3))
        return State(
            np.tile(self.p_B, (k, 1)),
            zero,
            zero,
            np.full(k, self.psi),
            self.p0 + s[:, None] * self.d,
            sd[:, None] * self.d,
            sdd[:, None] * self.d,
        )


class Hold:
    """Everything at rest for ``T`` [s]: base at ``p_B``, yaw ``psi``, end-effector at ``p_E``."""

    def __init__(self, p_B: F64, psi: float, p_E: F64, T: float, phase: Phase) -> None:
        self.p_B, self.psi, self.p_E, self._T, self.phase = p_B, psi, p_E, T, phase

    @property
    def T(self) -> float:
        return self._T

    def at(self, t: F64) -> State:
        k = len(t)
        zero = np.zeros((k, 3))
        p_B, p_E = np.tile(self.p_B, (k, 1)), np.tile(self.p_E, (k, 1))
        return State(p_B, zero, zero, np.full(k, self.psi), p_E, zero, zero)


def starts(pieces: Sequence[Piece]) -> F64:
    """The start time of each piece and the end of the last (len + 1,) [s]."""
    return np.concatenate([[0.0], np.cumsum([p.T for p in pieces])])


def sample(pieces: Sequence[Piece], dt: float) -> Samples:
    """The pieces played one after the other, sampled at a step of at most ``dt`` [s] (the last
    sample at the end), as a plan's ``Samples`` (no joint angles: the verifier finds its own)."""
    t0 = starts(pieces)
    n = max(2, int(math.ceil(t0[-1] / dt - 1e-9)) + 1)
    t = np.linspace(0.0, t0[-1], n)
    which = np.clip(np.searchsorted(t0, t, side="right") - 1, 0, len(pieces) - 1)
    parts: list[State] = []
    phase: list[Phase] = []
    for k, piece in enumerate(pieces):
        sel = which == k
        parts.append(piece.at(t[sel] - t0[k]))
        phase += [piece.phase] * int(sel.sum())
    cat = {f: np.concatenate([getattr(p, f) for p in parts]) for f in State.__dataclass_fields__}
    return Samples(
        dt=dt,
        t=t,
        base_position=cat["p_B"],
        base_velocity=cat["v_B"],
        base_acceleration=cat["a_B"],
        base_yaw=cat["yaw"],
        ee_position=cat["p_E"],
        ee_velocity=cat["v_E"],
        ee_acceleration=cat["a_E"],
        phase=tuple(phase),
    )
