"""The studio: a browser front end (viser) that draws ``planner_core`` plans and turns mouse edits
into new scenes.

Data flows one way: a ``Scene`` goes to the planning worker (``worker.py``), the resulting
``Plan`` comes back and is drawn by one render thread (``app.py``) through the pure drawing
functions of ``layers.py``. Edits (``editing.py``) never mutate a scene; they build a new one and
re-validate it with ``planner_core.scene.parse_scene``.

``planner_core`` never imports this package.
"""

__all__ = ["StudioServer"]


def __getattr__(name: str):
    if name == "StudioServer":  # lazy: importing ``studio.editing`` should not start viser
        from .app import StudioServer

        return StudioServer
    raise AttributeError(name)
