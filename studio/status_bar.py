"""Plan quality at a glance: the status bar pinned at the top of the sidebar, and the verifier's
checks with their margins. Pure functions of the ``Plan`` (its ``verification``, ``timings_ms``
and ``params``); no viser here.

The bar: ok or FAILED, flight time [s, to 0.1 s], minimum clearance [mm], the tightest verifier
check (the failed one, or the smallest margin against its limit), planning time [ms], and the
change against the previous plan (flight time +/- s, clearance +/- mm).

A check of ``planner_core.verify`` records ``worst``, its *excess* over its bound (zero or
negative = slack; the unit is ``CHECK_UNITS``), except ``collision``, whose ``worst`` is the
minimum signed distance [m] (the bound is 0 m). It records no limit: where the limit is one of the
plan's parameters (``LIMIT_PARAMS``) the worst value is ``limit + worst``; where ``worst`` counts
tolerances (``error / tolerance - 1``) the limit is 1 tolerance; the other checks show their margin
alone. Numbers are rounded for people: mm for lengths, 0.1 s for times, two significant digits for
ratios, units on every number.
"""

from __future__ import annotations

import html
import math
from dataclasses import dataclass
from typing import Any

from planner_core.plan import Plan
from planner_core.verify import CHECK_UNITS

BAR_ID = "aerial-pnp-status-bar"
"""The id of the bar's block on the page (the browser tests read it and its ``data-*``)."""
LIMIT_PARAMS = {
    "base_velocity": "base_v_max",
    "base_acceleration": "base_a_max",
    "ee_velocity": "ee_v_max",
    "ee_acceleration": "ee_a_max",
    "tilt": "tilt_max_deg",
    "grasp_cone": "grasp_cone_deg",
    "gripper_in_sphere": "r_S",
}
"""Checks whose bound is a parameter of the plan (``plan.params``): worst value = limit + worst."""
COUNTS = ("problems", "samples")
"""Units of the checks whose ``worst`` is a count (0 when the check passes)."""
BAR_ROOM_PX = 110
"""The sidebar keeps this much [px] at its top for the bar when it scrolls something into view."""
PIN_CSS = (
    # viser draws the HTML inside a div of the sidebar's list of elements; that div sticks to the
    # top of the scroll area. A sticky box sticks in its nearest scroll container, and one ancestor
    # inside the scroll area (a collapse's grid item) has ``overflow: hidden``, a scroll container
    # that never scrolls: ``clip`` clips as well but is no scroll container, so the bar sticks to
    # the sidebar's. Not being one, the grid item would grow to its content's width (the charts
    # then widen in a loop, as uPlot fits its container): ``min-width: 0`` keeps it to its track.
    f'.mantine-ScrollArea-viewport div[style*="overflow: hidden"]:has(#{BAR_ID})'
    "{overflow:clip !important;min-width:0}"
    # what scrolls into view (a focused field, a clicked folder) stops below the bar, not under it
    f".mantine-ScrollArea-viewport:has(#{BAR_ID}){{scroll-padding-top:{BAR_ROOM_PX}px}}"
    f"div:has(> #{BAR_ID}){{position:sticky;top:0;z-index:20;"
    "background:var(--mantine-color-body);padding-top:4px;padding-bottom:2px}}"
)


@dataclass(frozen=True)
class Margin:
    """One check against its bound: ``value`` and ``limit`` in ``unit`` when known, the ``margin``
    (slack, negative = violated) in ``unit``, and ``ratio`` = margin / limit when the limit is
    known (for a check counted in tolerances, the margin itself)."""

    name: str
    ok: bool
    unit: str
    margin: float | None
    value: float | None = None
    limit: float | None = None
    ratio: float | None = None


# ----------------------------------------------------------------------------- rounding
def sig(x: float, digits: int = 2) -> str:
    """``x`` to ``digits`` significant digits, never in exponent form (``0.0037``, ``94``)."""
    if x == 0 or not math.isfinite(x):
        return "0" if x == 0 else str(x)
    decimals = digits - 1 - int(math.floor(math.log10(abs(x))))
    return f"{round(x, decimals):.{max(0, decimals)}f}"


def percent(ratio: float) -> str:
    """A ratio as a percentage, two significant digits (``0 %`` below 0.05 %)."""
    p = 100.0 * ratio
    return "0 %" if abs(p) < 0.05 else f"{sig(p)} %"


