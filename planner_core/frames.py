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
    r1_r2)."""
    acc = np.atleast_2d(acc)
    yaw = np.atleast_1d(yaw)
    f = acc + np.array([0.0, 0.0, g])
    r3 = f / np.linalg.norm(f, axis=1, keepdims=True)
    rg = np.stack([np.cos(yaw), np.sin(yaw), np.zeros_like(yaw)], axis=1)
    r2 = np.cross(r3, rg)
    r2 /= np.linalg.norm(r2, axis=1, keepdims=True)
    r1 = np.cross(r2, r3)
    return np.stack([r1, r2, r3], axis=2)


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
