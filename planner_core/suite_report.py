"""``report.html`` of a suite: one self-contained page (inline SVG charts, inline CSS, no script,
nothing fetched) from the content of ``results.json``: the summary per configuration, success and
planning time against clutter density, the failures by stage and cause, the distributions of
planning time, flight-to-bound ratio, clearance and collision-loop iterations, and every failure
with a link to its scene file (which the studio opens)."""

from __future__ import annotations

import html
import math
from pathlib import Path
from typing import Any, Callable, Iterable, Sequence

import numpy as np

from .output import atomic_write_text
from .suite_summary import DENSITY_BINS, planning_ms

COLOURS = ("#1f6fb4", "#d62728", "#2a9d3a", "#9467bd", "#e07b00", "#8c564b", "#17becf", "#7f7f7f")
W, H, PAD_L, PAD_B, PAD_T, PAD_R = 460, 260, 56, 40, 28, 12

_CSS = (
    "\n"
    "body{font:14px/1.45 system-ui,sans-serif;margin:24px auto;max-width:1000px;color:#222;"
    "padding:0 12px}\n"
    "h1{font-size:22px}h2{font-size:17px;margin-top:28px;border-bottom:1px solid #ddd}\n"
    "table{border-collapse:collapse;margin:8px 0;font-size:13px}"
    "td,th{border:1px solid #ddd;padding:3px 7px;text-align:right}\n"
    "th{background:#f4f4f4}td.l,th.l{text-align:left}.charts{display:flex;flex-wrap:wrap;gap:12px}\n"
    "svg{background:#fff;border:1px solid #e4e4e4}"
    "svg text{font:11px system-ui,sans-serif;fill:#333}\n"
    ".note{color:#555;font-size:13px}code{background:#f4f4f4;padding:0 3px}\n"
)


def _e(x: Any) -> str:
    return html.escape(str(x), quote=True)


def _num(x: Any, fmt: str = "{:.3g}") -> str:
    return "-" if x is None else fmt.format(x)


def _ticks(lo: float, hi: float, n: int = 5) -> list[float]:
    if hi <= lo:
        hi = lo + 1.0
    step = 10 ** math.floor(math.log10((hi - lo) / n))
    for m in (1, 2, 2.5, 5, 10):
        if (hi - lo) / (m * step) <= n:
            step *= m
            break
    start = math.ceil(lo / step - 1e-9) * step
    return [round(start + i * step, 10) for i in range(int((hi - start) / step + 1e-9) + 1)]


def _round_label(v: float) -> str:
    """A tick label of a log axis: 1,000 rather than 1e+03."""
    return f"{v:,.0f}" if v >= 10 else f"{v:.2g}"


