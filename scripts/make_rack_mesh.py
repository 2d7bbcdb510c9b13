#!/usr/bin/env python3
"""Build the warehouse rack of ``scenes/rack_pick.json`` from trimesh primitives and write it as a
binary STL, so that the bundled mesh scene needs no downloaded asset.

    scripts/make_rack_mesh.py [--out scenes/meshes/rack.stl]

The rack's own frame: z up, origin on the floor at the middle of its footprint, x along its width,
y along its depth (the front at ``-y``). Four uprights (``UPRIGHT`` m square, ``HEIGHT`` m tall) at
the corners of a ``WIDTH`` x ``DEPTH`` footprint, and three shelves (``SHELF`` m thick) whose tops
are at ``SHELF_TOPS``: multiples of the scene's 0.1 m cells, so that the cover of boxes the planner
sees in the rack's place is no higher than a shelf and the object on it keeps its gripper clear.
Each part is a closed box; the shelves run through the uprights, so the mesh is a union of
overlapping closed parts: watertight, its inside by the non-zero winding rule
(``planner_core/meshes.py``). The 0.86 m from a shelf's top to the next one's underside let the
robot's rotor disk, about 0.5 m above the object it picks, fly in between them. The same script
always writes the same file (84 triangles, 4 kB).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import trimesh

WIDTH, DEPTH, HEIGHT = 1.8, 0.6, 2.2
"""Footprint [m] (uprights' outer faces) and height of the rack."""
UPRIGHT = 0.08
"""Edge [m] of an upright's square section."""
SHELF = 0.04
"""Thickness [m] of a shelf."""
SHELF_TOPS = (0.3, 1.2, 2.1)
"""Heights [m] of the shelves' tops."""
OUT = Path(__file__).resolve().parent.parent / "scenes" / "meshes" / "rack.stl"


def _box(size, center) -> trimesh.Trimesh:
    return trimesh.creation.box(
        extents=size, transform=trimesh.transformations.translation_matrix(center)
    )


def rack() -> trimesh.Trimesh:
    """The rack as one mesh: uprights and shelves, each a closed box (``_box``)."""
    parts = []
    for sx in (-1, 1):
        for sy in (-1, 1):
            c = (sx * (WIDTH - UPRIGHT) / 2, sy * (DEPTH - UPRIGHT) / 2, HEIGHT / 2)
            parts.append(_box((UPRIGHT, UPRIGHT, HEIGHT), c))
    for top in SHELF_TOPS:
        parts.append(_box((WIDTH, DEPTH, SHELF), (0.0, 0.0, top - SHELF / 2)))
    return trimesh.util.concatenate(parts)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=OUT, help=f"the STL file to write (default {OUT})")
    args = ap.parse_args(argv)
    mesh = rack()
    assert mesh.is_watertight and np.all(np.abs(mesh.bounds[1, :2] + mesh.bounds[0, :2]) < 1e-12)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_bytes(mesh.export(file_type="stl"))
    print(
        f"{args.out}: {len(mesh.faces)} triangles, {WIDTH} x {DEPTH} x {HEIGHT} m", file=sys.stderr
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
