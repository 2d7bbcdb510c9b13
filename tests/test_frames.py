"""The flatness attitude: a rotation whose third column is the thrust's direction and whose
second is level-perpendicular to the yaw's heading; computed a component at a time, bit for bit
what the row form (``np.cross`` and ``np.linalg.norm`` on (m, 3) rows) gives."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from planner_core.frames import flatness_attitude


def _row_form(acc: np.ndarray, yaw: np.ndarray, g: float) -> np.ndarray:
    """The attitude as rows of (m, 3) (the form before the columns)."""
    f = acc + np.array([0.0, 0.0, g])
    r3 = f / np.linalg.norm(f, axis=1, keepdims=True)
    rg = np.stack([np.cos(yaw), np.sin(yaw), np.zeros_like(yaw)], axis=1)
    r2 = np.cross(r3, rg)
    r2 /= np.linalg.norm(r2, axis=1, keepdims=True)
    return np.stack([np.cross(r2, r3), r2, r3], axis=2)


def _bits(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a).view(np.int64)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 10_000), m=st.integers(1, 300), scale=st.sampled_from([0.01, 1, 6]))
def test_the_attitude_is_the_row_form_bit_for_bit(seed, m, scale):
    rng = np.random.default_rng(seed)
    acc = rng.normal(size=(m, 3)) * scale
    acc[rng.random(m) < 0.2] = 0.0
    acc[rng.random(m) < 0.1, :2] = -0.0  # signed zeros keep their sign through the sums
    yaw = rng.uniform(-7.0, 7.0, m)
    yaw[rng.random(m) < 0.2] = 0.0
    got = flatness_attitude(acc, yaw, 9.81)
    assert got.shape == (m, 3, 3)
    np.testing.assert_array_equal(_bits(got), _bits(_row_form(acc, yaw, 9.81)))


@settings(max_examples=40, deadline=None)
@given(
    a=st.tuples(*[st.floats(-8.0, 8.0)] * 2, st.floats(-5.0, 8.0)),
    yaw=st.floats(-np.pi, np.pi),
)
def test_the_attitude_is_a_rotation_along_the_thrust(a, yaw):
    R = flatness_attitude(np.array(a), yaw, 9.81)[0]
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) > 0.0
    f = np.array(a) + [0.0, 0.0, 9.81]
    np.testing.assert_allclose(R[:, 2], f / np.linalg.norm(f), atol=1e-12)
    assert abs(R[:, 1] @ [np.cos(yaw), np.sin(yaw), 0.0]) < 1e-12


def test_one_sample_gives_one_matrix():
    assert flatness_attitude(np.zeros(3), 0.3, 9.81).shape == (1, 3, 3)
