"""Bezier toolkit (paper Sec. II-C): Bernstein basis, derivatives, split, cost Hessians, fitting.

Conventions, stated once for every function here:

- A curve of degree ``n`` in ``d`` dimensions is its control points ``ctrl`` of shape
  ``(n + 1, d)``, always 2-D (a scalar curve is ``(n + 1, 1)``). Units are those of the
  quantity, e.g. [m] for a position.
- ``tau`` is the normalised parameter in [0, 1] [-]. A segment of duration ``s`` [s] is
  ``p(t) = sum_i c_i b_{i,n}(t / s)`` for ``t`` in [0, s], so a time derivative is a
  tau-derivative divided by ``s^k``::

      d^k p / dt^k (t) = s^(-k) * d^k p / dtau^k (t / s)

  i.e. ``evaluate(derivative(ctrl, k), t / s) / s**k``.
- Every map is linear in the control points and acts on all axes at once: ``M @ ctrl``.
- A ``tau`` outside [0, 1] by at most ``TAU_TOL`` is clipped (``t / s`` rounding); further
  out is a ``ValueError``, since extrapolating a segment is always a caller's bug here.
- The derivative of order ``k > n`` is the zero curve, returned as degree 0: one zero control
  point, so ``derivative_matrix(n, k)`` is ``(1, n + 1)`` zeros and ``evaluate`` still works.
- Cached matrices (``derivative_matrix``, ``elevate_matrix``) are shared and read-only; copy
  before editing one in place.

Invalid arguments raise ``ValueError`` naming the argument.
"""

from __future__ import annotations

import math
import operator
from functools import lru_cache
from typing import SupportsIndex

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "TAU_TOL",
    "bernstein",
    "bernstein_powers",
    "bernstein_of_powers",
    "evaluate",
    "derivative_matrix",
    "derivative",
    "split_matrices",
    "cost_hessian",
    "elevate_matrix",
    "hull_matrix",
    "fit_matrix",
    "fit",
]

TAU_TOL = 1e-9
"""How far [-] a ``tau`` may stray outside [0, 1] before it is an error rather than rounding."""

# Below this ratio of smallest to largest singular value the fit is ill-posed, not just noisy.
_FIT_RCOND = 1e-12


# --- argument checks ---------------------------------------------------------------------------


def _check_int(value: SupportsIndex, name: str, minimum: int) -> int:
    # bool is an int subclass; a degree of True is always a mistake.
    if isinstance(value, bool):
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    try:
        v = operator.index(value)
    except TypeError:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}") from None
    if v < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {v}")
    return v


def _check_tau(tau: ArrayLike, name: str = "tau") -> NDArray[np.float64]:
    """``tau`` as a 1-D float array in [0, 1]; a scalar becomes shape (1,)."""
    t = np.asarray(tau, dtype=float)
    if t.ndim > 1:
        raise ValueError(f"{name} must be a scalar or a 1-D array, got shape {t.shape}")
    t = np.atleast_1d(t)
    # Written so that NaN fails too.
    if not np.all((t >= -TAU_TOL) & (t <= 1.0 + TAU_TOL)):
        bad = t[~((t >= -TAU_TOL) & (t <= 1.0 + TAU_TOL))][0]
        raise ValueError(f"{name} must lie in [0, 1], got {bad!r}")
    clipped: NDArray[np.float64] = np.clip(t, 0.0, 1.0)
    return clipped


def _check_ctrl(ctrl: ArrayLike) -> NDArray[np.float64]:
    c = np.asarray(ctrl, dtype=float)
    if c.ndim != 2 or c.shape[0] < 1 or c.shape[1] < 1:
        raise ValueError(
            f"ctrl must have shape (n + 1, d) with n >= 0, d >= 1, got shape {c.shape}"
            " (use ctrl.reshape(-1, 1) for a scalar curve)"
        )
    return c


