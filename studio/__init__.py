"""The studio: a browser front end (viser) that draws ``planner_core`` plans and turns mouse edits
into new scenes.

Data flows one way: an edit of the session (``session.py``, built by ``editing.py``: a new scene,
validated again) goes to the planning service (``planning.py``, its worker thread in
``worker.py``); the resulting ``Plan`` comes back and is drawn by one render thread
(``render.py``) through the layers (``layers.py``, ``plan_layers.py``) and the sidebar
(``gui_sync.py``). ``app.py`` wires the parts; ``docs/architecture.md`` names each hop.

``planner_core`` never imports this package.
"""

__all__ = ["StudioServer"]


def __getattr__(name: str):
    if name == "StudioServer":  # lazy: importing ``studio.editing`` should not start viser
        from .app import StudioServer

        return StudioServer
    raise AttributeError(name)
