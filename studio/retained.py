"""Retained drawing into viser: the nodes one drawing call wants in a layer (``Batch``), kept
and updated in place when their kind and structure stay, created or removed otherwise, and the
meshes of polytopes by their half-spaces (``MeshCache``)."""

from __future__ import annotations

from collections import OrderedDict
from typing import Any

import numpy as np

from planner_core.polytope import Polytope


class MeshCache:
    """Polytope meshes by their (A, b) bytes: a drag replans often with unchanged polyhedra."""

    def __init__(self, size: int = 512):
        self._d: OrderedDict[bytes, tuple[np.ndarray, np.ndarray] | None] = OrderedDict()
        self._size = size

    def mesh(self, A: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        key = (
            np.ascontiguousarray(A, float).tobytes()
            + b"|"
            + np.ascontiguousarray(b, float).tobytes()
        )
        if key in self._d:
            self._d.move_to_end(key)
            return self._d[key]
        try:
            out = Polytope(A, b).mesh()
        except Exception:  # an empty or unbounded polyhedron is not drawn
            out = None
        self._d[key] = out
        while len(self._d) > self._size:
            self._d.popitem(last=False)
        return out


_STRUCTURAL = {
    "wireframe",
    "side",
    "flat_shading",
    "material",
    "cast_shadow",
    "receive_shadow",
    "point_shape",
    "anchor",
    "show_axes",
    "plane",
    "thickness_units",
}


class _Node:
    __slots__ = ("kind", "handle", "shape")

    def __init__(self, kind: str, handle: Any, shape: tuple):
        self.kind, self.handle, self.shape = kind, handle, shape


class Batch:
    """The nodes one ``draw_*`` call wants in a layer. A node of the same kind and structure as
    before is updated in place (viser skips unchanged properties); others are created; nodes not
    wanted any more are removed when the batch closes. Creating a node costs about a millisecond
    in viser 1.1, updating one a few microseconds, which keeps a drag's redraws cheap."""

    def __init__(self, api, nodes: dict[str, dict[str, _Node]], key: str, root: str):
        self.api, self.nodes, self.key, self.root = api, nodes, key, root
        self.old: dict[str, _Node] = nodes[key]
        self.new: dict[str, _Node] = {}

    def __enter__(self) -> "Batch":
        return self

    def __exit__(self, *exc) -> None:
        for name, n in self.old.items():
            if name not in self.new:
                n.handle.remove()
        self.nodes[self.key] = self.new

    def _upsert(self, name: str, kind: str, shape: tuple, create, props: dict[str, Any]) -> Any:
        n = self.old.get(name)
        if n is not None and n.kind == kind and n.shape == shape:
            for k, v in props.items():
                setattr(n.handle, k, v)
        else:
            if n is not None:
                n.handle.remove()
            n = _Node(kind, create(), shape)
        self.new[name] = n
        return n.handle

    def _add(
        self, method: str, name: str, shape_keys: tuple, args: tuple, kw: dict[str, Any]
    ) -> Any:
        path = f"{self.root}/{name}"
        structural = tuple(sorted((k, v) for k, v in kw.items() if k in _STRUCTURAL))
        shape = (structural,) + tuple(np.shape(a) for a in shape_keys)
        fn = getattr(self.api, method)
        props = {k: v for k, v in kw.items() if k not in _STRUCTURAL}
        return self._upsert(name, method, shape, lambda: fn(path, *args, **kw), props)

    def box(self, name: str, **kw) -> Any:
        return self._add("add_box", name, (), (), kw)

    def sphere(self, name: str, **kw) -> Any:
        return self._add("add_icosphere", name, (), (), kw)

    def lines(self, name: str, points: np.ndarray, colors: np.ndarray, **kw) -> Any:
        points = np.asarray(points, np.float32)
        colors = np.asarray(colors, np.uint8)
        h = self._add("add_line_segments", name, (points,), (points, colors), kw)
        if self.new[name].handle is h and self.old.get(name) is self.new[name]:
            h.points, h.colors = points, colors
        return h

    def mesh(self, name: str, vertices: np.ndarray, faces: np.ndarray, **kw) -> Any:
        vertices, faces = np.asarray(vertices, np.float32), np.asarray(faces, np.uint32)
        h = self._add("add_mesh_simple", name, (vertices, faces), (vertices, faces), kw)
        if self.old.get(name) is self.new[name]:
            h.vertices, h.faces = vertices, faces
        return h

    def points(self, name: str, points: np.ndarray, colors: np.ndarray, **kw) -> Any:
        points = np.asarray(points, np.float32)
        h = self._add("add_point_cloud", name, (points,), (points, colors), kw)
        if self.old.get(name) is self.new[name]:
            h.points = points
            h.colors = (
                np.broadcast_to(np.asarray(colors, np.uint8), points.shape).copy()
                if np.shape(colors) == (3,)
                else np.asarray(colors, np.uint8)
            )
        return h

    def label(self, name: str, text: str, **kw) -> Any:
        h = self._add("add_label", name, (), (text,), kw)
        if self.old.get(name) is self.new[name]:
            h.text = text
        return h

    def frame(self, name: str, **kw) -> Any:
        kw.setdefault("show_axes", False)
        return self._add("add_frame", name, (), (), kw)

    def raw(self, name: str, kind: str, create) -> Any:
        """A node created once by ``create(path)`` and kept as it is while the batch wants it."""
        n = self.old.get(name)
        if n is None or n.kind != kind:
            if n is not None:
                n.handle.remove()
            n = _Node(kind, create(f"{self.root}/{name}"), ())
        self.new[name] = n
        return n.handle
