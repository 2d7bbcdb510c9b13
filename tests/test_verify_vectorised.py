"""The verifier's vectorised arithmetic (planner_core.verify, verify_distance): axis-major
Horner steps and differences, row reductions a column at a time, the phase labels' masks, the
first listings of repeated boxes, the polyhedron's box-frame bounds. Each gives the same bits as
the plain pair-major formula it replaced (written out again here), so the reports do not move."""

from __future__ import annotations

import math
from types import SimpleNamespace as NS

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

import planner_core.verify as V
import planner_core.verify_distance as VD

PROPERTY = settings(max_examples=40, deadline=None)


def _bezier_pair_major(knots, ctrl, t, orders):
    """``bezier_evaluate`` as first written: (m, 3) rows, tau as (m, 1), the segments gathered."""
    n = ctrl.shape[1] - 1
    s = np.diff(knots)
    M = np.array(
        [
            [
                math.comb(n, j) * math.comb(j, i) * (-1) ** (j - i) if i <= j else 0
                for i in range(n + 1)
            ]
            for j in range(n + 1)
        ],
        float,
    )
    power = np.einsum("ji,kic->kjc", M, ctrl)
    seg = np.clip(np.searchsorted(knots, t, side="right") - 1, 0, len(s) - 1)
    tau = np.clip((t - knots[seg]) / s[seg], 0.0, 1.0)[:, None]
    outs = []
    for r in orders:
        if r > n:
            outs.append(np.zeros((len(t), 3)))
            continue
        falling = np.array([math.perm(j, r) for j in range(r, n + 1)], float)
        per_sample = (power[:, r:] * falling[None, :, None] / (s**r)[:, None, None])[seg]
        acc = per_sample[:, -1].copy()
        for j in range(n - r - 1, -1, -1):
            acc *= tau
            acc += per_sample[:, j]
        outs.append(acc)
    return outs


@PROPERTY
@given(
    seed=st.integers(0, 10_000),
    k=st.integers(1, 9),
    n=st.integers(0, 10),
    m=st.integers(1, 500),
    ordered=st.booleans(),
)
def test_the_base_curve_axis_major_is_the_pair_major_formula_bit_for_bit(seed, k, n, m, ordered):
    rng = np.random.default_rng(seed)
    knots = np.cumsum(np.r_[rng.uniform(-3, 3), rng.uniform(0.05, 2.0, k)])
    ctrl = rng.normal(size=(k, n + 1, 3)) * 10 ** rng.uniform(-2, 2)
    t = rng.uniform(knots[0] - 0.1, knots[-1] + 0.1, m)
    t = np.sort(t) if ordered else t  # in order: segments repeated; otherwise gathered
    got = V.bezier_evaluate(knots, ctrl, t, (0, 1, 2, n + 1))
    for g, want in zip(got, _bezier_pair_major(knots, ctrl, t, (0, 1, 2, n + 1))):
        assert g.flags.c_contiguous and g.shape == (m, 3)
        np.testing.assert_array_equal(g, want)


def _differences_pair_major(t, p, k, L, R):
    h1, h2 = (t[k] - t[L])[:, None], (t[R] - t[k])[:, None]
    left, right = (p[k] - p[L]) / h1, (p[R] - p[k]) / h2
    return (
        (h2 * left + h1 * right) / (h1 + h2),
        (p[R] - p[L]) / (h1 + h2),
        2.0 * (right - left) / (h1 + h2),
    )


@PROPERTY
@given(seed=st.integers(0, 10_000), m=st.integers(3, 400), fine=st.booleans(), short=st.booleans())
def test_the_differences_axis_major_are_the_pair_major_formulas_bit_for_bit(seed, m, fine, short):
    """Both stencil paths: neighbours (every step at least 5 ms) and farther ones (finer steps or
    a short last step)."""
    rng = np.random.default_rng(seed)
    dt = 0.002 if fine else 0.01
    t = np.arange(m) * dt
    if short:
        t[-1] = t[-2] + 0.001
    p = rng.normal(size=(m, 3)).cumsum(axis=0)
    k, L, R = V._stencils(t)
    got = V._differences(t, p, k, L, R)
    for g, want in zip(got, _differences_pair_major(t, p, k, L, R)):
        assert g.flags.c_contiguous
        np.testing.assert_array_equal(g, want)


values = st.floats(allow_nan=False, allow_infinity=False, width=64) | st.sampled_from([0.0, -0.0])
rows = st.lists(st.tuples(values, values, values), min_size=1, max_size=40).map(np.array)


@settings(max_examples=100, deadline=None)
@given(x=rows)
def test_row_reductions_a_column_at_a_time_are_numpys_bit_for_bit(x):
    with np.errstate(over="ignore", invalid="ignore"):
        np.testing.assert_array_equal(V._sum3(x), x.sum(axis=1))
        np.testing.assert_array_equal(V._norm3(x), np.linalg.norm(x, axis=1))
    np.testing.assert_array_equal(V._max3(x), x.max(axis=1))
    np.testing.assert_array_equal(V._any3(x > 0.0), (x > 0.0).any(axis=1))
    np.testing.assert_array_equal(np.signbit(V._max3(x)), np.signbit(x.max(axis=1)))


