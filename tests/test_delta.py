"""Delta arm kinematics (planner_core.delta): IK o FK = identity, FK o IK = identity, the
working mode, joint limits, unreachable points, frames, and the arm file."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner_core.delta import CHAIN_DIRS, DEFAULT_ARM, R_D_B, DeltaArm, load_arm
from planner_core.errors import PlanningError, SceneError

ARM = DEFAULT_ARM
PROPERTY = settings(max_examples=100, deadline=None)

joint = st.floats(ARM.q_min, ARM.q_max, allow_nan=False)
joints = st.tuples(joint, joint, joint).map(np.array)


def residuals(arm: DeltaArm, q: np.ndarray, p: np.ndarray) -> np.ndarray:
    """The three constraints ||p - l_G - h_i||^2 - l_L^2 of eq. forward_kine, written out again."""
    out = []
    for i in range(3):
        u = CHAIN_DIRS[i]
        h = (arm.r_F - arm.r_M + arm.l_U * math.cos(q[i])) * u + np.array(
            [0.0, 0.0, arm.l_U * math.sin(q[i])]
        )
        out.append(np.sum((p - np.array([0.0, 0.0, arm.l_g]) - h) ** 2) - arm.l_L**2)
    return np.array(out)


# ----------------------------------------------------------------- round trips
@PROPERTY
@given(joints)
def test_ik_of_fk_is_identity(q):
    p = ARM.fk(q)
    assert np.max(np.abs(residuals(ARM, q, p))) < 1e-12
    assert p[2] > 0.0  # below the base: z of the arm frame points down
    np.testing.assert_allclose(ARM.ik(p), q, atol=1e-9, rtol=0)


@PROPERTY
@given(
    st.tuples(st.floats(-0.15, 0.15), st.floats(-0.15, 0.15), st.floats(0.15, 0.70)).map(np.array)
)
def test_fk_of_ik_is_identity_where_reachable(p):
    Q, ok = ARM.ik_many(p[None])
    if ok[0]:
        np.testing.assert_allclose(ARM.fk(Q[0]), p, atol=1e-9, rtol=0)
        assert np.all((Q[0] >= ARM.q_min - 1e-9) & (Q[0] <= ARM.q_max + 1e-9))
    else:
        assert np.all(np.isnan(Q[0]))
        with pytest.raises(PlanningError) as e:
            ARM.ik(p)
        assert e.value.failure.stage == "workspace"


@PROPERTY
@given(joints)
def test_body_frame_wrappers(q):
    p_D = ARM.fk(q)
    p_B = ARM.fk_body(q)
    np.testing.assert_allclose(p_B, R_D_B @ p_D + np.array(ARM.p_C_B), atol=1e-15)
    assert (
        p_B[2] < ARM.p_C_B[2] < 0.0
    )  # z-up body frame: the tip hangs below the base, below the CoG
    np.testing.assert_allclose(ARM.ik_body(p_B), q, atol=1e-9, rtol=0)
    np.testing.assert_allclose(ARM.to_arm(p_B), p_D, atol=1e-15)


def test_vectorised_matches_single():
    rng = np.random.default_rng(3)
    Q = rng.uniform(ARM.q_min, ARM.q_max, (500, 3))
    P, ok = ARM.fk_many(Q)
    assert P.shape == (500, 3) and ok.shape == (500,) and ok.all()
    Q2, ok2 = ARM.ik_many(P)
    assert ok2.all()
    assert np.max(np.abs(Q2 - Q)) < 1e-9
    for i in range(0, 500, 97):
        np.testing.assert_allclose(ARM.fk(Q[i]), P[i], atol=1e-15)
    PB, okB = ARM.fk_body_many(Q)
    QB, okB2 = ARM.ik_body_many(PB)
    assert okB.all() and okB2.all() and np.max(np.abs(QB - Q)) < 1e-9


def test_whole_joint_box_is_in_the_working_mode():
    """The default limits keep every configuration assembled, elbow-out, platform below."""
    g = np.linspace(ARM.q_min, ARM.q_max, 15)
    Q = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    _, ok = ARM.fk_many(Q)
    assert ok.all()


def test_default_limits_stay_clear_of_singularities():
    """Lower arms at least 40 deg below the elbow plane, elbows at least 20 deg from straight."""
    g = np.linspace(ARM.q_min, ARM.q_max, 11)
    Q = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    P, ok = ARM.fk_many(Q)
    assert ok.all()
    for q, p in zip(Q, P):
        platform = p - np.array([0.0, 0.0, ARM.l_g])
        elbows = [
            (ARM.r_F - ARM.r_M + ARM.l_U * math.cos(q[i])) * CHAIN_DIRS[i]
            + np.array([0.0, 0.0, ARM.l_U * math.sin(q[i])])
            for i in range(3)
        ]
        normal = np.cross(elbows[1] - elbows[0], elbows[2] - elbows[0])
        normal *= np.sign(normal[2]) / np.linalg.norm(normal)
        assert (platform - elbows[0]) @ normal > ARM.l_L * math.sin(math.radians(40.0))
        for i in range(3):
            s = platform @ CHAIN_DIRS[i] - (ARM.r_F - ARM.r_M)
            t = platform[2]
            sin_gamma = (math.cos(q[i]) * t - math.sin(q[i]) * s) / math.hypot(s, t)
            assert sin_gamma > math.sin(math.radians(20.0))


def test_three_chains_are_120_degrees_apart():
    angles = np.degrees(np.arctan2(CHAIN_DIRS[:, 1], CHAIN_DIRS[:, 0])) % 360.0
    gaps = np.sort(np.diff(np.sort(angles)).tolist() + [360.0 - np.ptp(angles)])
    np.testing.assert_allclose(gaps, [120.0, 120.0, 120.0], atol=1e-12)


def test_symmetric_pose_is_on_the_axis():
    q = np.full(3, 0.5 * (ARM.q_min + ARM.q_max))
    p = ARM.fk(q)
    assert abs(p[0]) < 1e-12 and abs(p[1]) < 1e-12
    radial = ARM.r_F - ARM.r_M + ARM.l_U * math.cos(q[0])
    expected_z = ARM.l_U * math.sin(q[0]) + math.sqrt(ARM.l_L**2 - radial**2) + ARM.l_g
    assert p[2] == pytest.approx(expected_z, abs=1e-12)


# --------------------------------------------------------- unreachable and limits
def test_unreachable_points_are_flagged_not_nan_silently():
    P = np.array(
        [
            [0.0, 0.0, 2.0],  # far below: longer than both arms
            [0.0, 0.0, -0.3],  # above the base
            [0.0, 0.0, 0.0],  # the base centre
            [0.8, 0.0, 0.3],  # far to the side
            [np.nan, 0.0, 0.4],  # not a number
            [0.0, 0.0, np.inf],
        ]
    )
    Q, ok = ARM.ik_many(P)
    assert not ok.any()
    assert np.isnan(Q).all()
    for p in P[:4]:
        with pytest.raises(PlanningError) as e:
            ARM.ik(p)
        assert e.value.failure.stage == "workspace"
        assert e.value.failure.point is not None


def test_mixed_batch_keeps_good_rows():
    good = ARM.fk(np.array([0.3, 0.5, 0.7]))
    Q, ok = ARM.ik_many(np.array([good, [0.0, 0.0, 2.0], good]))
    assert ok.tolist() == [True, False, True]
    assert np.isfinite(Q[[0, 2]]).all() and np.isnan(Q[1]).all()


def test_joint_limits_are_enforced():
    wide = dataclasses.replace(ARM, q_min=math.radians(-60.0), q_max=math.radians(89.0))
    q_above = np.array([ARM.q_max + 0.05, 0.5, 0.5])
    q_below = np.array([0.5, ARM.q_min - 0.05, 0.5])
    for q in (q_above, q_below):
        p = wide.fk(q)  # geometrically fine with wider limits...
        np.testing.assert_allclose(wide.ik(p), q, atol=1e-9)
        _, ok = ARM.ik_many(p[None])  # ...but outside the default limits
        assert not ok[0]
        with pytest.raises(PlanningError, match="joint limits"):
            ARM.ik(p)
        _, ok = ARM.fk_many(q[None])
        assert not ok[0]
        with pytest.raises(PlanningError):
            ARM.fk(q)


def test_limits_are_inclusive():
    for q in ([ARM.q_min] * 3, [ARM.q_max] * 3, [ARM.q_min, ARM.q_max, ARM.q_min]):
        q = np.array(q)
        np.testing.assert_allclose(ARM.ik(ARM.fk(q)), q, atol=1e-9)


def test_fk_rejects_unassembled_configuration():
    short = dataclasses.replace(ARM, l_L=0.6 * (ARM.r_F - ARM.r_M + ARM.l_U))
    P, ok = short.fk_many(np.zeros((1, 3)))  # upper arms horizontal: the elbows are too far apart
    assert not ok[0] and np.isnan(P).all()


def test_bad_shapes_raise():
    with pytest.raises(ValueError):
        ARM.fk(np.zeros(2))
    with pytest.raises(ValueError):
        ARM.ik(np.zeros((1, 3)))


# ------------------------------------------------------------------- the dataclass
def test_arm_is_frozen_and_hashable():
    assert hash(ARM) == hash(dataclasses.replace(ARM))
    assert {ARM: 1}[dataclasses.replace(ARM)] == 1
    with pytest.raises(dataclasses.FrozenInstanceError):
        ARM.l_U = 1.0  # type: ignore[misc]
    assert isinstance(ARM.p_C_B, tuple)


def test_invalid_geometry_raises():
    with pytest.raises(ValueError, match="l_U"):
        dataclasses.replace(ARM, l_U=-0.1)
    with pytest.raises(ValueError, match="q_min"):
        dataclasses.replace(ARM, q_min=ARM.q_max)
    with pytest.raises(ValueError, match="r_M"):
        dataclasses.replace(ARM, r_M=ARM.r_F)


# ------------------------------------------------------------------- the arm file
def write(tmp_path, data, name="arm.json"):
    path = tmp_path / name
    path.write_text(data if isinstance(data, str) else json.dumps(data))
    return path


def test_load_arm_round_trip(tmp_path):
    arm = load_arm(write(tmp_path, ARM.to_dict()))
    assert arm == ARM and hash(arm) == hash(ARM)
    assert ARM.to_dict()["q_max_deg"] == 66.0 and ARM.to_dict()["q_min_deg"] == -40.0


@pytest.mark.parametrize(
    "change, location, problem",
    [
        ({"l_U": -0.1}, "l_U", "positive"),
        ({"l_L": "long"}, "l_L", "finite number"),
        ({"l_g": True}, "l_g", "finite number"),
        ({"p_C_B": [0.0, -0.1]}, "p_C_B", "three numbers"),
        ({"p_C_B": [0.0, 0.0, "x"]}, "p_C_B[2]", "finite number"),
        ({"q_min_deg": 100.0}, "q_min_deg", "below q_max"),
        ({"q_max_deg": 200.0}, "q_max_deg", "within (-180, 180)"),
        ({"r_M": 0.5}, "r_M", "smaller than the base"),
        ({"elbow": 1}, "elbow", "unknown field"),
    ],
)
def test_load_arm_rejects_bad_fields(tmp_path, change, location, problem):
    data = ARM.to_dict() | change
    with pytest.raises(SceneError) as e:
        load_arm(write(tmp_path, data))
    assert e.value.location == location
    assert problem in e.value.problem
    assert str(tmp_path / "arm.json") in str(e.value)


def test_load_arm_rejects_missing_field(tmp_path):
    data = ARM.to_dict()
    del data["q_min_deg"]
    with pytest.raises(SceneError) as e:
        load_arm(write(tmp_path, data))
    assert e.value.location == "q_min_deg" and "missing" in e.value.problem


def test_load_arm_rejects_bad_files(tmp_path):
    with pytest.raises(SceneError, match="cannot read"):
        load_arm(tmp_path / "nope.json")
    with pytest.raises(SceneError) as e:
        load_arm(write(tmp_path, '{"l_U": 0.1,'))
    assert "invalid JSON" in e.value.problem and e.value.location.startswith("line 1")
    with pytest.raises(SceneError, match="JSON object"):
        load_arm(write(tmp_path, "[1, 2, 3]"))


def _ik_reference(arm: DeltaArm, P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``ik_many`` as first written, on (N, 3, 3) stacks with np.cross and einsum: the chain-column
    version must give the same bits."""
    finite = np.isfinite(P).all(axis=1)
    M = np.where(finite[:, None], P, 0.0) - arm.l_g * np.array([0.0, 0.0, 1.0])
    perp = np.cross(np.array([0.0, 0.0, 1.0]), CHAIN_DIRS)
    s = M @ CHAIN_DIRS.T - (arm.r_F - arm.r_M)
    w = M @ perp.T
    t = np.repeat(M[:, 2:3], 3, axis=1)
    rho2 = s * s + t * t
    C = (rho2 + w * w + arm.l_U**2 - arm.l_L**2) / (2.0 * arm.l_U)
    disc = rho2 - C * C
    reach = (disc >= 0.0) & (rho2 > 0.0)
    S = np.sqrt(np.where(reach, disc, 0.0))
    rho2 = np.where(reach, rho2, 1.0)
    cos_q, sin_q = (s * C + t * S) / rho2, (t * C - s * S) / rho2
    Q = np.arctan2(sin_q, cos_q)
    inside = np.all((Q >= arm.q_min - 1e-9) & (Q <= arm.q_max + 1e-9), axis=-1)
    ok = np.all(reach, axis=1) & finite & inside
    H = (arm.r_F - arm.r_M + arm.l_U * cos_q)[..., None] * CHAIN_DIRS + (arm.l_U * sin_q)[
        ..., None
    ] * np.array([0.0, 0.0, 1.0])
    n = np.cross(H[:, 1] - H[:, 0], H[:, 2] - H[:, 0])
    n *= np.where(n[:, 2] < 0.0, -1.0, 1.0)[:, None]
    ok &= np.einsum("ij,ij->i", M - H[:, 0], n) > 1e-12
    Q[~ok] = np.nan
    return Q, ok


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(1, 3000), spread=st.floats(0.01, 0.6))
def test_ik_many_on_chain_columns_is_the_stacked_formula_bit_for_bit(seed, n, spread):
    rng = np.random.default_rng(seed)
    P = ARM.fk_many(rng.uniform(ARM.q_min, ARM.q_max, (n, 3)))[0]  # reachable, mostly
    P = np.where(np.isnan(P), 0.0, P) + rng.normal(0.0, spread, (n, 3)) * (rng.random((n, 1)) < 0.3)
    P[rng.random(n) < 0.02] = np.nan
    Q, ok = ARM.ik_many(P)
    Q_ref, ok_ref = _ik_reference(ARM, P)
    np.testing.assert_array_equal(ok, ok_ref)
    np.testing.assert_array_equal(Q, Q_ref)
    assert n < 50 or ok.mean() > 0.5  # most points are reached: the roots are compared too


