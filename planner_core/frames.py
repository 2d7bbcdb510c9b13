"""Frames and attitude, written once: yaw rotations and the differential-flatness attitude
(z-up).

``R_B = R_psi R_{theta,phi}`` maps body to world; ``R_psi`` is the rotation about z by yaw psi
[rad].
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray


def wrap_angle(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def flatness_attitude(acc: ArrayLike, yaw: ArrayLike, g: float) -> NDArray[np.float64]:
    """Rotation matrices ``R_B = [r1 r2 r3]`` (m, 3, 3) by differential flatness (z-up):

    ``r3 = (a + g e3)/||a + g e3||``, ``r2 = r3 x r_g / ||r3 x r_g||`` with
    ``r_g = [cos psi, sin psi, 0]``, ``r1 = r2 x r3`` (Mellinger and Kumar 2011; paper eq. r3,
    r1_r2).

    Computed a component at a time on (m,) columns (numpy loops per row over short (m, 3) axes),
    with the operations of ``np.linalg.norm`` and ``np.cross`` in their order: the same bits."""
    acc = np.atleast_2d(np.asarray(acc, float))
    yaw = np.atleast_1d(np.asarray(yaw, float))
    f = (acc[:, 0] + 0.0, acc[:, 1] + 0.0, acc[:, 2] + g)
    r3 = _unit(f)
    zero = np.zeros_like(yaw)
    r2 = _unit(_cross(r3, (np.cos(yaw), np.sin(yaw), zero)))
    r1 = _cross(r2, r3)
    R = np.empty((len(yaw), 3, 3))
    for col, r in enumerate((r1, r2, r3)):
        for row in range(3):
            R[:, row, col] = r[row]
    return R


_Vec = tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]


def _unit(v: _Vec) -> _Vec:
    """``v / ||v||`` of the rows of the columns ``v`` (as ``np.linalg.norm`` sums: in order)."""
    n = np.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    return v[0] / n, v[1] / n, v[2] / n


def _cross(a: _Vec, b: _Vec) -> _Vec:
    """``np.cross`` of the rows of the columns ``a`` and ``b``, in its order of operations."""
    return (
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    )


def yaw_matrix(psi: float) -> NDArray[np.float64]:
    """``R_psi``, rotation about z by ``psi`` [rad]."""
    c, s = math.cos(psi), math.sin(psi)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def yaw_matrices(psi: ArrayLike) -> NDArray[np.float64]:
    """``R_psi`` for each yaw of ``psi`` (N,) [rad]: (N, 3, 3)."""
    psi = np.asarray(psi, float)
    c, s = np.cos(psi), np.sin(psi)
    R = np.zeros((len(psi), 3, 3))
    R[:, 0, 0], R[:, 0, 1], R[:, 1, 0], R[:, 1, 1], R[:, 2, 2] = c, -s, s, c, 1.0
    return R
