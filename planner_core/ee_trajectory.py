"""End-effector trajectory (paper Sec. V-A, V-B): the initial condition and the Bezier QP.

The reach is one Bezier of degree ``n_E`` on ``[t_B, t_G]``, ``tau = (t - t_B) / s_E``,
``s_E = t_G - t_B``; the retract after the grip is planned the same way, mirrored in time (it
starts at the object at rest and ends at the top point moving with the base).

QP over the control points ``c_i`` [m] (``n_E + 1`` per axis):

    min  J_J + J_O,   J_J = int_0^1 ||d^3 p / dtau^3||^2 dtau / h   (jerk in normalised time, over
                      h, the mean diagonal of its Hessian; the physical integral is h J_J / s_E^5)
                      J_O = sum_k lambda_k sum_i ||c_i - p_M,k||^2  (collision term, Sec. V-C)
    s.t. endpoints:   c_0 = p_0, D1 c / s_E = v_0, D2 c / s_E^2 = a_0; likewise at the other end
         velocity:    |D1 c / s_E|     <= v_Emax  per axis
         acceleration:|D2 c / s_E^2|   <= a_Emax  per axis
         geometric feasibility:  w_min + e <= R_psi^T (c_i - c_B,i) <= w_max - e
             with c_B the least-squares degree-n_E fit of the base on the window and e its
             measured largest error, so the real base satisfies the box too (READING-NOTES 4, 5)
         grasp cone: every control point d_j of the sub-curve near the object (de Casteljau
             split at tau_C) satisfies, in the task's yaw frame l = R_psi^T (d_j - p_O),
             |l_x| <= tan(gamma) l_z and |l_y| <= tan(gamma) l_z (READING-NOTES 9).

Normalising the jerk term makes the collision weights mean the same for every degree and
duration (the raw jerk Hessian of a degree-10 curve has entries of order 1e5, which no weight on
the paper's scale could move); with alpha = 3 the loop clears an obstacle in a few iterations.
Only ``q`` and the Hessian's diagonal change between iterations. Solved by Clarabel
(docs/deviations.md, "Base QP solver").
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import bezier
from .errors import PlanningError
from .frames import yaw_matrix
from .params import Params
from .qp import QPResult
from .qp_reduced import ReducedQP, solve_reduced
from .trajectory import PiecewiseBezier

FAMILIES = ("endpoints", "jerk_step", "velocity", "acceleration", "geometric", "cone")
LIMIT_PIECES = 4
"""De Casteljau pieces whose control points bound the EE's velocity and acceleration curves."""
JERK_STEP = 10.0
"""Largest step [m/s^3] per axis of the EE's jerk where a reach or retract meets the grip or the
flight. Position, velocity and acceleration are continuous there; an unbounded jerk step would
make a short, fast reach kink: the samples' second differences then stray from the stated
acceleration by ``step * dt / 6`` (0.017 m/s^2 at this step and 10 ms, a third of the verifier's
``ACCELERATION_AGREEMENT_TOL``)."""


class YawFunction(Protocol):
    """Yaw [rad] (``order`` 0) or its ``order``-th time derivative at times ``t`` [s], e.g.
    ``base_trajectory.YawProfile``."""

    def __call__(self, t: ArrayLike, order: int = 0) -> NDArray[np.float64]: ...


def top_point(w_min: ArrayLike, w_max: ArrayLike, tilt_margin: float = 0.03) -> NDArray[np.float64]:
    """``p_top^B`` [m]: the retracted EE position in the body frame while flying (eq. p_top_B with
    the top read physically as ``w_z,max``, READING-NOTES 2), lowered by ``tilt_margin`` so that the
    point stays inside the revised box when the base is tilted by a few degrees at ``t_B``, and the
    retract, which must arrive there moving with the base, has room to settle without overshoot."""
    w_min, w_max = np.asarray(w_min, float), np.asarray(w_max, float)
    return np.array(
        [0.5 * (w_min[0] + w_max[0]), 0.5 * (w_min[1] + w_max[1]), w_max[2] - tilt_margin]
    )