class _Chart:
    """One SVG chart: linear x, linear or log10 y; ``svg()`` closes it."""

    def __init__(
        self,
        title: str,
        xlim: tuple[float, float],
        ylim: tuple[float, float],
        xlabel: str,
        ylabel: str,
        logy: bool = False,
        xticks: Sequence[float] | None = None,
        xlabels: Sequence[str] | None = None,
    ) -> None:
        self.logy = logy
        self.x0, self.x1 = xlim
        y0, y1 = ylim
        self.y0, self.y1 = (math.log10(y0), math.log10(y1)) if logy else (y0, y1)
        self.parts = [
            f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" '
            f'viewBox="0 0 {W} {H}">',
            f'<text x="{W / 2}" y="16" text-anchor="middle" font-weight="bold">{_e(title)}</text>',
        ]
        px0, px1, py0, py1 = PAD_L, W - PAD_R, H - PAD_B, PAD_T
        self.parts.append(
            f'<rect x="{px0}" y="{py1}" width="{px1 - px0}" height="{py0 - py1}" fill="none" '
            'stroke="#999"/>'
        )
        if logy:
            yt = [
                10.0**k * m
                for k in range(math.floor(self.y0), math.ceil(self.y1) + 1)
                for m in (1, 2, 5)
            ]
            yt = [t for t in yt if y0 <= t <= y1]
        else:
            yt = _ticks(y0, y1)
        for t in yt:
            y = self.fy(t)
            label = _round_label(t) if logy else f"{t:g}"
            self.parts.append(
                f'<line x1="{px0}" x2="{px1}" y1="{y:.1f}" y2="{y:.1f}" stroke="#eee"/>'
                f'<text x="{px0 - 4}" y="{y + 4:.1f}" text-anchor="end">{label}</text>'
            )
        xt = xticks if xticks is not None else _ticks(self.x0, self.x1)
        for i, t in enumerate(xt):
            x = self.fx(t)
            label = xlabels[i] if xlabels is not None else f"{t:g}"
            self.parts.append(
                f'<text x="{x:.1f}" y="{py0 + 14}" text-anchor="middle">{_e(label)}</text>'
            )
        self.parts.append(
            f'<text x="{(px0 + px1) / 2}" y="{H - 6}" text-anchor="middle">{_e(xlabel)}</text>'
            f'<text x="12" y="{(py0 + py1) / 2}" text-anchor="middle" '
            f'transform="rotate(-90 12 {(py0 + py1) / 2})">{_e(ylabel)}</text>'
        )

    def fx(self, x: float) -> float:
        return PAD_L + (x - self.x0) / ((self.x1 - self.x0) or 1.0) * (W - PAD_R - PAD_L)

    def fy(self, y: float) -> float:
        v = math.log10(max(y, 10.0**self.y0)) if self.logy else y
        return (H - PAD_B) - (v - self.y0) / ((self.y1 - self.y0) or 1.0) * (H - PAD_B - PAD_T)

    def line(
        self,
        pts: Iterable[tuple[float, float | None]],
        colour: str,
        label: str | None = None,
        k: int = 0,
    ) -> None:
        kept = [(x, y) for x, y in pts if y is not None]
        if kept:
            d = " ".join(f"{self.fx(x):.1f},{self.fy(y):.1f}" for x, y in kept)
            self.parts.append(
                f'<polyline points="{d}" fill="none" stroke="{colour}" stroke-width="2"/>'
            )
            self.parts += [
                f'<circle cx="{self.fx(x):.1f}" cy="{self.fy(y):.1f}" r="3" fill="{colour}"/>'
                for x, y in kept
            ]
        if label:
            self.legend(label, colour, k)

    def dots(self, pts: Iterable[tuple[float, float | None]], colour: str) -> None:
        self.parts += [
            f'<circle cx="{self.fx(x):.1f}" cy="{self.fy(y):.1f}" r="2.2" fill="{colour}" '
            'fill-opacity="0.45"/>'
            for x, y in pts
            if y is not None
        ]

    def bars(
        self,
        edges: Sequence[float],
        counts: Sequence[float],
        colour: str,
        width_frac: float = 1.0,
        offset: float = 0.0,
    ) -> None:
        for a, b, c in zip(edges[:-1], edges[1:], counts):
            if c <= 0:
                continue
            wa = a + (b - a) * offset
            x, x1 = self.fx(wa), self.fx(wa + (b - a) * width_frac)
            y = self.fy(c)
            self.parts.append(
                f'<rect x="{x:.1f}" y="{y:.1f}" width="{max(x1 - x - 1, 1):.1f}" '
                f'height="{self.fy(self.y0 if not self.logy else 10**self.y0) - y:.1f}" '
                f'fill="{colour}" fill-opacity="0.75"/>'
            )

    legend_low = False
    """Legend in the lower left corner (where a success rate near 1 leaves room) instead of the
    upper."""

    def legend(self, label: str, colour: str, k: int) -> None:
        y = (H - PAD_B - 10 - 14 * k) if self.legend_low else PAD_T + 12 + 14 * k
        self.parts.append(
            f'<rect x="{PAD_L + 8}" y="{y - 8}" width="10" height="10" fill="{colour}"/>'
            f'<text x="{PAD_L + 22}" y="{y + 1}">{_e(label)}</text>'
        )

    def svg(self) -> str:
        return "".join(self.parts) + "</svg>"


def _hbar(title: str, items: list[tuple[str, int]], colour: str = COLOURS[1]) -> str:
    """A horizontal bar chart of ``(label, count)``."""
    if not items:
        return ""
    row, left, width = 18, 380, W + 480
    h = PAD_T + row * len(items) + 10
    top = max(c for _, c in items)
    out = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{h}" '
        f'viewBox="0 0 {width} {h}">',
        f'<text x="{width / 2}" y="16" text-anchor="middle" font-weight="bold">{_e(title)}</text>',
    ]
    for i, (label, c) in enumerate(items):
        y = PAD_T + i * row
        w = (width - left - 40) * c / top
        out.append(
            f'<text x="{left - 6}" y="{y + 12}" text-anchor="end">{_e(label[:64])}</text>'
            f'<rect x="{left}" y="{y + 2}" width="{w:.1f}" height="{row - 5}" fill="{colour}"/>'
            f'<text x="{left + w + 4:.1f}" y="{y + 12}">{c}</text>'
        )
    return "".join(out) + "</svg>"