def _fk_reference(arm: DeltaArm, Q_in: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``fk_many`` as first written, on (N, 3, 3) elbow stacks with np.cross and einsum."""
    finite = np.isfinite(Q_in).all(axis=1)
    Q = np.where(finite[:, None], Q_in, 0.0)
    H = arm.elbows(Q)
    a, b = H[:, 1] - H[:, 0], H[:, 2] - H[:, 0]
    n = np.cross(a, b)
    nn, aa, bb = (np.einsum("ij,ij->i", x, x) for x in (n, a, b))
    with np.errstate(invalid="ignore", divide="ignore"):
        centre = H[:, 0] + (np.cross(n, a) * bb[:, None] + np.cross(b, n) * aa[:, None]) / (
            2.0 * nn[:, None]
        )
        depth2 = arm.l_L**2 - np.einsum("ij,ij->i", centre - H[:, 0], centre - H[:, 0])
        normal = n / np.sqrt(nn)[:, None]
        normal *= np.where(normal[:, 2] < 0.0, -1.0, 1.0)[:, None]
        platform = centre + np.sqrt(np.where(depth2 >= 0.0, depth2, np.nan))[:, None] * normal
    P = platform + arm.l_g * np.array([0.0, 0.0, 1.0])
    ok = finite & np.isfinite(P).all(axis=1) & (depth2 > 1e-12) & arm.within_limits(Q)
    ok &= arm._elbow_out(Q, platform)
    P[~ok] = np.nan
    return P, ok


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(1, 3000))
def test_fk_many_on_chain_columns_is_the_stacked_formula_bit_for_bit(seed, n):
    rng = np.random.default_rng(seed)
    Q = rng.uniform(ARM.q_min - 0.3, ARM.q_max + 0.3, (n, 3))
    Q[rng.random(n) < 0.02] = np.inf
    P, ok = ARM.fk_many(Q)
    P_ref, ok_ref = _fk_reference(ARM, Q)
    np.testing.assert_array_equal(ok, ok_ref)
    np.testing.assert_array_equal(P, P_ref)
    np.testing.assert_array_equal(np.signbit(P), np.signbit(P_ref))
