"""The verifier's rotor disk against boxes (planner_core.verify_disk): fcl's cylinder posed by
``disk_rotation``, and the disk's signed distance (stages D1 to D3) against an independent
optimisation and the penetration depth by support functions."""

from __future__ import annotations

import math
from types import SimpleNamespace as NS

import numpy as np
import pytest
from scipy.optimize import minimize

from planner_core.params import Params
from planner_core.verify_disk import disk_distances, disk_rotation
from planner_core.verify_distance import Boxes, point_box_signed_distance

PARAMS = Params()


def rot_z(psi: float) -> np.ndarray:
    c, s = math.cos(psi), math.sin(psi)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def test_fcl_cylinder_lies_along_its_local_z():
    """``disk_rotation`` turns e_z onto the axis; so posed, fcl's ``Cylinder(radius, length)`` is a
    disk normal to the axis: boxes 1 cm off its face (along the axis) and 1 cm off its rim (across)
    are 1 cm away in fcl and in the verifier. Were the cylinder along its local x or y, the first
    box would be deep inside."""
    import fcl

    r, th = PARAMS.r_S, PARAMS.rotor_thickness
    p = np.array([1.0, 2.0, 3.0])
    for axis in (
        [0.0, 0.0, 1.0],
        [1.0, 0.0, 0.0],
        [0.3, -0.2, 0.9],
        [0.0, 0.0, -1.0],
        [0.0, 1e-9, -1.0],
    ):
        n = np.array(axis) / np.linalg.norm(axis)
        R = disk_rotation(n)
        assert np.allclose(R.T @ R, np.eye(3), atol=1e-9) and np.linalg.det(R) == pytest.approx(1.0)
        assert np.allclose(R[:, 2], n, atol=1e-9)
        disk = fcl.CollisionObject(fcl.Cylinder(r, th), fcl.Transform(R, p))
        for offset, direction in ((th / 2 + 0.01 + 0.05, R[:, 2]), (r + 0.01 + 0.05, R[:, 0])):
            centre = p + offset * direction
            box = fcl.CollisionObject(fcl.Box(0.1, 0.1, 0.1), fcl.Transform(R, centre))
            assert fcl.distance(
                disk, box, fcl.DistanceRequest(), fcl.DistanceResult()
            ) == pytest.approx(0.01, abs=1e-6)
    # the verifier, against a box yawed in the world (its boxes turn about z only)
    n = np.array([0.1, 0.05, 1.0]) / np.linalg.norm([0.1, 0.05, 1.0])
    R = disk_rotation(n)
    yaw = math.atan2(R[1, 0], R[0, 0])
    level = disk_rotation([0.0, 0.0, 1.0])
    assert np.allclose(level, np.eye(3))
    d, _ = disk_distance(p, [0.0, 0.0, 1.0], p + [0.0, 0.0, th / 2 + 0.01 + 0.05], [0.05] * 3, yaw)
    assert d == pytest.approx(0.01, abs=1e-9)
    d, _ = disk_distance(
        p,
        [0.0, 0.0, 1.0],
        p + (r + 0.01 + 0.05) * np.array([math.cos(yaw), math.sin(yaw), 0.0]),
        [0.05] * 3,
        yaw,
    )
    assert d == pytest.approx(0.01, abs=1e-9)


def disk_distance(p, axis, centre, half, yaw) -> tuple[float, dict]:
    """The verifier's signed distance [m] of one rotor disk (centre ``p``, axis ``axis``) to one
    box."""
    from collections import defaultdict

    stats = defaultdict(int)
    boxes = Boxes(
        [
            NS(
                name="box",
                center=np.asarray(centre, float),
                size=2.0 * np.asarray(half, float),
                yaw=yaw,
            )
        ]
    )
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    one = np.zeros(1, dtype=np.int64)
    d, _ = disk_distances(
        np.atleast_2d(np.asarray(p, float)),
        axis[None],
        boxes,
        one,
        one,
        PARAMS.r_S,
        PARAMS.rotor_thickness / 2,
        math.inf,
        1e-6,
        stats,
    )
    return float(d[0]), stats


