"""Tests of the steps ``corridor.decompose`` is made of: input validation, the cell builder,
the packed-cell splice used by the overlap repair, and the assembly of the records."""

from __future__ import annotations

import numpy as np
import pytest

from planner_core.corridor import (
    _CellBuilder,
    _check_room_width,
    _clearance_words,
    _validated_inputs,
    decompose,
)
from planner_core.errors import PlanningError

VOXEL = 0.1
PATH = np.array([[0.2, 0.0, 1.2], [0.7, 1.0, 1.3], [2.0, 1.3, 1.4], [2.2, 0.5, 1.5]])
LO, HI = np.array([-1.0, -2.5, 0.0]), np.array([3.0, 3.0, 3.0])


def _points() -> np.ndarray:
    """Voxel centres of a slab x in [1.0, 1.4], y in [-2.0, 0.6], z in [0, 2.5]."""
    axes = [np.arange(a, b, VOXEL) + VOXEL / 2 for a, b in ((1.0, 1.4), (-2.0, 0.6), (0, 2.5))]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)


def test_validation_normalises_an_empty_obstacle_set():
    path, obs, lo, hi = _validated_inputs(PATH, [], LO, HI, 0.3, VOXEL, 1.5, 0.05, None)
    assert obs.shape == (0, 3) and lo.shape == hi.shape == (3,)
    assert path.dtype == obs.dtype == lo.dtype == np.float64


def test_validation_comes_before_the_room_check():
    # the room is too narrow, but the negative voxel is reported first
    with pytest.raises(ValueError, match="non-negative"):
        decompose(np.full((2, 3), 0.5), np.zeros((0, 3)), [0, 0, 0], [1, 1, 1], 0.6, -VOXEL)
    with pytest.raises(PlanningError):
        _check_room_width(np.zeros(3), np.ones(3), 0.6)
    _check_room_width(np.zeros(3), np.ones(3), 0.49)


def test_clearance_words():
    assert _clearance_words(0.3866, 0.3) == (
        "0.387 m (robot radius 0.300 m + 0.087 m for the spacing of the obstacle points)"
    )


@pytest.mark.parametrize("i", [0, 1])
def test_splice_equals_a_full_rebuild(i):
    """Rebuilding a pair with protected balls and splicing it in gives the same packed rows as
    building every cell with those balls."""
    obs = _points()
    builder = _CellBuilder.for_path(PATH, obs, LO, HI, 0.3, 0.3 + 0.0866, 1.5, True)
    packed = builder.build(np.arange(builder.n_cells))
    builder.r_end[i] = builder.r_start[i + 1] = 0.05
    packed.splice(i, builder.build(np.array([i, i + 1])))
    full = builder.build(np.arange(builder.n_cells))
    for name in ("A", "b", "off", "deficit", "worst"):
        np.testing.assert_array_equal(getattr(packed, name), getattr(full, name), err_msg=name)


def test_records_follow_the_path():
    cells = decompose(PATH, _points(), LO, HI, 0.3, VOXEL)
    assert len(cells) == len(PATH) - 1
    for k, c in enumerate(cells):
        np.testing.assert_array_equal(c.segment, PATH[k : k + 2])
        assert not c.segment.flags.writeable
        assert (c.overlap_radius_next is None) == (k == len(cells) - 1)