def quantity(x: float, unit: str, signed: bool = False) -> str:
    """``_quantity`` without a minus sign on a number that rounds to zero."""
    text = _quantity(x, unit, signed)
    number = text.split(" ", 1)[0]
    if number.lstrip("+-").strip("0.") == "":
        text = text.replace(number, number.lstrip("+-"), 1)
    return text


def _quantity(x: float, unit: str, signed: bool = False) -> str:
    """``x`` in ``unit`` (a ``CHECK_UNITS`` unit) for people: lengths in mm, times to 0.1 s,
    speeds and accelerations to 0.01, angles to 0.1 deg, tolerances to two significant digits,
    counts whole."""
    plus = "+" if signed else ""
    if unit == "m":
        return f"{x * 1e3:{plus}.0f} mm"
    if unit == "m or m/s":
        return f"{x * 1e3:{plus}.1f} mm or mm/s"
    if unit == "s":
        return f"{x:{plus}.1f} s"
    if unit in ("m/s", "m/s^2"):
        return f"{x:{plus}.2f} {unit}"
    if unit == "deg":
        return f"{x:{plus}.1f} deg"
    if unit == "tolerances":
        return f"{'+' if signed and x > 0 else ''}{sig(x)} tolerance"
    return f"{x:{plus}.0f} {unit}"


# ----------------------------------------------------------------------------- the checks
def check_margin(name: str, check: Any, plan: Plan) -> Margin | None:
    """The margin of check ``name`` of ``plan`` (None when it records no ``worst``)."""
    if not isinstance(check, dict) or check.get("worst") is None:
        return None
    ok, worst = bool(check.get("ok")), float(check["worst"])
    unit = CHECK_UNITS.get(name, "")
    if name == "collision":
        return Margin(name, ok, unit, worst, worst, 0.0)
    if unit in COUNTS:
        return Margin(name, ok, unit, None, worst, 0.0)
    if name in LIMIT_PARAMS and hasattr(plan.params, LIMIT_PARAMS[name]):
        limit = float(getattr(plan.params, LIMIT_PARAMS[name]))
        ratio = -worst / limit if limit > 0 else None
        return Margin(name, ok, unit, -worst, limit + worst, limit, ratio)
    if unit == "tolerances":
        return Margin(name, ok, unit, -worst, worst + 1.0, 1.0, -worst)
    return Margin(name, ok, unit, -worst)


def margins(plan: Plan) -> list[Margin]:
    """Every check of ``plan.verification`` that records a worst value, in the report's order."""
    v = plan.verification
    checks = v.get("checks", {}) if isinstance(v, dict) else {}
    out = [check_margin(k, c, plan) for k, c in checks.items()]
    return [m for m in out if m is not None]


def margin_words(m: Margin) -> str:
    """``base_velocity: 0.50 / 0.50 m/s (margin 0.00 m/s, 0 %)``, ``collision: 60 mm clearance
    (limit 0 mm)`` or ``base_in_corridor: margin 0 mm``."""
    if m.name == "collision" and m.value is not None:
        return f"{m.name}: {quantity(m.value, m.unit)} clearance (limit 0 mm)"
    if m.unit in COUNTS and m.value is not None:
        return f"{m.name}: {quantity(m.value, m.unit)}"
    if m.margin is None:
        return m.name
    slack = f"margin {quantity(m.margin, m.unit)}"
    if m.value is None or m.limit is None:
        return f"{m.name}: {slack}"
    value = quantity(m.value, m.unit)
    limit = quantity(m.limit, m.unit).split(" ", 1)[0]
    share = f", {percent(m.ratio)}" if m.ratio is not None and m.unit != "tolerances" else ""
    return f"{m.name}: {value.split(' ', 1)[0]} / {limit} {value.split(' ', 1)[1]} ({slack}{share})"


def short_words(m: Margin) -> str:
    """The bar's words for a check: ``base_velocity 0.50 / 0.50 m/s, 0 % margin`` when its limit
    is known, else ``margin_words``."""
    if not m.ok or m.ratio is None or m.value is None or m.limit is None or m.unit == "tolerances":
        return margin_words(m)
    value, unit = quantity(m.value, m.unit).split(" ", 1)
    limit = quantity(m.limit, m.unit).split(" ", 1)[0]
    return f"{m.name} {value} / {limit} {unit}, {percent(m.ratio)} margin"


def margin_rows(plan: Plan) -> list[str]:
    """The verifier's checks with their margins, a Markdown list item each (✓ or ✗)."""
    return [f"- {'✓' if m.ok else '✗'} {margin_words(m)}" for m in margins(plan)]


