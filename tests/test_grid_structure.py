"""Tests of the steps ``grid.build_grid`` and ``grid.nearest_box_distances`` are made of (the
grid's shape, the nearest-box search), and the length of every function of grid.py but the
numba kernels."""

from __future__ import annotations

import ast
import inspect

import numpy as np
import pytest

from planner_core import grid
from planner_core.errors import PlanningError

KERNELS = {
    "_rasterise_kernel": "compiled by numba; left as it is (not part of this refactor)",
    "_inflate_kernel": "compiled by numba; left as it is (not part of this refactor)",
    "_surface_kernel": "compiled by numba; left as it is (not part of this refactor)",
}
"""Functions excepted from the length rule, by name, with the reason."""


def test_no_function_of_grid_py_but_the_kernels_is_over_50_lines():
    tree = ast.parse(inspect.getsource(grid))
    long = [
        (f.name, f.end_lineno - f.lineno + 1)
        for f in ast.walk(tree)
        if isinstance(f, ast.FunctionDef)
        and f.end_lineno - f.lineno + 1 > 50
        and f.name not in KERNELS
    ]
    assert long == []


def test_the_excepted_functions_are_numba_kernels():
    for name in KERNELS:
        assert hasattr(getattr(grid, name), "py_func"), name


def test_the_grid_shape_and_its_refusals():
    lo, hi = np.zeros(3), np.array([1.0, 0.55, 0.05])
    assert grid._grid_shape(lo, hi, 0.1, 1000) == (10, 6, 1)
    with pytest.raises(PlanningError, match="positive number of metres"):
        grid._grid_shape(lo, hi, 0.0, 1000)
    with pytest.raises(PlanningError, match="min < max"):
        grid._grid_shape(hi, lo, 0.1, 1000)
    with pytest.raises(PlanningError, match="about 0.40 m"):
        grid._grid_shape(lo, hi, 0.1, 1)


def test_the_nearest_search_agrees_with_all_distances_in_several_chunks(monkeypatch):
    rng = np.random.default_rng(1)
    C, H = rng.uniform(-3, 3, (40, 3)), rng.uniform(0.05, 0.4, (40, 3))
    Y, P = rng.uniform(-3, 3, 40), rng.uniform(-4, 4, (300, 3))
    i, j = np.repeat(np.arange(300), 40), np.tile(np.arange(40), 300)
    full = grid.box_distances_pairs(P[i], C[j], H[j], Y[j]).reshape(300, 40)  # signed
    best, which = grid.nearest_box_distances(P, C, H, Y)
    np.testing.assert_allclose(best, full.min(axis=1), atol=1e-12)
    assert (which == full.argmin(axis=1)).all()
    search = grid._NearestSearch(P, C, H, Y)
    for g0 in range(len(search.starts)):  # one group per chunk
        search.chunk(g0, g0 + 1)
    np.testing.assert_array_equal(search.best, best)
    np.testing.assert_array_equal(search.which, which)