def _by_conf(records: list[dict[str, Any]]) -> dict[str, list[dict[str, Any]]]:
    out: dict[str, list[dict[str, Any]]] = {}
    for r in records:
        out.setdefault(r["configuration"], []).append(r)
    return out


def _density_charts(summary: dict[str, Any], by_conf: dict[str, list[dict[str, Any]]]) -> list[str]:
    mids = [0.5 * (a + b) for a, b in zip(DENSITY_BINS[:-1], DENSITY_BINS[1:])]
    labels = [f"{a:.1f}-{b:.1f}" for a, b in zip(DENSITY_BINS[:-1], DENSITY_BINS[1:])]
    confs = summary["configurations"]
    if not any(r.get("density") is not None for recs in by_conf.values() for r in recs):
        return []
    ch = _Chart(
        "Success rate against clutter density",
        (0, 1),
        (0, 1.05),
        "clutter density (bins)",
        "success rate",
        xticks=mids,
        xlabels=labels,
    )
    ch.legend_low = True
    for k, (name, figs) in enumerate(confs.items()):
        ch.line(
            [(m, b["success_rate"]) for m, b in zip(mids, figs["by_density"])],
            COLOURS[k % 8],
            name,
            k,
        )
    times = [t for recs in by_conf.values() for r in recs if (t := planning_ms(r))]
    lo, hi = max(min(times, default=10.0) / 1.5, 1.0), max(max(times, default=1000.0) * 1.5, 10.0)
    tc = _Chart(
        "Planning time against clutter density",
        (0, 1),
        (lo, hi),
        "clutter density (dots: scenes; line: median per bin)",
        "planning time [ms]",
        logy=True,
    )
    for k, (name, recs) in enumerate(by_conf.items()):
        tc.dots(
            [(r["density"], planning_ms(r)) for r in recs if r.get("density") is not None],
            COLOURS[k % 8],
        )
        tc.line(
            [(m, b["planning_ms_p50"]) for m, b in zip(mids, confs[name]["by_density"])],
            COLOURS[k % 8],
            name,
            k,
        )
    return [ch.svg(), tc.svg()]


def _histograms(by_conf: dict[str, list[dict[str, Any]]]) -> list[str]:
    # (title, the value of a record (JSON), x label, log bins, plans that verify only)
    specs: list[tuple[str, Callable[[dict[str, Any]], Any], str, bool, bool]] = [
        ("Planning time", lambda r: planning_ms(r), "planning time [ms] (log bins)", True, False),
        (
            "Flight time over the time-optimal bound",
            lambda r: r["bound_ratio"],
            "flight / bound",
            False,
            True,
        ),
        ("Minimum clearance", lambda r: r["min_clearance_m"], "min clearance [m]", False, True),
        (
            "Collision-loop iterations per scene",
            lambda r: r["collision_iterations"],
            "iterations",
            False,
            False,
        ),
    ]
    integer = {"Collision-loop iterations per scene"}
    out: list[str] = []
    n_conf = max(len(by_conf), 1)
    for title, get, xlabel, logx, ok_only in specs:
        vals = {
            name: [
                get(r) for r in recs if (r["status"] == "ok" or not ok_only) and get(r) is not None
            ]
            for name, recs in by_conf.items()
        }
        allv = [v for vs in vals.values() for v in vs]
        if not allv:
            continue
        if logx:
            allv = [max(v, 1e-3) for v in allv]
            edges = np.linspace(math.log10(min(allv)), math.log10(max(allv)) + 1e-9, 16)
        elif title in integer:  # one bar per count
            edges = np.arange(
                min(allv) - 0.5,
                max(allv) + 1.5,
                max(1, math.ceil((max(allv) - min(allv) + 1) / 30)),
            )
        else:
            lo, hi = min(allv), max(allv)
            edges = np.linspace(lo, hi + (1e-9 if hi > lo else 1.0), 16)
        counts = {
            n: np.histogram([math.log10(max(v, 1e-3)) if logx else v for v in vs], edges)[0]
            for n, vs in vals.items()
        }
        top = max(int(c.max()) for c in counts.values()) or 1
        xt = _ticks(edges[0], edges[-1])
        ch = _Chart(
            title + (" (plans that verify)" if ok_only else ""),
            (edges[0], edges[-1]),
            (0, top * 1.1),
            xlabel,
            "count",
            xticks=xt,
            xlabels=[_round_label(10**t) for t in xt] if logx else None,
        )
        for k, (name, c) in enumerate(counts.items()):
            ch.bars(
                list(edges), list(c), COLOURS[k % 8], width_frac=1.0 / n_conf, offset=k / n_conf
            )
            ch.legend(name, COLOURS[k % 8], k)
        out.append(ch.svg())
    return out