def ee_flight_states(
    pB: NDArray[np.float64],
    vB: NDArray[np.float64],
    aB: NDArray[np.float64],
    psi: NDArray[np.float64],
    dpsi: NDArray[np.float64],
    ddpsi: NDArray[np.float64],
    p_top: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """EE position, velocity, acceleration (m, 3) while flying: ``p_E = p_B + R_psi p_top``, so
    with ``o = R_psi p_top``, ``v = v_B + psi' e3 x o`` and
    ``a = a_B + psi'' e3 x o - psi'^2 o_xy``.

    The paper writes ``p_B + R_B p_top`` with the full flatness attitude (eq. p_e_tb). We hold the
    EE at the top point in the *yaw* frame instead (the arm levels it under the tilting base): the
    flatness tilt rate jumps wherever the base's jerk does, and the rigid model handed the reach an
    initial EE velocity up to 0.3 m/s off the base's, which made it infeasible. The IK of the real
    attitude still decides reachability (``W_R`` is inside every tilted workspace), and the
    verifier checks it (docs/deviations.md)."""
    c, s = np.cos(psi), np.sin(psi)
    ox, oy = c * p_top[0] - s * p_top[1], s * p_top[0] + c * p_top[1]
    # a column at a time (numpy loops per row on (m, 3) against (m, 1)), each element the same
    # operations on the same numbers as the rows ``o``, ``perp = e3 x o = (-oy, ox, 0)`` and
    # ``flat = (ox, oy, 0)`` would give
    sq, zero = dpsi**2, np.zeros_like(psi)
    p, v, a = np.empty_like(pB), np.empty_like(vB), np.empty_like(aB)
    for i, (o_i, perp_i, flat_i) in enumerate(((ox, -oy, ox), (oy, ox, oy), (None, zero, zero))):
        p[:, i] = pB[:, i] + (p_top[2] if o_i is None else o_i)
        v[:, i] = vB[:, i] + dpsi * perp_i
        a[:, i] = aB[:, i] + ddpsi * perp_i - sq * flat_i
    return p, v, a


def initial_condition(
    base: PiecewiseBezier, yaw_fn: YawFunction, t: float, p_top: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """EE position, velocity and acceleration at ``t`` (Sec. V-A), exactly (``ee_flight_states``);
    the paper's differences would approximate the same quantities."""
    tt = np.array([t])
    pB, vB, aB = base.evaluate_many(tt, (0, 1, 2))
    return _flight_state(
        pB[0], vB[0], aB[0], yaw_fn(tt)[0], yaw_fn(tt, 1)[0], yaw_fn(tt, 2)[0], p_top
    )


def _flight_state(
    pB: NDArray[np.float64],
    vB: NDArray[np.float64],
    aB: NDArray[np.float64],
    psi: np.float64,
    dpsi: np.float64,
    ddpsi: np.float64,
    p_top: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """``ee_flight_states`` of one sample (base position, velocity, acceleration (3,), yaw and its
    derivatives), the same operations on scalars: the same values, bit for bit, without the
    array set-up."""
    c, s = np.cos(psi), np.sin(psi)
    ox, oy = c * p_top[0] - s * p_top[1], s * p_top[0] + c * p_top[1]
    p = pB + np.array([ox, oy, p_top[2]])
    v = vB + np.array([dpsi * -oy, dpsi * ox, dpsi * 0.0])
    sq = dpsi * dpsi  # what ``dpsi**2`` computes on an array (a square, not ``pow``)
    a = (
        aB
        + np.array([ddpsi * -oy, ddpsi * ox, ddpsi * 0.0])
        - np.array([sq * ox, sq * oy, sq * 0.0])
    )
    return p, v, a


def fit_base(
    base: PiecewiseBezier, t0: float, t1: float, n: int, samples: int = 64
) -> tuple[NDArray[np.float64], float]:
    """Least-squares degree-``n`` fit of the base on ``[t0, t1]`` and its largest error [m] over a
    denser check (per axis, the quantity the geometric box is shrunk by)."""
    tau, chk, F, B = _fit_matrices(n, samples)
    ctrl = F @ base.evaluate(t0 + tau * (t1 - t0))
    err = np.abs(B @ ctrl - base.evaluate(t0 + chk * (t1 - t0)))
    return ctrl, float(err.max())


@lru_cache(maxsize=None)
def _fit_matrices(
    n: int, samples: int
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """What ``fit_base`` reads that depends on the degree ``n`` and ``samples`` alone: the fitting
    times, the check's, the least-squares map (``bezier.fit_matrix``) and the Bernstein basis at the
    check's times (read-only)."""
    tau = np.linspace(0.0, 1.0, samples)
    chk = np.linspace(0.0, 1.0, 4 * samples + 1)
    out = (tau, chk, bezier.fit_matrix(tau, n), bezier.bernstein(n, chk))
    for a in out:
        a.setflags(write=False)
    return out


@dataclass(frozen=True)
class EEProblem:
    """One reach (``approach=True``: ends at the object) or retract (starts at the object)."""

    t0: float
    t1: float
    p0: NDArray[np.float64]
    v0: NDArray[np.float64]
    a0: NDArray[np.float64]
    p1: NDArray[np.float64]
    v1: NDArray[np.float64]
    a1: NDArray[np.float64]
    base_ctrl: NDArray[np.float64]
    fit_error: float
    yaw: float
    p_O: NDArray[np.float64]
    approach: bool
    w_min: NDArray[np.float64]
    w_max: NDArray[np.float64]
    cone_time: float | None = None
    """How long [s] the EE stays in the grasp cone next to the object (None: the last
    ``1 - tau_C`` of the window, as the paper's fraction)."""
    j0: NDArray[np.float64] | None = None
    """Jerk [m/s^3] of the motion before ``t0`` (None: free): the window's jerk starts within
    ``JERK_STEP`` of it per axis. The pipeline gives zero at the object (the grip holds still) and
    the base's where the arm hands over to flight."""
    j1: NDArray[np.float64] | None = None
    """Jerk [m/s^3] of the motion after ``t1``, likewise."""

    @property
    def duration(self) -> float:
        return self.t1 - self.t0

    def cone_split(self, tau_C: float) -> float:
        """Where, in normalised time, the cone part of the window begins (reach) or ends
        (retract): a reach longer than its cone time keeps the cone for that time only."""
        share = (
            1.0 - tau_C
            if self.cone_time is None
            else min(1.0 - tau_C, self.cone_time / self.duration)
        )
        return 1.0 - share if self.approach else share


@dataclass
class _Rows:
    """Constraint rows ``lo <= G c <= hi`` of the EE QP collected by family, as dense blocks
    (variables axis-major: x's ``n + 1`` control points, then y's, then z's; ``kron(I_3, M)``
    applies ``M`` to every axis)."""

    blocks: list[NDArray[np.floating[Any]]] = field(default_factory=list)
    lo: list[NDArray[np.float64]] = field(default_factory=list)
    hi: list[NDArray[np.float64]] = field(default_factory=list)
    family: list[str] = field(default_factory=list)

    def add(
        self, rows: NDArray[np.floating[Any]], lower: ArrayLike, u: ArrayLike, family: str
    ) -> None:
        self.blocks.append(rows)
        self.lo.append(np.broadcast_to(np.asarray(lower, float), len(rows)))
        self.hi.append(np.broadcast_to(np.asarray(u, float), len(rows)))
        self.family.extend([family] * len(rows))

    def assemble(
        self, n_vars: int
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.str_]]:
        """``(G, lo, hi, family)`` of all rows so far (dense ``G``; no rows: a 0 x ``n_vars``)."""
        G = np.vstack(self.blocks).astype(np.float64) if self.blocks else np.zeros((0, n_vars))
        lo = np.concatenate(self.lo) if self.lo else np.zeros(0)
        hi = np.concatenate(self.hi) if self.hi else np.zeros(0)
        return G, lo, hi, np.array(self.family)


def _column_products(A: NDArray[np.float64], x: NDArray[np.float64]) -> NDArray[np.float64]:
    """``A x`` summed column after column from 0, the order of a CSC product (the rows' bounds
    as they were when ``A`` was sparse, to the bit; a BLAS product sums in its own order)."""
    if A.size == 0:
        return np.zeros(len(A))
    out: NDArray[np.float64] = 0.0 + np.cumsum(A * x, axis=1)[:, -1]
    return out


def _per_axis(M: NDArray[np.float64]) -> NDArray[np.float64]:
    """``kron(I_3, M)``: ``M`` applied to every axis's control points (blocks on the diagonal)."""
    r, c = M.shape
    out = np.zeros((3 * r, 3 * c))
    for a in range(3):
        out[a * r : (a + 1) * r, a * c : (a + 1) * c] = M
    return out


def _kron_identity(R: NDArray[np.float64], n1: int) -> NDArray[np.float64]:
    """``kron(R, I_n1)``: row ``(r, i)``, column ``(a, i)`` holds ``R[r, a]``."""
    out = np.zeros((R.shape[0] * n1, R.shape[1] * n1))
    i = np.arange(n1)
    for r in range(R.shape[0]):
        for a in range(R.shape[1]):
            out[r * n1 + i, a * n1 + i] = R[r, a]
    return out


@lru_cache(maxsize=None)
def _limit_matrix(n: int, order: int) -> NDArray[np.float64]:
    """The control points of the ``LIMIT_PIECES`` de Casteljau pieces of the ``order``-th
    tau-derivative of a degree-``n`` curve from its own (read-only)."""
    M = bezier.hull_matrix(n - order, LIMIT_PIECES) @ bezier.derivative_matrix(n, order)
    M.setflags(write=False)
    return M


def _endpoint_rows(rows: _Rows, prob: EEProblem, n: int) -> None:
    """``c_0 = p_0``, ``D1 c / s_E = v_0``, ``D2 c / s_E^2 = a_0`` and likewise at the end."""
    n1, s = n + 1, prob.duration
    D1, D2 = bezier.derivative_matrix(n, 1), bezier.derivative_matrix(n, 2)
    E = np.vstack(
        [np.eye(n1)[0], D1[0] / s, D2[0] / s**2, np.eye(n1)[-1], D1[-1] / s, D2[-1] / s**2]
    )
    vals = np.stack([prob.p0, prob.v0, prob.a0, prob.p1, prob.v1, prob.a1])  # (6, 3)
    rows.add(_per_axis(E), vals.T.ravel(), vals.T.ravel(), "endpoints")


def _jerk_step_rows(rows: _Rows, prob: EEProblem, n: int) -> None:
    """``|D3 c / s_E^3 - j| <= JERK_STEP`` per axis at each end whose neighbouring jerk ``j``
    [m/s^3] is given (``prob.j0``, ``prob.j1``)."""
    s = prob.duration
    D3 = bezier.derivative_matrix(n, 3)
    for jerk, row in ((prob.j0, D3[0]), (prob.j1, D3[-1])):
        if jerk is not None:
            # Rows of unit norm: the raw ones (entries ~ n^3 / s^3) slow ADMM tenfold.
            k = float(np.linalg.norm(row)) / s**3
            j = np.asarray(jerk, float)
            rows.add(
                _per_axis(row[None] / (s**3 * k)),
                (j - JERK_STEP) / k,
                (j + JERK_STEP) / k,
                "jerk_step",
            )


def _limit_rows(rows: _Rows, prob: EEProblem, n: int, params: Params, family: str) -> None:
    """``|H_v D1 c / s_E| <= v_Emax`` ("velocity") or ``|H_a D2 c / s_E^2| <= a_Emax``
    ("acceleration") per axis, on the control points of the derivative curve's ``LIMIT_PIECES``
    de Casteljau pieces: sufficient like the paper's bound on its own control points, and much
    closer to the curve."""
    order, limit = (1, params.ee_v_max) if family == "velocity" else (2, params.ee_a_max)
    M = _limit_matrix(n, order)
    rows.add(_per_axis(M / prob.duration**order), -limit, limit, family)


def _geometric_rows(rows: _Rows, prob: EEProblem, n: int, Rt: NDArray[np.float64]) -> None:
    """``w_min + e <= R_psi^T (c_i - c_B,i) <= w_max - e``: row ``(r, i)`` is ``R^T[r] . c_i``
    for control point ``i`` and local axis ``r``, its bounds offset by ``R^T[r] . c_B,i``."""
    n1 = n + 1
    lo_box = np.asarray(prob.w_min) + prob.fit_error
    hi_box = np.asarray(prob.w_max) - prob.fit_error
    if np.any(lo_box > hi_box):
        raise PlanningError("ee_trajectory", "the base fit error exceeds the revised workspace box")
    G = _kron_identity(Rt, n1)  # rows (r, i)
    off = (prob.base_ctrl @ Rt.T).T.ravel()  # (r, i): R^T[r] . c_B,i
    rows.add(G, np.repeat(lo_box, n1) + off, np.repeat(hi_box, n1) + off, "geometric")


def _cone_rows(
    rows: _Rows, prob: EEProblem, n: int, Rt: NDArray[np.float64], params: Params
) -> None:
    """Grasp cone: ``g . (d_j - p_O) <= 0`` for the four planes ``g = +-R^T[ax] - tan(gamma)
    R^T[z]`` (``ax`` = x, y) and every control point ``d_j`` of the sub-curve next to the object
    (de Casteljau split at ``prob.cone_split(tau_C)``)."""
    n1 = n + 1
    L, Rm = bezier.split_matrices(n, prob.cone_split(params.tau_C))
    S = Rm if prob.approach else L
    tg = np.tan(params.grasp_cone)
    # The three sub-curve points at the object equal p_O (rest there): rows 0 <= 0 that only make
    # the problem degenerate for the solver's polishing step.
    S = S[: n1 - 3] if prob.approach else S[3:]
    g = np.array([sign * Rt[ax] - tg * Rt[2] for ax in (0, 1) for sign in (1.0, -1.0)])
    rows.add(
        np.vstack([np.hstack([gk[a] * S for a in range(3)]) for gk in g]),
        -np.inf,
        np.repeat(g @ prob.p_O, len(S)),
        "cone",
    )


def _constraint_rows(prob: EEProblem, params: Params, families: tuple[str, ...]) -> _Rows:
    """The rows of the selected families, in the order of ``FAMILIES``."""
    n = params.ee_degree
    rows = _Rows()
    if "endpoints" in families:
        _endpoint_rows(rows, prob, n)
    if "jerk_step" in families:
        _jerk_step_rows(rows, prob, n)
    for family in ("velocity", "acceleration"):
        if family in families:
            _limit_rows(rows, prob, n, params, family)
    Rt = yaw_matrix(prob.yaw).T
    if "geometric" in families:
        _geometric_rows(rows, prob, n, Rt)
    if "cone" in families:
        _cone_rows(rows, prob, n, Rt, params)
    return rows


@lru_cache(maxsize=None)
def _jerk_hessian(n: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The normalised jerk Hessian of a degree-``n`` axis (``2 H / mean(diag H)``, see the module
    docstring) and the same for the three axes, ``kron(I_3, .)`` (read-only)."""
    H = bezier.cost_hessian(n, 3, 1.0)
    Hn = 2.0 * H / np.mean(np.diag(H))
    H3 = np.asarray(np.kron(np.eye(3), Hn), np.float64)
    Hn.setflags(write=False)
    H3.setflags(write=False)
    return Hn, H3


class EEQP:
    """The end-effector QP of one ``EEProblem``; ``families`` selects the constraint families
    (all by default; tests drop one at a time to show each one matters)."""

    def __init__(
        self,
        prob: EEProblem,
        params: Params,
        families: tuple[str, ...] = FAMILIES,
        reuse: EEQP | None = None,
    ):
        """``reuse``: an EEQP of the same phase (a shorter window of the arm) whose solver set-up
        this one takes when the patterns of their matrices agree (only values change with the
        window's length): ``reuse`` then sets up again if it is solved again."""
        n = params.ee_degree
        self.n, self.prob, self.params = n, prob, params
        self._H, H3 = _jerk_hessian(n)
        self.lambdas: list[float] = []
        self.mirrors: list[NDArray[np.float64]] = []
        self.A, self.l, self.u, self.family = _constraint_rows(prob, params, families).assemble(
            3 * (n + 1)
        )
        # The solver works on y = c - p_O: centred on the object the numbers are centimetres,
        # not metres of world position, and OSQP needs 75-150 iterations instead of 7,000.
        self._shift = np.repeat(np.asarray(prob.p_O, float), n + 1)
        As = _column_products(self.A, self._shift)
        self._l, self._u = self.l - As, self.u - As
        # The collision terms add ``2 lambda I`` to the Hessian: a shift the reduced problem
        # updates in place (``ReducedQP``, ``shifts=True``).
        self._qp = ReducedQP(
            H3,
            self._q_shifted(),
            self.A,
            self._l,
            self._u,
            shifts=True,
        )
        if reuse is not None:
            self._qp.adopt_solver(reuse._qp)
        self._pending = False  # collision terms changed since the last solve
        self._last: tuple[QPResult, NDArray[np.float64] | None] | None = None

    def _P(self) -> NDArray[np.float64]:
        lam = float(sum(self.lambdas))
        return _per_axis(self._H + 2.0 * lam * np.eye(self.n + 1))

    def _q(self) -> NDArray[np.float64]:
        q = np.zeros(3 * (self.n + 1))
        for lam, pm in zip(self.lambdas, self.mirrors):
            q -= 2.0 * lam * np.repeat(pm, self.n + 1)
        return q

    def _q_shifted(self) -> NDArray[np.float64]:
        """The linear term for ``y = c - p_O``: ``q + P p_O`` (``P`` block diagonal, without
        building it)."""
        n1, lam = self.n + 1, float(sum(self.lambdas))
        Hs = (self._H @ self._shift.reshape(3, n1).T).T.ravel()
        q: NDArray[np.float64] = self._q() + Hs + 2.0 * lam * self._shift
        return q

    def set_collision_terms(self, lambdas: list[float], mirrors: list[NDArray[np.float64]]) -> None:
        """Replace the collision term's weights and mirror points for the next ``solve``."""
        self.lambdas, self.mirrors = list(lambdas), [np.asarray(m, float) for m in mirrors]
        self._pending = True

    def solve(self) -> tuple[QPResult, NDArray[np.float64] | None]:
        """Solve (the result is kept until the collision terms change: a second call is free)."""
        if self._last is None or self._pending:
            res = (
                self._qp.solve(q=self._q_shifted(), shift=2.0 * float(sum(self.lambdas)))
                if self._pending
                else self._qp.solve()
            )
            self._pending = False
            self._last = (res, (res.x + self._shift).reshape(3, self.n + 1).T if res.ok else None)
        return self._last

    def curve(self, ctrl: NDArray[np.float64]) -> PiecewiseBezier:
        return PiecewiseBezier(np.array([self.prob.t0, self.prob.t1]), ctrl[None])

    def diagnose(self) -> str | None:
        """The first constraint family whose removal makes the QP feasible, or None."""
        for family in ("cone", "geometric", "acceleration", "velocity", "jerk_step"):
            m = self.family == family
            if not m.any():
                continue
            As = _column_products(self.A, self._shift)
            lo, u = self.l - As, self.u - As
            lo[m], u[m] = -np.inf, np.inf
            if solve_reduced(self._P(), self._q_shifted(), self.A, lo, u).ok:
                return family
        return None


FAMILY_WORDS = {
    "cone": "the grasp cone (the approach cannot stay inside it)",
    "jerk_step": "the bound on the EE's jerk step where the arm meets the grip or the flight",
    "geometric": "geometric feasibility (the EE cannot stay inside the revised workspace relative "
    "to the base)",
    "acceleration": "the EE acceleration limits",
    "velocity": "the EE velocity limits",
    None: "the combination of endpoints, limits, workspace and cone",
}