@settings(max_examples=60, deadline=None)
@given(
    phase=st.lists(
        st.sampled_from(
            ["flying", "reaching", "gripping", "retracting", "approaching", "departing", "other"]
        ),
        max_size=60,
    )
)
def test_the_phase_masks_are_set_membership(phase):
    manip, near = V._label_flags(tuple(phase))
    np.testing.assert_array_equal(manip, [ph in V.MANIPULATION_PHASES for ph in phase])
    np.testing.assert_array_equal(near, [ph in V.NEAR_TASK_PHASES for ph in phase])


@settings(max_examples=60, deadline=None)
@given(
    picks=st.lists(st.integers(0, 3), min_size=1, max_size=20),
    seed=st.integers(0, 1000),
)
def test_first_listings_name_the_first_equal_box(picks, seed):
    rng = np.random.default_rng(seed)
    kinds = [
        NS(center=tuple(rng.normal(size=3)), size=tuple(rng.uniform(0.1, 1, 3)), yaw=float(y))
        for y in rng.uniform(-3, 3, 4)
    ]
    kinds[3] = NS(center=kinds[2].center, size=kinds[2].size, yaw=kinds[2].yaw + 1e-12)
    obstacles = [kinds[i] for i in picks]
    key = np.array([[*o.center, *o.size, o.yaw] for o in obstacles])
    _, index, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    np.testing.assert_array_equal(V._first_listings(obstacles), index[inverse.reshape(-1)])


def _box_frame_pair_major(Vv, C, H, cos, sin):
    """``_box_frame_bounds`` as first written: (c, 6) vertex rows against per-pair (c, 1)."""
    Vx, Vy, Vz = Vv[..., 0], Vv[..., 1], Vv[..., 2]
    c, s = cos[:, None], sin[:, None]
    dx, dy, dz = Vx - C[:, 0:1], Vy - C[:, 1:2], Vz - C[:, 2:3]
    lx, ly, lz = c * dx + s * dy, c * dy - s * dx, dz
    qx, qy, qz = np.abs(lx) - H[:, 0:1], np.abs(ly) - H[:, 1:2], np.abs(lz) - H[:, 2:3]
    ox, oy, oz = np.maximum(qx, 0.0), np.maximum(qy, 0.0), np.maximum(qz, 0.0)
    upper = (
        np.sqrt(ox * ox + oy * oy + oz * oz) + np.minimum(np.maximum(np.maximum(qx, qy), qz), 0.0)
    ).min(axis=1)
    g = [
        np.maximum(x.min(axis=1) - H[:, a], -H[:, a] - x.max(axis=1))
        for a, x in enumerate((lx, ly, lz))
    ]
    sep = (g[0] > 0.0) | (g[1] > 0.0) | (g[2] > 0.0)
    p = [np.maximum(x, 0.0) for x in g]
    lower = np.where(
        sep,
        np.sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]),
        np.maximum(np.maximum(g[0], g[1]), g[2]),
    )
    return lower, upper


@PROPERTY
@given(seed=st.integers(0, 10_000), c=st.integers(1, 300))
def test_the_polyhedron_box_frame_bounds_axis_major_are_pair_major_bit_for_bit(seed, c):
    rng = np.random.default_rng(seed)
    Vv = rng.normal(size=(c, 6, 3))
    C, H = rng.normal(size=(c, 3)), rng.uniform(0.05, 1.0, (c, 3))
    yaw = rng.uniform(-math.pi, math.pi, c)
    W = np.ascontiguousarray(Vv.transpose(2, 1, 0))
    got = VD._box_frame_bounds(
        W, np.ascontiguousarray(C.T), np.ascontiguousarray(H.T), np.cos(yaw), np.sin(yaw)
    )
    for g, want in zip(got, _box_frame_pair_major(Vv, C, H, np.cos(yaw), np.sin(yaw))):
        np.testing.assert_array_equal(g, want)


@PROPERTY
@given(seed=st.integers(0, 10_000), m=st.integers(1, 500), zeros=st.booleans())
def test_body_points_are_the_attitudes_product_bit_for_bit(seed, m, zeros):
    """Reachability's ``R_B^T d`` without the (m, 3, 3) attitudes: einsum's sum from zero in
    axis order, signs of zero included (a level hover with the arm straight below)."""
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(m, 3)) * (0.0 if zeros else 3.0)
    yaw = np.zeros(m) if zeros else rng.uniform(-math.pi, math.pi, m)
    d = rng.normal(size=(m, 3)) * 0.3
    if zeros:
        d[:, :2] = rng.choice([0.0, -0.0], size=(m, 2))
    want = np.einsum("nji,nj->ni", V.flatness_attitude(a, yaw, 9.81), d)
    got = V._body_points(a, yaw, d, 9.81)
    np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(np.signbit(got), np.signbit(want))
