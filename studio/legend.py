"""The legend: what each visible layer's colours mean, and the colour bars of *Speed as colour*.

The table is ``palette.LEGEND`` (one home, next to the colours); this module picks its rows for
the layers shown and writes them for people, as plain lines (``legend_lines``) and as the
sidebar's markdown with colour swatches (``legend_markdown``). ``Legend`` keeps the sidebar's
panel in step: the view calls it when a layer or *Speed as colour* is switched, the drawer when
it drew a plan (the speeds of the bars are that plan's).

Speeds are shown in m/s with two decimals: the ramps go linearly from the slow colour at 0 m/s
to the fast colour at the top speed ``max |v|`` of the samples drawn (``plan_layers``).
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from planner_core.plan import Plan

from . import palette as P
from .palette import Swatch
from .plan_layers import decimate, manipulation_mask

LEGEND_ID = "aerial-pnp-legend"
"""The id of the legend's block on the page (the browser tests read its ``data-layers``)."""
SPEED_NAMES = {"base": "base speed", "ee": "end-effector speed"}


@dataclass(frozen=True)
class Speeds:
    """The top speeds [m/s] the ramps reach; None for a layer drawn in one colour (no samples)."""

    base: float | None = None
    ee: float | None = None

    def of(self, layer: str) -> float | None:
        return self.base if layer == "base" else self.ee


def _top_speed(v: np.ndarray) -> float:
    """``max |v|`` [m/s] over the rows of ``v`` (n, 3), as ``plan_layers.speed_colors`` takes it."""
    s = np.linalg.norm(np.asarray(v, float), axis=1)
    return float(s.max()) if len(s) else 0.0


def plan_speeds(plan: Plan | None) -> Speeds:
    """The top speeds of the samples ``plan_layers`` draws: the base's decimated samples, the
    end-effector's with the manipulation windows kept and its non-finite samples left out."""
    s = getattr(plan, "samples", None)
    if plan is None or s is None or len(s.t) < 2:
        return Speeds()
    base = _top_speed(s.base_velocity[decimate(len(s.t))])
    ee = None
    if s.ee_position is not None:
        idx = decimate(len(s.t), keep=manipulation_mask(plan))
        idx = idx[np.all(np.isfinite(np.asarray(s.ee_position)[idx]), axis=1)]
        if len(idx) >= 2:
            ee = _top_speed(s.ee_velocity[idx]) if s.ee_velocity is not None else 0.0
    return Speeds(base, ee)


def visible_swatches(toggles: Mapping[str, bool]) -> list[Swatch]:
    """The rows of ``palette.LEGEND`` whose layer is shown, in the table's order."""
    return [w for w in P.LEGEND if toggles.get(w.layer, False)]


def speed_words(layer: str, top: float | None, speed_as_color: bool) -> str:
    """The colour bar of ``layer`` ("base" or "ee") in words: ``base speed: 0.00 m/s (blue) ..
    1.23 m/s (magenta)``."""
    name = SPEED_NAMES[layer]
    if not speed_as_color:
        return f"{name}: one colour (Speed as colour is off)"
    if top is None:
        return f"{name}: one colour (the plan has no samples)"
    return f"{name}: 0.00 m/s .. {top:.2f} m/s"


def legend_lines(
    toggles: Mapping[str, bool], speeds: Speeds, speed_as_color: bool = True
) -> list[str]:
    """The legend as plain lines: ``<colour words>: <meaning>`` per visible row, then the colour
    bar of each visible speed-coloured trajectory."""
    out = [f"{w.words}: {w.meaning}" for w in visible_swatches(toggles)]
    for layer, _, _ in P.SPEED_RAMPS:
        if toggles.get(layer, False):
            out.append(speed_words(layer, speeds.of(layer), speed_as_color))
    return out or ["(no layer shown)"]