def tightest(plan: Plan) -> Margin | None:
    """The check the bar names: the first failed one, else the smallest margin against its limit
    (``ratio``; the checks whose limit is unknown cannot be compared and are left out)."""
    ms = margins(plan)
    failed = [m for m in ms if not m.ok]
    if failed:
        return failed[0]
    rated = [m for m in ms if m.ratio is not None]
    return min(rated, key=lambda m: m.ratio if m.ratio is not None else math.inf, default=None)


# ----------------------------------------------------------------------------- the bar
def clearance_m(plan: Plan | None) -> float | None:
    """The verifier's minimum clearance [m] of ``plan`` (None: not verified, or no obstacle)."""
    v = getattr(plan, "verification", None)
    c = v.get("min_clearance_m") if isinstance(v, dict) else None
    return None if c is None else float(c)


def flight_s(plan: Plan | None) -> float | None:
    """How long ``plan`` flies [s] (its duration; None without a trajectory)."""
    if plan is None or (plan.samples is None and plan.base is None):
        return None
    return float(plan.duration)


def change_words(plan: Plan | None, previous: Plan | None) -> str:
    """``vs previous: flight +1.2 s, clearance -5 mm`` (the plan drawn before ``plan``)."""
    if plan is None or not plan.ok:
        return "vs previous: - (no new plan to compare)"
    if previous is None or previous is plan:
        return "vs previous: none yet"
    parts = []
    for what, a, b, fmt in (
        ("flight", flight_s(plan), flight_s(previous), lambda d: f"{d:+.1f} s"),
        ("clearance", clearance_m(plan), clearance_m(previous), lambda d: f"{d * 1e3:+.0f} mm"),
    ):
        parts.append(f"{what} {fmt(a - b)}" if a is not None and b is not None else f"{what} -")
    return "vs previous: " + ", ".join(parts)


TIGHT = ("tightest: ", "failed: ")
"""How the bar names the check of ``tightest`` (passed, failed)."""


def bar_items(plan: Plan | None, error: str | None = None) -> list[str]:
    """The bar's first line, item by item: verdict, flight time, clearance, the tightest check,
    planning time."""
    if error is not None:
        return ["FAILED: planner error"]
    if plan is None:
        return ["planning..."]
    f = plan.failure
    head = "ok" if plan.ok else (f"FAILED at {f.stage}" if f is not None else "FAILED")
    out = [head]
    d, c = flight_s(plan), clearance_m(plan)
    out.append(f"flight {d:.1f} s" if d is not None else "flight -")
    out.append(f"clearance {c * 1e3:.0f} mm" if c is not None else "clearance -")
    t = tightest(plan)
    if t is not None:
        out.append(TIGHT[not t.ok] + short_words(t))
    total = plan.timings_ms.get("total")
    if total is not None:
        out.append(f"planned in {total:.0f} ms")
    return out


def bar_html(
    plan: Plan | None,
    counter: int,
    previous: Plan | None = None,
    error: str | None = None,
    refused: str | None = None,
) -> str:
    """The bar's block (its CSS pins it): the items of ``bar_items``, the change line, and a
    refused edit's reason. ``data-*`` carry the figures shown (the browser tests read them)."""
    items = bar_items(plan, error)
    ok = plan is not None and plan.ok and error is None
    d, c = flight_s(plan), clearance_m(plan)
    data = {
        "plan": str(counter),
        "ok": "1" if ok else "0",
        "flight": f"{d:.1f}" if d is not None else "",
        "clearance-mm": f"{c * 1e3:.0f}" if c is not None else "",
    }
    attrs = " ".join(f'data-{k}="{v}"' for k, v in data.items())
    color = "#1a7f37" if ok else "#d1242f"
    first = f'<b style="color:{color}">{html.escape(items[0])}</b>'
    rest = "".join(f" · {html.escape(x)}" for x in items[1:] if not x.startswith(TIGHT))
    lines = [first + rest]
    lines += [html.escape(x) for x in items if x.startswith(TIGHT)]
    lines.append(html.escape(change_words(plan, previous)))
    if refused:
        lines.append(f'<span style="color:#d1242f">edit refused: {html.escape(refused)}</span>')
    body = "".join(f"<div>{x}</div>" for x in lines)
    return (
        f"<style>{PIN_CSS}</style>"
        f'<div id="{BAR_ID}" {attrs} style="font-size:12px;line-height:1.45;padding:4px 6px;'
        f'border-radius:4px;border:1px solid {color}55">{body}</div>'
    )
