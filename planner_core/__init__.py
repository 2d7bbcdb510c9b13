"""Motion planning for aerial pick-and-place (Cao et al.), as a library.

Conventions, stated once for the whole package:

- World frame z-up; gravity is ``-g e_3``. Paper coordinates (z along gravity) are read with z
  negated.
- SI units: metres, seconds, radians in code (degrees only in files people edit, e.g. ``yaw_deg``).
- A half-space row ``(a, b)`` means ``a . x <= b``; a polyhedron is ``A x <= b``.
- Quaternions, where any appear, are ``wxyz``.

This package never imports viser or the studio.
"""

from typing import Any

__version__ = "0.1.0"

# The entry point is ``planner_core.pipeline.plan``: the name ``plan`` at the package level is the
# submodule ``planner_core.plan`` (the Plan record), which Python binds there once imported.
_PUBLIC = {
    "Plan": ("planner_core.plan", "Plan"),
    "Scene": ("planner_core.scene", "Scene"),
    "load_scene": ("planner_core.scene", "load_scene"),
    "parse_scene": ("planner_core.scene", "parse_scene"),
    "save_scene": ("planner_core.scene", "save_scene"),
    "Params": ("planner_core.params", "Params"),
    "SceneError": ("planner_core.errors", "SceneError"),
    "Failure": ("planner_core.errors", "Failure"),
}
__all__ = sorted(_PUBLIC)


def __getattr__(name: str) -> Any:
    """``from planner_core import plan, load_scene, ...`` without importing the solvers until used
    (``aerial-pnp check`` and ``schema`` stay quick)."""
    if name in _PUBLIC:
        import importlib

        module, attr = _PUBLIC[name]
        return getattr(importlib.import_module(module), attr)
    raise AttributeError(f"module 'planner_core' has no attribute {name!r}")