def _summary_table(summary: dict[str, Any]) -> str:
    head = (
        "configuration",
        "records",
        "success",
        "planning p50 / p95 / max [ms]",
        "flight p50 [s]",
        "flight/bound p50 / p95",
        "min clearance min / p50 [m]",
        "collision iterations p50 / max",
        "tasks the base helped",
        "tasks left colliding",
    )
    rows = [
        "<tr>"
        + "".join(f'<th class="{"l" if i == 0 else ""}">{_e(h)}</th>' for i, h in enumerate(head))
        + "</tr>"
    ]
    for name, f in summary["configurations"].items():
        pm, fl, br, mc, ci = (
            f["planning_ms"],
            f["flight_s"],
            f["bound_ratio"],
            f["min_clearance_m"],
            f["collision_iterations"],
        )
        cells = [
            name,
            f["records"],
            f"{f['ok']} ({_num(f['success_rate'] and 100 * f['success_rate'], '{:.1f}')} %)",
            f"{_num(pm['p50'], '{:.0f}')} / {_num(pm['p95'], '{:.0f}')} / "
            f"{_num(pm['max'], '{:.0f}')}",
            _num(fl["p50"], "{:.2f}"),
            f"{_num(br['p50'], '{:.3f}')} / {_num(br['p95'], '{:.3f}')}",
            f"{_num(mc['min'], '{:.3f}')} / {_num(mc['p50'], '{:.3f}')}",
            f"{_num(ci['p50'], '{:.0f}')} / {_num(ci['max'], '{:.0f}')}",
            f["base_helped_tasks"],
            f["colliding_tasks"],
        ]
        rows.append(
            "<tr>"
            + "".join(
                f'<td class="{"l" if i == 0 else ""}">{_e(c)}</td>' for i, c in enumerate(cells)
            )
            + "</tr>"
        )
    return "<table>" + "".join(rows) + "</table>"


def _against_table(summary: dict[str, Any]) -> str:
    a = summary.get("against_full") or {}
    if not a:
        return ""
    rows = [
        "<tr><th class='l'>ablation</th><th class='l'>against</th><th>scenes</th>"
        "<th>both verify</th>"
        "<th>only the full planner</th><th>only the ablation</th><th>neither</th></tr>"
    ]
    for name, c in a.items():
        rows.append(
            f"<tr><td class='l'>{_e(name)}</td><td class='l'>{_e(c['against'])}</td>"
            f"<td>{c['scenes']}</td>"
            f"<td>{c['both_ok']}</td><td>{c['only_full_ok']}</td><td>{c['only_ablated_ok']}</td>"
            f"<td>{c['both_failed']}</td></tr>"
        )
    return "<h2>Ablations on the same scenes</h2><table>" + "".join(rows) + "</table>"


def _peer_table(summary: dict[str, Any]) -> str:
    """Each peer against our planner on the same scenes: outcomes, and on the scenes both
    verified the medians (ours / the peer's) and how often the peer did better."""
    a = summary.get("against_ours") or {}
    if not a:
        return ""
    head = (
        "peer",
        "against",
        "scenes",
        "both verify",
        "only ours",
        "only the peer",
        "neither",
        "planning p50 [ms] ours / peer",
        "flight p50 [s] ours / peer",
        "clearance p50 [m] ours / peer",
        "peer faster / shorter / clearer",
    )
    rows = ["<tr>" + "".join(f"<th>{_e(h)}</th>" for h in head) + "</tr>"]
    for name, c in a.items():
        pm, fl, cl = c["planning_ms_p50"], c["flight_s_p50"], c["min_clearance_m_p50"]
        cells = [
            name,
            c["against"],
            c["scenes"],
            c["both_ok"],
            c["only_ours_ok"],
            c["only_peer_ok"],
            c["both_failed"],
            f"{_num(pm[0], '{:.0f}')} / {_num(pm[1], '{:.0f}')}",
            f"{_num(fl[0], '{:.2f}')} / {_num(fl[1], '{:.2f}')}",
            f"{_num(cl[0], '{:.3f}')} / {_num(cl[1], '{:.3f}')}",
            f"{c['peer_planned_faster']} / {c['peer_flew_shorter']} / "
            f"{c['peer_kept_more_clearance']} of {c['both_ok']}",
        ]
        rows.append("<tr>" + "".join(f"<td>{_e(x)}</td>" for x in cells) + "</tr>")
    return (
        "<h2>Peers against our planner on the same scenes</h2>"
        "<p class='note'>The figures on the scenes both verified. A peer is checked by the same "
        "verifier but for the checks of our planner's method (docs/suite.md, Peer).</p>"
        "<table>" + "".join(rows) + "</table>"
    )