SWATCH_CSS = "display:inline-block;width:22px;vertical-align:middle;margin-right:6px;"
LOOKS = {
    "line": "height:4px;border-radius:2px;",
    "box": "height:11px;border-radius:2px;",
    "translucent": "height:11px;border-radius:2px;opacity:0.55;",
    "ball": "height:11px;width:11px;border-radius:50%;",
    "ring": "height:9px;width:9px;border-radius:50%;background:none !important;",
}


def swatch_html(w: Swatch) -> str:
    """A little picture of a row: a bar, a box, a ball or a ring in its colours (several colours
    as a gradient), or the letters "Aa" for text."""
    if w.look == "text" or not w.colors:
        return f'<span style="{SWATCH_CSS}font-weight:bold;font-size:11px">Aa</span>'
    hexes = [P.hex_color(c) for c in w.colors]
    fill = hexes[0] if len(hexes) == 1 else f"linear-gradient(to right,{','.join(hexes)})"
    look = LOOKS.get(w.look, LOOKS["box"])
    border = f"border:2px solid {hexes[0]};" if w.look == "ring" else ""
    return f'<span style="{SWATCH_CSS}{look}{border}background:{fill}"></span>'


def bar_html(layer: str, lo: np.ndarray, hi: np.ndarray, top: float | None, on: bool) -> str:
    """The colour bar of a speed ramp: 0 m/s, the gradient slow to fast, the top speed."""
    if not on or top is None:
        one = swatch_html(Swatch(layer, (lo,), "line", "", ""))
        return f"<div>{one}{speed_words(layer, top, on)}</div>"
    grad = f"linear-gradient(to right,{P.hex_color(lo)},{P.hex_color(hi)})"
    return (
        f'<div>{SPEED_NAMES[layer]}<br>0.00 m/s <span style="display:inline-block;width:90px;'
        f'height:9px;vertical-align:middle;border-radius:2px;background:{grad}"></span> '
        f"{top:.2f} m/s</div>"
    )


def legend_markdown(
    toggles: Mapping[str, bool], speeds: Speeds, speed_as_color: bool = True
) -> str:
    """The sidebar's legend (markdown with inline HTML): a swatch and its words per visible row,
    then the colour bars. The block carries the visible layers in ``data-layers``."""
    rows = [
        f"<div>{swatch_html(w)}<b>{w.words}</b>: {w.meaning}</div>"
        for w in visible_swatches(toggles)
    ]
    for layer, lo, hi in P.SPEED_RAMPS:
        if toggles.get(layer, False):
            rows.append(bar_html(layer, lo, hi, speeds.of(layer), speed_as_color))
    shown = " ".join(sorted({w.layer for w in visible_swatches(toggles)}))
    body = "".join(rows) or "<div>(no layer shown)</div>"
    return f'<div id="{LEGEND_ID}" data-layers="{shown}" style="font-size:12px">{body}</div>'


class Legend:
    """The legend panel of the sidebar (a markdown handle), kept in step with the layers shown,
    *Speed as colour* and the plan drawn. Called from viser's callback threads and the render
    thread; the lock keeps each write whole."""

    def __init__(self, handle: Any, toggles: Mapping[str, bool], speed_as_color: bool = True):
        self.handle = handle
        self._lock = threading.Lock()
        self._toggles = dict(toggles)
        self._speed_as_color = speed_as_color
        self._speeds = Speeds()
        self._show()

    def set_layers(self, toggles: Mapping[str, bool], speed_as_color: bool) -> None:
        with self._lock:
            self._toggles, self._speed_as_color = dict(toggles), bool(speed_as_color)
            self._show()

    def set_plan(self, plan: Plan | None) -> None:
        """The plan the trajectories show now (None: no plan drawn)."""
        speeds = plan_speeds(plan)
        with self._lock:
            self._speeds = speeds
            self._show()

    @property
    def text(self) -> str:
        with self._lock:
            return "\n".join(legend_lines(self._toggles, self._speeds, self._speed_as_color))

    def _show(self) -> None:
        md = legend_markdown(self._toggles, self._speeds, self._speed_as_color)
        if self.handle is not None and self.handle.content != md:
            self.handle.content = md