def _readonly(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


# --- cached building blocks --------------------------------------------------------------------


@lru_cache(maxsize=None)
def _pascal(n: int) -> NDArray[np.float64]:
    """Binomial coefficients ``P[i, j] = C(i, j)`` for ``0 <= i, j <= n`` (zero for ``j > i``)."""
    return _readonly(
        np.array([[math.comb(i, j) for j in range(n + 1)] for i in range(n + 1)], dtype=float)
    )


@lru_cache(maxsize=None)
def _derivative_matrix(n: int, k: int) -> NDArray[np.float64]:
    if k > n:
        return _readonly(np.zeros((1, n + 1)))
    D = np.eye(n + 1)
    for m in range(n, n - k, -1):
        # First derivative of a degree-m curve: c'_i = m (c_{i+1} - c_i), shape (m, m + 1).
        D1 = m * (np.eye(m, m + 1, 1) - np.eye(m, m + 1))
        D = D1 @ D
    return _readonly(D)


@lru_cache(maxsize=None)
def _unit_hessian(n: int, k: int) -> NDArray[np.float64]:
    if k > n:
        return _readonly(np.zeros((n + 1, n + 1)))
    m = n - k
    i = np.arange(m + 1)
    Cm = _pascal(2 * m)[m, : m + 1]
    # Gram matrix of the degree-m Bernstein basis on [0, 1].
    G = np.outer(Cm, Cm) / ((2 * m + 1) * _pascal(2 * m)[2 * m, i[:, None] + i[None, :]])
    D = _derivative_matrix(n, k)
    H = D.T @ G @ D
    return _readonly(0.5 * (H + H.T))


@lru_cache(maxsize=None)
def _elevate_matrix(n: int) -> NDArray[np.float64]:
    i = np.arange(1, n + 1) / (n + 1)
    E = np.zeros((n + 2, n + 1))
    E[0, 0] = E[n + 1, n] = 1.0
    # c'_i = (i / (n + 1)) c_{i-1} + (1 - i / (n + 1)) c_i for 1 <= i <= n.
    E[np.arange(1, n + 1), np.arange(0, n)] = i
    E[np.arange(1, n + 1), np.arange(1, n + 1)] = 1.0 - i
    return _readonly(E)


# --- public API --------------------------------------------------------------------------------


@lru_cache(maxsize=None)
def _hull_matrix(n: int, pieces: int) -> NDArray[np.float64]:
    rows = []
    rest = np.eye(n + 1)  # the curve still to cut, [j / pieces, 1], as a map of the original
    for j in range(pieces, 0, -1):
        L, R = split_matrices(n, 1.0 / j)
        piece = L @ rest
        rows.append(piece if j == 1 else piece[:-1])
        rest = R @ rest
    return _readonly(np.vstack(rows))


def bernstein(n: int, tau: ArrayLike) -> NDArray[np.float64]:
    """Bernstein basis of degree ``n`` at ``tau``.

    ``B[j, i] = b_{i,n}(tau_j) = C(n, i) tau_j^i (1 - tau_j)^(n - i)``, shape ``(m, n + 1)``
    for ``m`` values of ``tau`` [-]; a scalar ``tau`` gives shape ``(1, n + 1)``. Rows sum to 1
    and are non-negative. At ``tau = 0`` and ``tau = 1`` the rows are exactly ``e_0`` and ``e_n``.
    """
    n = _check_int(n, "n", 0)
    t = _check_tau(tau)[:, None]
    i = np.arange(n + 1)
    B: NDArray[np.float64] = _pascal(n)[n] * t**i * (1.0 - t) ** (n - i)
    return B


def bernstein_powers(top: int, tau: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(tau^i, (1 - tau)^i)`` for ``i = 0 .. top``, each ``(m, top + 1)``: the powers every
    Bernstein basis of degree at most ``top`` at ``tau`` is made of, computed once for all of them
    (``bernstein_of_powers``). ``tau`` as for ``bernstein``."""
    top = _check_int(top, "top", 0)
    t = _check_tau(tau)[:, None]
    i = np.arange(top + 1)
    return t**i, (1.0 - t) ** i


def bernstein_of_powers(
    n: int, powers: tuple[NDArray[np.float64], NDArray[np.float64]]
) -> NDArray[np.float64]:
    """``bernstein(n, tau)`` from ``bernstein_powers(top, tau)`` with ``top >= n``: the same
    products of the same powers, so the same bits, without computing the powers again."""
    n = _check_int(n, "n", 0)
    up, down = powers
    if n >= up.shape[1]:
        raise ValueError(f"n = {n} needs powers up to {n}, got up to {up.shape[1] - 1}")
    B: NDArray[np.float64] = _pascal(n)[n] * up[:, : n + 1] * down[:, n::-1]
    return B


def evaluate(ctrl: ArrayLike, tau: ArrayLike) -> NDArray[np.float64]:
    """Points ``p(tau_j) = sum_i c_i b_{i,n}(tau_j)``, shape ``(m, d)``; scalar ``tau`` gives
    ``(1, d)``.

    ``ctrl`` is ``(n + 1, d)`` in the curve's units; for the k-th time derivative of a segment of
    duration ``s`` [s] use ``evaluate(derivative(ctrl, k), t / s) / s**k``.
    """
    c = _check_ctrl(ctrl)
    return bernstein(c.shape[0] - 1, tau) @ c


def derivative_matrix(n: int, k: int = 1) -> NDArray[np.float64]:
    """Linear map from the control points of a degree-``n`` curve to those of its k-th
    tau-derivative.

    Lemma 1, applied ``k`` times: ``c_i^(j) = (n - j + 1) (c_{i+1}^(j-1) - c_i^(j-1))``, so the
    result ``D`` has shape ``(n - k + 1, n + 1)`` and ``derivative(ctrl, k) == D @ ctrl``.
    ``k = 0`` is the identity. For ``k > n`` the derivative is zero and ``D`` is ``(1, n + 1)``
    zeros (a degree-0 zero curve). Cached and read-only: copy before editing in place.
    """
    return _derivative_matrix(_check_int(n, "n", 0), _check_int(k, "k", 0))


def derivative(ctrl: ArrayLike, k: int = 1) -> NDArray[np.float64]:
    """Control points of ``d^k p / dtau^k``, shape ``(n - k + 1, d)``; ``(1, d)`` zeros if
    ``k > n``.

    Units are the curve's; divide by ``s^k`` for the time derivative of a segment of duration
    ``s`` [s].
    """
    c = _check_ctrl(ctrl)
    return derivative_matrix(c.shape[0] - 1, k) @ c


def split_matrices(n: int, tau_s: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """De Casteljau split at ``tau_s`` in [0, 1] as two ``(n + 1, n + 1)`` linear maps ``(L, R)``.

    ``L @ ctrl`` is the sub-curve on [0, tau_s] and ``R @ ctrl`` the one on [tau_s, 1], each
    reparametrised to [0, 1]:  ``p_L(u) = p(tau_s u)``, ``p_R(u) = p(tau_s + (1 - tau_s) u)``.
    In closed form ``L[i, j] = b_{j,i}(tau_s)`` for ``j <= i`` and
    ``R[i, j] = b_{j-i, n-i}(tau_s)`` for ``j >= i``, zero elsewhere.
    The returned arrays are new and writable.
    """
    n = _check_int(n, "n", 0)
    ts = np.asarray(tau_s, dtype=float)
    if ts.ndim != 0:
        raise ValueError(f"tau_s must be a scalar, got shape {ts.shape}")
    t = float(_check_tau(ts, "tau_s")[0])
    P = _pascal(n)
    i = np.arange(n + 1)[:, None]
    j = np.arange(n + 1)[None, :]
    # np.where evaluates both branches; clamping the exponents keeps the masked ones harmless.
    below, above = np.maximum(i - j, 0), np.maximum(j - i, 0)
    L = np.where(j <= i, P * t**j * (1.0 - t) ** below, 0.0)
    R = np.where(j >= i, P[n - i, above] * t**above * (1.0 - t) ** (n - j), 0.0)
    return L, R


def cost_hessian(n: int, k: int, s: float = 1.0) -> NDArray[np.float64]:
    """Hessian ``H`` (n + 1, n + 1), symmetric PSD, of the k-th derivative energy of a segment.

    For ``p(t) = sum_i c_i b_{i,n}(t / s)`` on ``t`` in [0, s] [s]:

        int_0^s ||d^k p / dt^k||^2 dt = sum over axes a of  c_a^T H c_a,

    ``H = s^(1 - 2k) D_k^T G_{n-k} D_k`` with ``D_k = derivative_matrix(n, k)`` and the Bernstein
    Gram matrix
    ``G_m[i, j] = int_0^1 b_{i,m} b_{j,m} dtau = C(m,i) C(m,j) / ((2m + 1) C(2m, i+j))``.
    Exact up to rounding. ``k = 3`` is jerk, ``k = 4`` snap; ``k > n`` gives zeros. Units: the
    curve's squared per [s^(2k-1)], e.g. [m^2 / s^5] for jerk of a position. Returns a new array.
    """
    n = _check_int(n, "n", 0)
    k = _check_int(k, "k", 0)
    s = float(s)
    if not (np.isfinite(s) and s > 0.0):
        raise ValueError(f"s must be a finite duration > 0 [s], got {s!r}")
    return s ** (1 - 2 * k) * _unit_hessian(n, k)


def elevate_matrix(n: int) -> NDArray[np.float64]:
    """Degree elevation ``n -> n + 1`` as a ``(n + 2, n + 1)`` map; the curve is unchanged.

    ``c'_i = (i / (n+1)) c_{i-1} + (1 - i / (n+1)) c_i``. Cached and read-only.
    """
    return _elevate_matrix(_check_int(n, "n", 0))


def hull_matrix(n: int, pieces: int) -> NDArray[np.float64]:
    """Rows mapping a degree-``n`` curve's control points to those of its ``pieces`` equal de
    Casteljau pieces, each joint once, as a ``(pieces * n + 1, n + 1)`` map.

    Every point of the curve lies in the convex hull of one piece's rows, so bounding the rows
    bounds the curve (a sufficient condition, like bounding the control points, which is
    ``pieces = 1``), and the rows converge to the curve as ``pieces`` grows: a limit imposed on
    them costs much less of the limit. Cached and read-only.
    """
    return _hull_matrix(_check_int(n, "n", 0), _check_int(pieces, "pieces", 1))


def fit_matrix(tau: ArrayLike, n: int) -> NDArray[np.float64]:
    """Least-squares map ``F`` (n + 1, m) from samples at ``tau`` to degree-``n`` control points.

    ``F = B^+`` with ``B = bernstein(n, tau)``: ``F @ values`` minimises
    ``||B ctrl - values||_F``. Needs ``m >= n + 1`` distinct ``tau`` (else ``ValueError``).
    Reuse ``F`` when fitting many sample sets taken at the same ``tau``.
    """
    n = _check_int(n, "n", 0)
    B = bernstein(n, tau)
    if B.shape[0] < n + 1:
        raise ValueError(f"fitting degree {n} needs at least {n + 1} samples, got {B.shape[0]}")
    U, sv, Vt = np.linalg.svd(B, full_matrices=False)
    if sv[-1] <= _FIT_RCOND * sv[0]:
        raise ValueError(
            f"fitting degree {n} needs at least {n + 1} distinct tau; "
            f"the samples are (nearly) degenerate"
        )
    F: NDArray[np.float64] = (Vt.T / sv) @ U.T
    return F


def fit(tau: ArrayLike, values: ArrayLike, n: int) -> NDArray[np.float64]:
    """Control points (n + 1, d) of the degree-``n`` Bezier closest to ``values`` (m, d) at
    ``tau`` (m,).

    Least squares in the sample values' units; exact when the samples lie on such a curve.
    """
    v = np.asarray(values, dtype=float)
    if v.ndim != 2:
        raise ValueError(f"values must have shape (m, d), got shape {v.shape}")
    t = np.atleast_1d(np.asarray(tau, dtype=float))
    if t.shape[0] != v.shape[0]:
        raise ValueError(
            f"tau and values need the same number of samples, got {t.shape[0]} and {v.shape[0]}"
        )
    ctrl: NDArray[np.float64] = fit_matrix(t, n) @ v
    return ctrl
