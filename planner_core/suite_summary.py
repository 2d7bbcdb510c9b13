"""The suite's figures from its records: per configuration the success rate, the failures by
stage and cause, planning time, flight time and its ratio to the time-optimal bound, clearance,
collision-loop iterations, the same against clutter density, and each ablation against the full
planner on the same scenes. Seconds, metres; planning time in milliseconds. Percentiles are
numpy's default (linear interpolation between order statistics)."""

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
    """``{"configurations": {name: figures}, "overall": figures of all records,
    "against_full": {name: outcome counts on the scenes both planned}}``."""
    by_conf: dict[str, list[dict[str, Any]]] = {c.name: [] for c in configs}
    for r in records:
        by_conf.setdefault(r["configuration"], []).append(r)
    out: dict[str, Any] = {"configurations": {name: _one(recs) for name, recs in by_conf.items()}}
    against: dict[str, dict[str, Any]] = {}
    for c in configs:
        if c.ablation is None:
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
    return out
