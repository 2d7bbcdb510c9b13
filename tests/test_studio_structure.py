"""The studio's shape (issue 10): no module over about 400 lines, and the long functions broken
into named steps: none over 50 lines (``def`` to its last line) in the modules split so far."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

STUDIO = Path(__file__).resolve().parent.parent / "studio"
MAX_MODULE_LINES = 400
MAX_FUNCTION_LINES = 50
SPLIT = (
    "bench",
    "editing",
    "history",
    "layers",
    "plots",
    "robot",
    "scene_layers",
    "screenshot",
)
"""The modules whose functions are held to ``MAX_FUNCTION_LINES``."""


def _lines(path: Path) -> int:
    return len(path.read_text(encoding="utf-8").splitlines())


@pytest.mark.parametrize("path", sorted(STUDIO.glob("*.py")), ids=lambda p: p.name)
def test_no_studio_module_is_over_400_lines(path):
    n = _lines(path)
    assert n <= MAX_MODULE_LINES, f"studio/{path.name} has {n} lines (at most {MAX_MODULE_LINES})"


@pytest.mark.parametrize("name", SPLIT)
def test_no_function_of_a_split_module_is_over_50_lines(name):
    path = STUDIO / f"{name}.py"
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    long = [
        f"{node.name} ({node.end_lineno - node.lineno + 1} lines, line {node.lineno})"
        for node in ast.walk(tree)
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))
        and node.end_lineno is not None
        and node.end_lineno - node.lineno + 1 > MAX_FUNCTION_LINES
    ]
    assert not long, f"studio/{name}.py: " + ", ".join(long)


def test_the_split_keeps_every_name_importable():
    """What other modules import from ``layers`` and ``editing`` is still there."""
    from studio import editing, history, layers, scene_layers

    for n in ("LAYERS", "LAYER_KEYS", "LABELS", "DEFAULT_TOGGLES", "default_toggles"):
        assert hasattr(layers, n), n
    for n in ("draw_scene", "_draw_obstacles", "_draw_mesh_obstacle", "_draw_tasks"):
        assert getattr(layers.LayerDrawer, n) is getattr(scene_layers.SceneLayers, n), n
    assert editing.History is history.History
    for n in ("Gizmos", "GizmoCallback", "yaw_to_wxyz", "wxyz_to_yaw", "EditError", "_reparse"):
        assert hasattr(editing, n), n
