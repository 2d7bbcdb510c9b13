"""The suite's figures from its records: per configuration the success rate, the failures by
stage and cause, planning time, flight time and its ratio to the time-optimal bound, clearance,
collision-loop iterations, the same against clutter density, each ablation against the full
planner and each peer against ours on the same scenes. Seconds, metres; planning time in
milliseconds. Percentiles are numpy's default (linear interpolation between order statistics)."""

from __future__ import annotations

from collections import Counter
from typing import TYPE_CHECKING, Any, Iterable, Sequence

import numpy as np

if TYPE_CHECKING:
    from .suite import Configuration

DENSITY_BINS = (0.0, 0.2, 0.4, 0.6, 0.8, 1.0)
"""Edges of the clutter-density bins of the plots and ``by_density`` (the last bin holds 1.0)."""


def _r(x: Any, digits: int = 6) -> Any:
    return None if x is None else round(float(x), digits)


def percentiles(
    values: Iterable[float | None], qs: tuple[int, ...] = (50, 95)
) -> dict[str, float | None]:
    """``p50``, ``p95``, ``max``, ``mean`` and ``n`` of the values that are not None."""
    v = np.asarray([x for x in values if x is not None], float)
    if not len(v):
        return {**{f"p{q}": None for q in qs}, "max": None, "mean": None, "n": 0}
    return {
        **{f"p{q}": _r(np.percentile(v, q)) for q in qs},
        "max": _r(v.max()),
        "mean": _r(v.mean()),
        "n": int(len(v)),
    }


def density_bin(d: float | None) -> int | None:
    """Index of the bin of ``DENSITY_BINS`` that holds density ``d`` (None for a scene file)."""
    if d is None:
        return None
    return min(int(np.searchsorted(DENSITY_BINS, d, side="right")) - 1, len(DENSITY_BINS) - 2)


def planning_ms(rec: dict[str, Any]) -> float | None:
    return (rec.get("timing") or {}).get("planning_ms")


def _one(recs: list[dict[str, Any]]) -> dict[str, Any]:
    ok = [r for r in recs if r["status"] == "ok"]
    fails = [r["failure"] for r in recs if r["failure"]]
    by_density = []
    for b in range(len(DENSITY_BINS) - 1):
        rb = [r for r in recs if density_bin(r.get("density")) == b]
        by_density.append(
            {
                "bin": [DENSITY_BINS[b], DENSITY_BINS[b + 1]],
                "records": len(rb),
                "ok": sum(r["status"] == "ok" for r in rb),
                "success_rate": _r(sum(r["status"] == "ok" for r in rb) / len(rb)) if rb else None,
                "planning_ms_p50": percentiles(planning_ms(r) for r in rb)["p50"],
            }
        )
    clear = [r["min_clearance_m"] for r in ok]
    return {
        "records": len(recs),
        "ok": len(ok),
        "success_rate": _r(len(ok) / len(recs)) if recs else None,
        "failures_by_stage": dict(Counter(f["stage"] for f in fails).most_common()),
        "failures_by_cause": dict(
            Counter(f"{f['stage']}: {f['cause']}" for f in fails).most_common()
        ),
        "planning_ms": percentiles(planning_ms(r) for r in recs),
        "planning_ms_ok": percentiles(planning_ms(r) for r in ok),
        "flight_s": percentiles(r["flight_s"] for r in ok),
        "bound_ratio": percentiles(r["bound_ratio"] for r in ok),
        "min_clearance_m": {
            "min": _r(min((c for c in clear if c is not None), default=None)),
            **{k: v for k, v in percentiles(clear, (5, 50)).items() if k in ("p5", "p50", "n")},
        },
        "collision_iterations": percentiles(r["collision_iterations"] for r in recs),
        "base_helped_tasks": sum(r.get("base_helped_tasks", 0) for r in recs),
        "colliding_tasks": sum(r.get("colliding_tasks", 0) for r in recs),
        "by_density": by_density,
    }


def summarise(records: list[dict[str, Any]], configs: Sequence[Configuration]) -> dict[str, Any]:
    """``{"configurations": {name: figures}, "against_full": {name: outcome counts on the scenes
    both planned}, "against_ours": {peer: the same and the figures on the scenes both verified}}``
    (``against_ours``: ``peer_against_ours``)."""
    by_conf: dict[str, list[dict[str, Any]]] = {c.name: [] for c in configs}
    for r in records:
        by_conf.setdefault(r["configuration"], []).append(r)
    out: dict[str, Any] = {"configurations": {name: _one(recs) for name, recs in by_conf.items()}}
    against: dict[str, dict[str, Any]] = {}
    for c in configs:
        if c.ablation is None or c.planner != "ours":
            continue
        full_name = type(c)(None, c.params).name
        full = {r["scene"]: r["status"] == "ok" for r in by_conf.get(full_name, [])}
        mine = {r["scene"]: r["status"] == "ok" for r in by_conf.get(c.name, [])}
        both = sorted(set(full) & set(mine))
        against[c.name] = {
            "against": full_name,
            "scenes": len(both),
            "both_ok": sum(full[s] and mine[s] for s in both),
            "only_full_ok": sum(full[s] and not mine[s] for s in both),
            "only_ablated_ok": sum(mine[s] and not full[s] for s in both),
            "both_failed": sum(not full[s] and not mine[s] for s in both),
        }
    out["against_full"] = against
    out["against_ours"] = {
        c.name: peer_against_ours(by_conf.get(type(c)(None, c.params).name, []), by_conf[c.name])
        | {"against": type(c)(None, c.params).name}
        for c in configs
        if c.planner != "ours"
    }
    return out


def peer_against_ours(ours: list[dict[str, Any]], peer: list[dict[str, Any]]) -> dict[str, Any]:
    """A peer against our planner on the scenes both planned: how many both, only ours, only the
    peer or neither verified; on the scenes both verified, the medians of planning time [ms],
    flight time [s] and clearance [m] of each (``[ours, peer]``) and on how many scenes the peer
    did better (planned faster, flew shorter, kept more clearance)."""
    a = {r["scene"]: r for r in ours}
    b = {r["scene"]: r for r in peer}
    both = sorted(set(a) & set(b))
    ok = [s for s in both if a[s]["status"] == "ok" and b[s]["status"] == "ok"]

    def pair(get: Any) -> list[float | None]:
        return [percentiles(get(x[s]) for s in ok)["p50"] for x in (a, b)]

    def peer_better(get: Any, lower: bool) -> int:
        vals = [(get(a[s]), get(b[s])) for s in ok]
        return sum(x is not None and y is not None and (y < x if lower else y > x) for x, y in vals)

    def clearance(r: dict[str, Any]) -> Any:
        return r.get("min_clearance_m")

    def flight(r: dict[str, Any]) -> Any:
        return r.get("flight_s")

    return {
        "scenes": len(both),
        "both_ok": len(ok),
        "only_ours_ok": sum(a[s]["status"] == "ok" and b[s]["status"] != "ok" for s in both),
        "only_peer_ok": sum(b[s]["status"] == "ok" and a[s]["status"] != "ok" for s in both),
        "both_failed": sum(a[s]["status"] != "ok" and b[s]["status"] != "ok" for s in both),
        "planning_ms_p50": pair(planning_ms),
        "flight_s_p50": pair(flight),
        "min_clearance_m_p50": pair(clearance),
        "peer_planned_faster": peer_better(planning_ms, True),
        "peer_flew_shorter": peer_better(flight, True),
        "peer_kept_more_clearance": peer_better(clearance, False),
    }