def reference_distance(p, n, centre, half, yaw) -> float:
    """Smallest box distance over the disk's points: a grid in (radius, angle, height), then a local
    optimisation from its best point."""
    r, ht = PARAMS.r_S, PARAMS.rotor_thickness / 2
    R = disk_rotation(n)

    def points(q):
        return (
            p
            + np.stack(
                [q[..., 0] * np.cos(q[..., 1]), q[..., 0] * np.sin(q[..., 1]), q[..., 2]], -1
            )
            @ R.T
        )

    grid = np.stack(
        np.meshgrid(
            np.linspace(0, r, 11),
            np.linspace(0, 2 * np.pi, 360, endpoint=False),
            np.linspace(-ht, ht, 5),
            indexing="ij",
        ),
        -1,
    ).reshape(-1, 3)
    d = point_box_signed_distance(points(grid), centre, half, yaw)
    res = minimize(
        lambda q: float(point_box_signed_distance(points(q), centre, half, yaw)),
        grid[np.argmin(d)],
        method="L-BFGS-B",
        bounds=[(0, r), (None, None), (-ht, ht)],
        options={"ftol": 1e-15, "gtol": 1e-13},
    )
    return min(float(res.fun), float(d.min()))


def reference_depth(p, n, centre, half, yaw) -> float:
    """Minus the penetration depth: the smallest overlap of the projections of disk and box over
    all directions (their support functions), by Nelder-Mead from the box's axes and the disk's."""
    r, ht = PARAMS.r_S, PARAMS.rotor_thickness / 2
    Rb = rot_z(yaw)

    def overlap(u):
        u = u / np.linalg.norm(u)
        cn = n @ u
        return (
            r * math.sqrt(max(0.0, 1.0 - cn * cn))
            + ht * abs(cn)
            + np.abs(Rb.T @ u) @ half
            - abs((centre - p) @ u)
        )

    starts = [*Rb.T, n, Rb.T[0] + Rb.T[2], Rb.T[1] + Rb.T[2], Rb.T[0] + Rb.T[1]]
    return -min(
        minimize(overlap, u0, method="Nelder-Mead", options={"xatol": 1e-11, "fatol": 1e-13}).fun
        for u0 in starts
    )


def test_rotor_disk_distance_matches_an_independent_computation():
    """Disks tilted up to 17 deg against yawed boxes: separated, the verifier's distance is the
    smallest box distance over the disk's points; overlapping, minus the penetration depth (which
    fcl's EPA gives). Some of these need fcl, clamped and refined (its GJK alone is up to 1e-4 m
    off)."""
    rng = np.random.default_rng(7)
    separated = overlapping = queries = 0
    while separated < 12 or overlapping < 4:
        tilt, azimuth = rng.uniform(0.0, 0.3), rng.uniform(0.0, 2 * np.pi)
        n = np.array(
            [math.sin(tilt) * math.cos(azimuth), math.sin(tilt) * math.sin(azimuth), math.cos(tilt)]
        )
        half, yaw, centre = (
            rng.uniform(0.02, 0.4, 3),
            rng.uniform(-3.0, 3.0),
            rng.normal(size=3) * 0.5,
        )
        d, stats = disk_distance(np.zeros(3), n, centre, half, yaw)
        if d > 1e-4 and separated < 12:
            separated += 1
            queries += stats["fcl_queries"]
            assert d == pytest.approx(
                reference_distance(np.zeros(3), n, centre, half, yaw), abs=1e-7
            )
        elif d < -1e-4 and overlapping < 4:
            overlapping += 1
            assert d == pytest.approx(reference_depth(np.zeros(3), n, centre, half, yaw), abs=2e-6)
    assert queries > 0  # fcl settled some