def _failures_table(records: list[dict[str, Any]], limit: int = 300) -> str:
    bad = [r for r in records if r["failure"]]
    if not bad:
        return "<p>Every plan verified.</p>"
    rows = [
        "<tr><th class='l'>scene</th><th class='l'>configuration</th>"
        "<th class='l'>stage: cause</th>"
        "<th class='l'>reason</th></tr>"
    ]
    for r in bad[:limit]:
        f = r["failure"]
        rows.append(
            f"<tr><td class='l'><a href='{_e(r['file'])}'>{_e(r['scene'])}</a></td>"
            f"<td class='l'>{_e(r['configuration'])}</td>"
            f"<td class='l'>{_e(f['stage'] + ': ' + f['cause'])}</td>"
            f"<td class='l'>{_e(f['reason'])}</td></tr>"
        )
    more = (
        f"<p class='note'>and {len(bad) - limit} more (results.json has them all)</p>"
        if len(bad) > limit
        else ""
    )
    return "<table>" + "".join(rows) + "</table>" + more


def report_html(content: dict[str, Any]) -> str:
    """The page, from the content of ``results.json``."""
    summary, records, m, run, suite = (
        content[k] for k in ("summary", "records", "machine", "run", "suite")
    )
    by_conf = _by_conf(records)
    fails: dict[str, int] = {}
    for name, f in summary["configurations"].items():
        for cause, c in f["failures_by_cause"].items():
            fails[cause if len(summary["configurations"]) == 1 else f"{name}: {cause}"] = c
    where = (
        f"{run['workers']} local Dask workers"
        if run.get("workers")
        else (f"the Dask cluster at {run['scheduler']}" if run.get("scheduler") else "one process")
    )
    densities = [r.get("density") for r in records if r.get("density") is not None]
    example = next(
        (r["file"] for r in records if r["failure"]),
        records[0]["file"] if records else "scenes/...",
    )
    files = (
        " and " + str(len(suite["scene_files"])) + " scene file(s)" if suite["scene_files"] else ""
    )
    parts = [
        "<!doctype html><html lang='en'><head><meta charset='utf-8'>"
        "<title>aerial-pnp suite</title>",
        f"<style>{_CSS}</style></head><body>",
        f"<h1>Scene suite: {suite['n']} generated scene(s) (seed {suite['seed']}){files}</h1>",
        f"<p class='note'>{len(records)} records, {len(summary['configurations'])} "
        "configuration(s); this run "
        f"planned {run['computed']} and reused {run['reused']} from the journal in "
        f"{run['wall_s']:.1f} s on {_e(where)}; "
        f"{m['cpus']} cores, load average {m['load_average_start'][0]:.2f} at the start and "
        f"{m['load_average_end'][0]:.2f} at the end (other work shares the machine); planner "
        f"{_e(content['identity']['planner'])}, Python {_e(m['python'])}. Success means the "
        "independent "
        "verifier passed the plan. Planning times are wall-clock per plan, verification "
        "included.</p>",
        "<h2>Summary</h2>",
        _summary_table(summary),
        _against_table(summary),
        _peer_table(summary),
        "<h2>Against clutter density</h2>" if densities else "",
        "<div class='charts'>" + "".join(_density_charts(summary, by_conf)) + "</div>",
        "<h2>Failures by stage and cause</h2>",
        _hbar("Failures (stage: cause)", sorted(fails.items(), key=lambda kv: -kv[1]))
        or "<p>None.</p>",
        "<h2>Distributions</h2><div class='charts'>" + "".join(_histograms(by_conf)) + "</div>",
        "<h2>Every failure</h2>",
        _failures_table(records),
        "<p class='note'>Each scene is an ordinary scene file beside this page: "
        "<code>aerial-pnp studio "
        f"{_e(example)}</code> opens it in the studio, <code>aerial-pnp plan {_e(example)}</code> "
        "plans it again "
        "(a record's <code>params</code> are its sweep overrides).</p>",
        "</body></html>\n",
    ]
    return "".join(parts)


def write_report(folder: Path, content: dict[str, Any]) -> Path:
    path = Path(folder) / "report.html"
    atomic_write_text(path, report_html(content))
    return path
