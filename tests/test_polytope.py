"""Tests of planner_core.polytope: construction, membership, margins, Chebyshev balls,
vertices, meshes, pruning."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner_core.polytope import Polytope

LO = np.array([-1.0, 0.5, 2.0])
HI = np.array([2.0, 1.5, 2.4])


def box() -> Polytope:
    return Polytope.box(LO, HI)


def test_box_rows_are_unit_and_in_documented_order():
    P = box()
    assert P.A.shape == (6, 3) and P.b.shape == (6,)
    np.testing.assert_allclose(P.row_norms, 1.0)
    np.testing.assert_allclose(P.A[:3], np.eye(3))
    np.testing.assert_allclose(P.b, np.concatenate([HI, -LO]))


def test_box_rejects_inverted_bounds():
    with pytest.raises(ValueError):
        Polytope.box([0, 0, 1], [1, 1, 0])


def test_arrays_are_read_only_copies():
    A = np.eye(3)
    P = Polytope(np.vstack([A, -A]), np.ones(6))
    A[0, 0] = 5.0
    assert P.A[0, 0] == 1.0
    with pytest.raises(ValueError):
        P.A[0, 0] = 2.0


def test_shape_errors():
    with pytest.raises(ValueError):
        Polytope(np.ones((4, 2)), np.ones(4))
    with pytest.raises(ValueError):
        Polytope(np.ones((4, 3)), np.ones(3))
    with pytest.raises(ValueError):
        Polytope(np.full((4, 3), np.nan), np.ones(4))


def test_vertices_of_a_box():
    v = box().vertices()
    expected = np.array(list(itertools.product(*zip(LO, HI))))
    assert v.shape == (8, 3)
    for corner in expected:
        assert np.min(np.linalg.norm(v - corner, axis=1)) < 1e-9


def test_vertices_with_interior_point_and_near_boundary_hint():
    P = box()
    v1 = P.vertices(interior_point=(LO + HI) / 2)
    # a hint on the boundary is not usable; the Chebyshev centre is used instead
    v2 = P.vertices(interior_point=np.array([LO[0], 1.0, 2.2]))
    assert v1.shape == v2.shape == (8, 3)


def test_vertices_merge_degenerate_apex():
    # a square pyramid: four planes through the apex
    A = np.array([[0, 0, -1], [1, 0, 1], [-1, 0, 1], [0, 1, 1], [0, -1, 1]], dtype=float)
    b = np.array([0, 1, 1, 1, 1], dtype=float)
    v = Polytope(A, b).vertices()
    assert v.shape == (5, 3)
    assert np.min(np.linalg.norm(v - [0, 0, 1], axis=1)) < 1e-9


def test_vertices_errors():
    empty = Polytope.box([0, 0, 0], [1, 1, 1]).intersect(
        Polytope(np.array([[1.0, 0, 0]]), np.array([-1.0]))
    )
    with pytest.raises(ValueError):
        empty.vertices()
    flat = Polytope.box([0, 0, 0], [1, 1, 0])
    with pytest.raises(ValueError):
        flat.vertices()
    with pytest.raises(ValueError):
        Polytope(np.eye(3), np.ones(3)).vertices()


def test_contains_and_margin_scalar_and_vectorised():
    P = box()
    centre = (LO + HI) / 2
    assert P.contains(centre) is True
    assert P.margin(centre) == pytest.approx(0.2)  # half of the thinnest side (z: 0.4)
    pts = np.array([centre, HI, HI + 1e-6, LO - [0.1, 0, 0]])
    np.testing.assert_array_equal(P.contains(pts), [True, True, False, False])
    np.testing.assert_allclose(P.margin(pts), [0.2, 0.0, -1e-6, -0.1], atol=1e-12)
    assert P.contains(HI + 1e-10)  # within the default tolerance
    assert not P.contains(HI + 1e-10, tol=0.0)
    with pytest.raises(ValueError):
        P.contains(np.zeros((2, 2)))


def test_margin_is_scale_invariant():
    P = box()
    Q = Polytope(
        P.A * np.array([1, 2, 3, 4, 5, 6.0])[:, None], P.b * np.array([1, 2, 3, 4, 5, 6.0])
    )
    pts = np.random.default_rng(0).uniform(LO - 0.5, HI + 0.5, size=(50, 3))
    np.testing.assert_allclose(P.margin(pts), Q.margin(pts), atol=1e-12)
    np.testing.assert_allclose(Q.normalized().A, P.A, atol=1e-15)


def test_normalized_drops_trivial_zero_rows():
    P = Polytope(np.vstack([box().A, np.zeros((1, 3))]), np.concatenate([box().b, [3.0]]))
    N = P.normalized()
    assert N.n_rows == 6
    np.testing.assert_allclose(N.row_norms, 1.0)


def test_shrink_box():
    S = box().shrink(0.1)
    v = S.vertices()
    np.testing.assert_allclose(v.min(axis=0), LO + 0.1, atol=1e-9)
    np.testing.assert_allclose(v.max(axis=0), HI - 0.1, atol=1e-9)
    # per-row shrink, and shrink is measured along unit normals whatever the row scale
    T = Polytope(box().A * 3.0, box().b * 3.0).shrink(np.array([0.1, 0, 0, 0, 0, 0]))
    np.testing.assert_allclose(T.vertices().max(axis=0), HI - [0.1, 0, 0], atol=1e-9)


def test_intersect_and_translated():
    P = box()
    off = np.array([0.5, 0.2, 0.1])
    Q = Polytope.box(LO + off, HI + off)
    lo, hi = P.intersect(Q).bounding_box()
    np.testing.assert_allclose(lo, LO + off, atol=1e-9)
    np.testing.assert_allclose(hi, HI, atol=1e-9)
    lo, hi = P.translated([1, 2, 3]).bounding_box()
    np.testing.assert_allclose(lo, LO + [1, 2, 3], atol=1e-9)


@pytest.mark.parametrize("method", ["highs", "active_set"])
def test_chebyshev_ball_of_a_box(method):
    c, r = box().chebyshev_ball(method=method)
    assert r == pytest.approx(0.2, abs=1e-9)  # z side is 0.4
    assert c[2] == pytest.approx(2.2, abs=1e-9)
    assert box().margin(c) == pytest.approx(0.2, abs=1e-9)


@pytest.mark.parametrize("method", ["highs", "active_set"])
def test_chebyshev_ball_empty_and_unbounded(method):
    # x <= 0 and x >= 1 inside a big box: empty; radius -0.5 (push both faces by 0.5)
    P = Polytope.box([-5, -5, -5], [5, 5, 5]).intersect(
        Polytope(np.array([[1.0, 0, 0], [-1.0, 0, 0]]), np.array([0.0, -1.0]))
    )
    _, r = P.chebyshev_ball(method=method)
    assert r == pytest.approx(-0.5, abs=1e-9)
    with pytest.raises(ValueError):
        Polytope(np.eye(3), np.ones(3)).chebyshev_ball(method=method)


def test_chebyshev_unknown_method():
    with pytest.raises(ValueError):
        box().chebyshev_ball(method="simplex2000")


@settings(max_examples=60, deadline=None)
@given(st.integers(min_value=0, max_value=2**32 - 1), st.integers(min_value=4, max_value=40))
def test_active_set_matches_highs(seed, m):
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(m, 3)) * rng.uniform(0.2, 5.0, size=(m, 1))
    b = rng.normal(size=m)
    P = Polytope(A, b).intersect(Polytope.box([-3, -3, -3], [3, 3, 3]))  # bounded
    c1, r1 = P.chebyshev_ball(method="highs")
    c2, r2 = P.chebyshev_ball(method="active_set", start=rng.normal(size=3))
    assert r2 == pytest.approx(r1, abs=1e-7)
    assert P.margin(c2) >= r2 - 1e-9


def _signed_volume(v: np.ndarray, f: np.ndarray) -> float:
    return float(np.einsum("ij,ij->i", v[f[:, 0]], np.cross(v[f[:, 1]], v[f[:, 2]])).sum() / 6.0)


def test_mesh_is_closed_and_outward():
    # the box with its corner at HI cut off by x + y + z <= sum(HI) - t: a tetrahedron of legs t
    t = 0.3
    P = box().intersect(Polytope(np.array([[1.0, 1.0, 1.0]]), np.array([HI.sum() - t])))
    v, f = P.mesh()
    assert len(v) == 10 and f.shape[1] == 3 and f.min() >= 0 and f.max() < len(v)
    centre = v.mean(axis=0)
    n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    assert np.all(np.einsum("ij,ij->i", n, v[f].mean(axis=1) - centre) > 0)
    # every directed edge appears once and its reverse once: closed and consistently oriented
    edges = [
        (int(a), int(b))
        for tri in f
        for a, b in ((tri[0], tri[1]), (tri[1], tri[2]), (tri[2], tri[0]))
    ]
    assert len(set(edges)) == len(edges)
    assert all((b, a) in set(edges) for a, b in edges)
    assert _signed_volume(v, f) == pytest.approx(float(np.prod(HI - LO)) - t**3 / 6.0, rel=1e-9)


def test_pruned_drops_redundant_rows():
    P = box()
    extra = Polytope(
        np.array([[1.0, 0, 0], [0, 1.0, 1.0], [1.0, 0, 0]]), np.array([10.0, 100.0, HI[0]])
    )
    Q = P.intersect(extra).pruned()
    assert Q.n_rows == 6  # the far planes and the duplicate of x <= HI[0] are gone
    pts = np.random.default_rng(1).uniform(LO - 0.3, HI + 0.3, size=(500, 3))
    np.testing.assert_array_equal(Q.contains(pts), P.contains(pts))


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(min_value=0, max_value=2**31 - 1), m=st.integers(min_value=1, max_value=30))
def test_pruned_keeps_the_set_and_only_facets(seed, m):
    """A box cut by random planes (some through its corners, some repeated): the pruned polytope
    is the same set, and every row it keeps holds a facet (three vertices or more on it)."""
    rng = np.random.default_rng(seed)
    P = box()
    n = rng.normal(size=(m, 3))
    n /= np.linalg.norm(n, axis=1)[:, None]
    corners = np.array(list(itertools.product(*zip(LO, HI))))
    through = np.einsum("ij,ij->i", n, corners[rng.integers(0, 8, size=m)])
    b = np.where(
        rng.random(m) < 0.3, through, n @ (0.5 * (LO + HI)) + rng.uniform(0.05, 1.5, size=m)
    )
    if m > 2:
        n[-1], b[-1] = n[0], b[0]  # an identical row
    C = P.intersect(Polytope(n, b))
    Q = C.pruned()
    assert Q.n_rows <= C.n_rows
    v = C.vertices(0.5 * (LO + HI)) if C.chebyshev_ball()[1] > 1e-4 else None
    pts = rng.uniform(LO - 0.3, HI + 0.3, size=(2000, 3))
    m1, m2 = C.margin(pts), Q.margin(pts)
    away = np.abs(m1) > 1e-7
    np.testing.assert_array_equal((m1 >= 0)[away], (m2 >= 0)[away])
    if v is not None and Q.n_rows < C.n_rows:
        on = np.abs(v @ Q.A.T - Q.b[None, :]) <= 1e-7
        assert np.all(on.sum(axis=0) >= 3)
        rows = np.hstack([Q.A, Q.b[:, None]])
        assert len({tuple(np.round(r, 12)) for r in rows}) == Q.n_rows  # no row twice


def test_pruned_keeps_flat_polytope_unchanged():
    flat = Polytope.box([0, 0, 0], [1, 1, 0])
    assert flat.pruned().n_rows == 6


def test_whole_space():
    W = Polytope(np.zeros((0, 3)), np.zeros(0))
    assert W.contains(np.zeros(3))
    assert math.isinf(W.margin(np.zeros(3)))
    with pytest.raises(ValueError):
        W.chebyshev_ball()
