"""``aerial-pnp suite``: plan many scenes, verify each, and report how often, how fast and how well.

The work is a list of items, one per scene and configuration (an ablation, a parameter sweep
point); each item becomes one record (``plan_record``, a pure function of the item but for its
``timing``), on this process or on Dask workers: the item carries the scene itself, not a path,
so any worker that has this package can plan it. Records go to the journal as they arrive
(``suite_journal``), so a rerun with the same ``--out`` plans only what is missing; at the end
``results.json`` and ``report.html`` are written from the journal.

A record is keyed by the SHA-256 of what decides it (the scene's id and the scene as planned,
overrides applied; the ablation; the planner's version): a record is reused only for exactly that
work.
"""

from __future__ import annotations

import itertools
import logging
import math
import os
import platform
import signal
import socket
import threading
import time
import uuid
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from types import FrameType
from typing import TYPE_CHECKING, Any, Callable, Iterable, Iterator, TypedDict

from . import __version__
from .errors import SceneError
from .output import Terminated
from .params import Params
from .scene import load_scene, parse_scene, save_scene, scene_to_dict
from .scenegen import GENERATOR, ROOM_WIDTH_LIMITS, generate_scene
from .suite_journal import Journal, SuiteError, check_results_file, checksum, write_results

if TYPE_CHECKING:
    from distributed import LocalCluster

    from .errors import Failure
    from .plan import Plan

log = logging.getLogger(__name__)


class PlanSwitches(TypedDict, total=False):
    """Keyword arguments of ``pipeline.plan`` that an ablation sets."""

    avoidance: bool
    base_helps: bool


ABLATIONS: dict[str, PlanSwitches] = {
    "avoidance": {"avoidance": False},
    "base-helps": {"base_helps": False},
}
"""What ``--ablate NAME`` switches off: keyword arguments of ``pipeline.plan``."""
NO_SWITCH = {
    "shape-model": "the planner has no switch for its near-task shape model (rotor disk plus shape "
    "polyhedron instead of the flying sphere): neither pipeline.plan nor Params offers one, so it "
    "cannot be ablated without changing the planner"
}
MAX_SCENES = 100_000
MAX_RECORDS = 1_000_000
STATS_DIGITS = 6
RECORD_FORMAT = "aerial-pnp/suite-record@1"
"""The fields of a record: a change to them is another suite (the journal's identity)."""


@dataclass(frozen=True)
class Configuration:
    """One way of planning every scene: ``ablation`` (None: the full planner) and parameter
    overrides ``params`` (a sweep point); ``planner`` "ours" or a peer (``ompl:rrtconnect``,
    ``ompl:bitstar``: ``peer_ompl``), which plans with the full problem, never an ablation."""

    ablation: str | None = None
    params: tuple[tuple[str, Any], ...] = ()
    planner: str = "ours"

    @property
    def name(self) -> str:
        head = self.planner if self.planner != "ours" else "full"
        head = head if self.ablation is None else f"no-{self.ablation}"
        return head + "".join(f" {k}={v}" for k, v in self.params)


@dataclass
class SuiteOptions:
    """What ``aerial-pnp suite`` was asked (see its ``--help``)."""

    out: Path
    n: int = 0
    seed: int = 0
    scenes: tuple[str, ...] = ()
    ablate: tuple[str, ...] = ()
    sweeps: tuple[tuple[str, tuple[Any, ...]], ...] = ()
    workers: int | None = None
    scheduler: str | None = None
    density: float | None = None
    room: float | None = None
    max_tasks: int = 4
    progress: bool = True
    peers: tuple[str, ...] = ()
    peer_budget_s: float = 10.0


@dataclass
class SuiteOutcome:
    results: Path
    report: Path
    summary: dict[str, Any]
    computed: int
    reused: int
    wall_s: float
    notes: list[str] = field(default_factory=list)
    errors: list[str] = field(default_factory=list)


# --------------------------------------------------------------------------- options
def parse_ablations(text: str) -> tuple[str, ...]:
    """``avoidance,base-helps`` -> the names, checked (``SuiteError`` naming the bad one)."""
    names = [t.strip() for t in text.split(",") if t.strip()]
    if not names:
        raise SuiteError(
            "--ablate", "give one or more of " + ", ".join(list(ABLATIONS) + list(NO_SWITCH))
        )
    for name in names:
        if name in NO_SWITCH:
            raise SuiteError("--ablate", f"{name}: {NO_SWITCH[name]}")
        if name not in ABLATIONS:
            raise SuiteError(
                "--ablate", f"{name!r} is not an ablation; choose from {', '.join(ABLATIONS)}"
            )
    if len(set(names)) != len(names):
        raise SuiteError("--ablate", f"{text!r} names an ablation twice")
    return tuple(names)


def parse_sweep(text: str) -> tuple[str, tuple[Any, ...]]:
    """``r_S=0.4,0.5`` -> ``("r_S", (0.4, 0.5))``, each value of the parameter's type and within its
    range (``Params``); ``SuiteError`` naming the problem otherwise."""
    name, eq, values = text.partition("=")
    name = name.strip()
    if not eq or not name or not values.strip():
        raise SuiteError(
            "--sweep",
            f"{text!r}: write NAME=VALUE,VALUE,... (a parameter of planner_core/params.py)",
        )
    fields = Params.model_fields
    if name not in fields:
        raise SuiteError(
            "--sweep",
            f"{name!r} is not a planner parameter; see docs/scene-format.md (e.g. "
            "r_S, base_v_max, alpha)",
        )
    kind = fields[name].annotation
    out: list[Any] = []
    for raw in (v.strip() for v in values.split(",")):
        try:
            value: Any = int(raw) if kind is int else float(raw) if kind is float else raw
        except ValueError:
            raise SuiteError(
                "--sweep", f"{name}={raw!r}: not {'an integer' if kind is int else 'a number'}"
            ) from None
        if isinstance(value, float) and not math.isfinite(value):
            raise SuiteError("--sweep", f"{name}={raw}: not a finite number")
        try:
            Params(**{name: value})
        except Exception as e:  # pydantic's ValidationError or the model's own FieldProblem
            raise SuiteError("--sweep", f"{name}={raw}: {_validation_words(e)}") from None
        if value in out:
            raise SuiteError("--sweep", f"{name} lists {raw} twice")
        out.append(value)
    return name, tuple(out)


def _validation_words(e: Exception) -> str:
    errors = getattr(e, "errors", None)
    if callable(errors):
        err = errors()[0]
        ctx = (err.get("ctx") or {}).get("error")
        return str(getattr(ctx, "problem", None) or err.get("msg", e))
    return str(getattr(e, "problem", e))


def parse_peers(text: str) -> tuple[str, ...]:
    """``ompl``, ``ompl:rrtconnect,ompl:bitstar`` -> the peers' names (``ompl`` alone is
    ``ompl:rrtconnect``), checked (``SuiteError`` naming the bad one)."""
    from .peer_ompl import PEERS

    names = [t.strip() for t in text.split(",") if t.strip()]
    choices = ", ".join(["ompl"] + [f"ompl:{p}" for p in PEERS])
    if not names:
        raise SuiteError("--peer", f"give one or more of {choices}")
    out = []
    for name in names:
        full = f"ompl:{PEERS[0]}" if name == "ompl" else name
        if not full.startswith("ompl:") or full[5:] not in PEERS:
            raise SuiteError("--peer", f"{name!r} is not a peer; choose from {choices}")
        if full in out:
            raise SuiteError("--peer", f"{text!r} names {full} twice")
        out.append(full)
    return tuple(out)


def configurations(
    ablate: Iterable[str],
    sweeps: Iterable[tuple[str, tuple[Any, ...]]],
    peers: Iterable[str] = (),
) -> list[Configuration]:
    """The full planner, each ablation and each peer, at every point of the sweeps' cartesian
    product; each point validated as a whole (``Params``: ``base_a_max`` below ``gravity`` and
    the like)."""
    sweeps = list(sweeps)
    names = [n for n, _ in sweeps]
    if len(set(names)) != len(names):
        raise SuiteError(
            "--sweep", "a parameter is swept twice; give all its values in one --sweep"
        )
    points = [tuple(zip(names, combo)) for combo in itertools.product(*(v for _, v in sweeps))] or [
        ()
    ]
    for point in points:
        try:
            Params(**dict(point))
        except Exception as e:
            raise SuiteError(
                "--sweep", " ".join(f"{k}={v}" for k, v in point) + f": {_validation_words(e)}"
            ) from None
    peers = tuple(peers)
    return [
        c
        for point in points
        for c in [Configuration(ab, point) for ab in (None, *ablate)]
        + [Configuration(None, point, peer) for peer in peers]
    ]


# --------------------------------------------------------------------------- the work
def identity(opts: SuiteOptions) -> dict[str, Any]:
    """What makes two runs the same suite (the journal's header): N, the ablations, the sweeps and
    the scene files may change between runs (records are keyed by their content), these may not."""
    return {
        "record": RECORD_FORMAT,
        "generator": GENERATOR,
        "seed": opts.seed,
        "density": opts.density,
        "room_m": opts.room,
        "max_tasks": opts.max_tasks,
        "planner": __version__,
    }


def _scenes(opts: SuiteOptions) -> list[dict[str, Any]]:
    """Every scene of the suite, generated or read, as ``{"id", "scene", "meta", "source",
    "file"}``; a file that does not validate stops everything (``SceneError``) before any
    planning."""
    from .bundled import resolve_scene

    out: list[dict[str, Any]] = []
    for i in range(opts.n):
        g = generate_scene(
            opts.seed, i, density=opts.density, room=opts.room, max_tasks=opts.max_tasks
        )
        out.append({"id": f"gen-{i:05d}", "scene": g.scene, "meta": g.meta, "source": "generated"})
    taken = {s["id"] for s in out}
    for arg in opts.scenes:
        path = resolve_scene(arg)
        scene = load_scene(path)
        stem = "file-" + "".join(c if c.isalnum() or c in "-_" else "_" for c in Path(path).stem)
        sid, k = stem, 2
        while sid in taken:
            sid, k = f"{stem}-{k}", k + 1
        taken.add(sid)
        counts = {"tasks": len(scene.tasks), "obstacles": len(scene.obstacles)}
        out.append(
            {
                "id": sid,
                "scene": scene,
                "source": str(path),
                "meta": {"generator": None, "density": None, "counts": counts},
            }
        )
    for s in out:  # a scene file given stays where it is (its mesh files may lie beside it)
        s["file"] = (
            f"scenes/{s['id']}.json"
            if s["source"] == "generated"
            else str(Path(s["source"]).resolve())
        )
    return out


def work_items(
    scenes: list[dict[str, Any]], configs: list[Configuration], peer_budget_s: float = 10.0
) -> list[dict[str, Any]]:
    """One item per scene and configuration, in that order; each scene validated with each
    configuration's overrides before any work (a sweep value a scene cannot take is bad input).
    A peer's key holds its name, OMPL's version and its time budget [s] too (ours stay as they
    were: a journal of ours is resumed as it is)."""
    items: list[dict[str, Any]] = []
    for s in scenes:
        base = scene_to_dict(s["scene"])
        for c in configs:
            d = dict(base, params={**base.get("params", {}), **dict(c.params)})
            try:
                parse_scene(d, s["id"])
            except SceneError as e:
                where = " ".join(f"{k}={v}" for k, v in c.params) or "the scene"
                raise SuiteError(
                    f"--sweep {where}", f"{s['id']}: {e.location}: {e.problem}"
                ) from None
            what = {"id": s["id"], "scene": d, "ablation": c.ablation, "planner": __version__}
            if c.planner != "ours":
                what |= {"peer": c.planner, "ompl": _ompl_version(), "budget_s": peer_budget_s}
            key = checksum(what)[:24]
            items.append(
                {
                    "key": key,
                    "scene_id": s["id"],
                    "file": s["file"],
                    "source": s["source"],
                    "meta": s["meta"],
                    "configuration": c.name,
                    "ablation": c.ablation,
                    "params": dict(c.params),
                    "scene": d,
                    "planner": c.planner,
                    "peer_budget_s": peer_budget_s,
                }
            )
    if len(items) > MAX_RECORDS:
        raise SuiteError(
            "--n",
            f"{len(items):,} records ({len(scenes):,} scenes x {len(configs)} configurations) are "
            f"beyond the limit of {MAX_RECORDS:,}",
        )
    return items


def _ompl_version() -> str | None:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("ompl")
    except PackageNotFoundError:
        return None


_WARM = False


def _warm() -> str:
    """Once per process, before any record is timed: the compiled kernels and one small plan (the
    revised workspace, the solvers' first set-up, the lazy imports), so that the first record of a
    worker is timed like the others. Returns the planner's version (a cluster is checked for it)."""
    global _WARM
    if not _WARM:
        from .pipeline import plan, warm_up

        warm_up()
        plan(generate_scene(0, 0, density=0.0, room=4.0, max_tasks=1).scene)
        _WARM = True
    return __version__


def plan_record(item: dict[str, Any]) -> dict[str, Any]:
    """Plan one item (``pipeline.plan`` verifies the plan) and return its record: everything but
    ``timing`` is a function of the item alone."""
    from .pipeline import plan

    _warm()
    scene = parse_scene(item["scene"], item["scene_id"])
    if item.get("planner", "ours") != "ours":
        from .peer_ompl import peer_record

        return peer_record(item, scene)
    p = plan(scene, **ABLATIONS.get(item["ablation"] or "", {}))
    return record_of(item, p)


def _r(x: Any, digits: int = STATS_DIGITS) -> Any:
    return None if x is None else round(float(x), digits)


def record_of(item: dict[str, Any], p: Plan) -> dict[str, Any]:
    """The record of plan ``p`` of ``item`` (JSON-ready; SI units: s, m; ms in ``timing``)."""
    q = p.quality or {}
    v: dict[str, Any] = p.verification or {}
    f = p.failure
    mans = p.manipulations
    helped = sum(str(m.base_choice.get("reason", "")).startswith("base helps") for m in mans)
    return {
        "key": item["key"],
        "scene": item["scene_id"],
        "file": item["file"],
        "source": item["source"],
        "density": item["meta"].get("density"),
        "counts": item["meta"].get("counts"),
        "planner": "ours",
        "configuration": item["configuration"],
        "ablation": item["ablation"],
        "params": item["params"],
        "status": p.status,
        "failure": None
        if f is None
        else {
            "stage": f.stage,
            "cause": failure_cause(f),
            "reason": f.reason[:400],
            "task": f.task,
            "obstacle": f.obstacle,
        },
        "flight_s": _r(q.get("flight_s")),
        "bound_s": _r(q.get("bound_s")),
        "bound_ratio": _r(q.get("bound_ratio")),
        "duration_s": _r(q.get("duration_s")),
        "min_clearance_m": _r(v.get("min_clearance_m")),
        "min_clearance_by_phase": {
            k: _r(c) for k, c in (v.get("min_clearance_by_phase") or {}).items()
        },
        "verified": None if not v else bool(v.get("ok")),
        "failed_checks": sorted(k for k, c in (v.get("checks") or {}).items() if not c.get("ok")),
        "collision_iterations": int(sum(m.collision_iterations for m in mans)),
        "collision_iterations_by_task": [int(m.collision_iterations) for m in mans],
        "colliding_tasks": sum(m.collision_free is False for m in mans),
        "collision_length_m": _r(sum(m.collision_length_m for m in mans)),
        "base_helped_tasks": int(helped),
        "timing": {
            "planning_ms": _r(p.timings_ms.get("total"), 3),
            "stages_ms": {k: _r(t, 3) for k, t in p.timings_ms.items() if k != "total"},
            "worker": f"{socket.gethostname()}:{os.getpid()}",
            "run": RUN_ID,
        },
    }


RUN_ID = uuid.uuid4().hex[:12]
"""This process's run: a record's ``timing.run`` says which run computed it."""

_CAUSES = {
    "grasp": (
        ("outside the room", "base outside the room"),
        ("inside obstacle", "base inside an obstacle"),
        ("no way to", "no clear approach"),
        ("way(s) to", "no other approach"),
    ),
    "path": (
        ("walls, floor or ceiling", "rest too near a wall"),
        ("is enclosed", "enclosed: no path"),
        ("diagonal gaps", "only diagonal gaps"),
        ("outside the room", "waypoint outside the room"),
        ("inside obstacle", "waypoint inside an obstacle"),
        ("closer than", "waypoint too near an obstacle"),
        ("grid cell", "waypoint in an occupied cell"),
    ),
    "corridor": (
        ("too thin", "corridor too thin"),
        ("too narrow", "corridor overlap too narrow"),
        ("no wider than", "room too narrow"),
    ),
    "base_trajectory": (
        ("would last", "plan too long"),
        ("no moving stage", "no stage to turn the yaw"),
        ("infeasible because of", "base QP infeasible"),
    ),
    "ee_trajectory": (("infeasible because of", "EE QP infeasible"),),
    "collision": (
        ("at the grasp pose itself", "shape meets an obstacle at the grasp"),
        ("collision-loop iterations", "arm collides after the loop"),
    ),
}


def failure_cause(f: Failure) -> str:
    """A short cause category of failure ``f`` within its stage, for the histogram."""
    if f.details.get("internal"):
        return "internal error"
    if f.stage == "verify":
        return "verifier: " + "+".join(f.details.get("failed_checks") or ["?"])
    if f.stage == "ee_trajectory" and f.details.get("family"):
        return f"EE QP infeasible: {f.details['family']}"
    for needle, cause in _CAUSES.get(f.stage, ()):
        if needle in f.reason:
            return cause
    return "other"


# --------------------------------------------------------------------------- running
@contextmanager
def _interrupts_noted() -> Iterator[Callable[[], BaseException | None]]:
    """Within the block, note SIGTERM and SIGINT (and let the handlers already installed act on
    them: ``output.terminate_cleanly``'s raises ``Terminated``, Python's raises
    ``KeyboardInterrupt``). Yields a function returning the exception to raise for a signal that
    arrived, or None. Needed because an exception a handler raises inside compiled code (numba's
    A*) comes out as a ``SystemError``, which ``pipeline.plan`` reports as an internal error of
    its stage: that plan's record must never reach the journal."""
    seen: list[int] = []
    if threading.current_thread() is not threading.main_thread():
        yield lambda: None
        return
    olds: dict[int, Callable[[int, FrameType | None], Any] | int | None] = {
        sig: signal.getsignal(sig) for sig in (signal.SIGTERM, signal.SIGINT)
    }

    def noted(signum: int, frame: FrameType | None) -> None:
        seen.append(signum)
        old = olds[signum]
        if callable(old):
            old(signum, frame)
        elif old == signal.SIG_DFL:  # what the default would have done, now that it is noted
            signal.signal(signum, signal.SIG_DFL)
            os.kill(os.getpid(), signum)

    for sig, old in olds.items():
        if old is not signal.SIG_IGN and old is not None:
            signal.signal(sig, noted)
    try:
        yield (
            lambda: (
                None
                if not seen
                else Terminated(seen[0])
                if seen[0] == signal.SIGTERM
                else KeyboardInterrupt()
            )
        )
    finally:
        for sig, old in olds.items():
            if old is not None:
                signal.signal(sig, old)


def _serial(items: list[dict[str, Any]], on_record: Callable[[dict[str, Any]], None]) -> list[str]:
    _warm()
    with _interrupts_noted() as interrupted:
        for item in items:
            rec = plan_record(item)
            stop = interrupted()
            if stop is not None:  # the handler's exception was lost in the planner: raise it here
                raise stop
            on_record(rec)
    return []


def _reachable(address: str) -> None:
    """Refuse at once (``SuiteError``) a scheduler nobody listens at, rather than wait for a
    timeout."""
    if not address.startswith("tcp://"):
        raise SuiteError("--scheduler", f"{address!r}: give tcp://HOST:PORT")
    host, _, port = address[len("tcp://") :].rpartition(":")
    host = host.strip("[]")
    if not host or not port.isdigit():
        raise SuiteError("--scheduler", f"{address!r}: give tcp://HOST:PORT")
    try:
        socket.create_connection((host, int(port)), timeout=10).close()
    except OSError as e:
        raise SuiteError("--scheduler", f"{address}: cannot connect: {e.strerror or e}") from None


def local_cluster(workers: int) -> LocalCluster:
    """A Dask ``LocalCluster`` of ``workers`` processes (one thread each) bound to 127.0.0.1 only,
    no dashboard; close it (or use it as a context manager)."""
    import dask
    from distributed import LocalCluster

    # The workers' statistical profiler samples the running task's stack every 10 ms: on the
    # planner's deep Python stacks that made each plan about 25 % slower than in one process.
    with dask.config.set({"distributed.worker.profile.enabled": False}):
        return LocalCluster(  # type: ignore[no-untyped-call]  # distributed leaves it unannotated
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            scheduler_port=0,
            dashboard_address="127.0.0.1:0",
            worker_dashboard_address=None,
        )


def _dask(
    items: list[dict[str, Any]],
    on_record: Callable[[dict[str, Any]], None],
    workers: int | None,
    scheduler: str | None,
) -> list[str]:
    """Plan ``items`` on Dask: a local cluster of ``workers`` started and stopped here, or the
    cluster at ``scheduler``. At most a few items per worker thread are in flight (memory stays
    flat for any N); results are handed to ``on_record`` as they finish. Returns the errors of
    items that failed on the cluster (their records are missing: a rerun tries them again)."""
    try:
        from distributed import Client
    except ImportError:
        raise SuiteError(
            "--workers" if scheduler is None else "--scheduler",
            "needs the Python package distributed: pip install 'aerial-pnp-studio[dask]'",
        ) from None
    cluster = None if scheduler is not None else local_cluster(workers or 1)
    try:
        try:
            # distributed leaves Client, nthreads, as_completed and add unannotated
            client = Client(  # type: ignore[no-untyped-call]
                scheduler if cluster is None else cluster, timeout="30s"
            )
        except (OSError, TimeoutError) as e:
            raise SuiteError("--scheduler", f"{scheduler}: {e}") from None
        with client:
            _check_workers(client, scheduler)
            return _stream(client, items, on_record)
    finally:
        if cluster is not None:
            cluster.close()


def _check_workers(client: Any, scheduler: str | None) -> None:
    """A worker joins within 60 s, and every worker imports this package at this version."""
    try:
        client.wait_for_workers(1, timeout=60)
    except TimeoutError:
        raise SuiteError("--scheduler", f"{scheduler}: no worker joined within 60 s") from None
    try:
        versions = client.run(_warm)
    except Exception as e:  # what a worker without this package raises depends on where it fails
        raise SuiteError(
            "--scheduler",
            f"the workers cannot import planner_core ({e}): install this package on every worker",
        ) from None
    wrong = {a: v for a, v in versions.items() if v != __version__}
    if wrong:
        raise SuiteError(
            "--scheduler",
            f"workers run another planner version ({wrong}); this is {__version__}",
        )


def _stream(
    client: Any, items: list[dict[str, Any]], on_record: Callable[[dict[str, Any]], None]
) -> list[str]:
    """Submit ``items`` keeping ``2 threads + 2`` in flight, one more as each finishes; hand each
    result to ``on_record``. The errors of the items that failed, as ``key: Type: message``."""
    from distributed import as_completed

    def submit(item: dict[str, Any]) -> None:
        pending.add(  # type: ignore[no-untyped-call]
            client.submit(plan_record, item, key=f"suite-{item['key']}", pure=False, retries=1)
        )

    threads = max(1, sum(client.nthreads().values()))
    todo = iter(items)
    pending = as_completed()  # type: ignore[no-untyped-call]
    for item in itertools.islice(todo, 2 * threads + 2):
        submit(item)
    errors: list[str] = []
    for fut in pending:
        try:
            on_record(fut.result())
        except Exception as e:  # a worker lost, a bug on the worker: the record stays missing
            errors.append(f"{fut.key}: {type(e).__name__}: {e}")
        finally:
            fut.release()
        nxt = next(todo, None)
        if nxt is not None:
            submit(nxt)
    return errors


def _write_scenes(folder: Path, scenes: list[dict[str, Any]]) -> None:
    """The generated scenes as ordinary scene files (rewritten only when different), for the
    studio."""
    import json

    (folder / "scenes").mkdir(exist_ok=True)
    for s in scenes:
        if s["source"] != "generated":
            continue
        path = folder / s["file"]
        text = json.dumps(scene_to_dict(s["scene"]), indent=2) + "\n"
        try:
            if path.read_text(encoding="utf-8") == text:
                continue
        except OSError:
            pass
        save_scene(s["scene"], path)


def check_out_folder(out: str) -> Path:
    """``--out DIR``: a folder that exists or can be made (its parent exists), and we may write
    in."""
    from .output import check_output_path

    if not out:
        raise SuiteError("--out", "the path is empty")
    path = Path(out)
    if path.exists() and not path.is_dir():
        raise SuiteError(f"--out {out}", "is a file, not a folder")
    if not path.exists():
        if not path.parent.is_dir():
            raise SuiteError(f"--out {out}", f"its parent folder {path.parent} does not exist")
        path.mkdir()
    check_output_path("--out", str(path / "results.json"))  # writable, not a device
    return path


def run_suite(opts: SuiteOptions) -> SuiteOutcome:
    """Everything of ``aerial-pnp suite``: validate, plan what the journal lacks, write the
    files."""
    from .suite_report import write_report
    from .suite_summary import summarise

    _check_options(opts)
    configs = configurations(opts.ablate, opts.sweeps, opts.peers)
    scenes = _scenes(opts)
    items = work_items(scenes, configs, opts.peer_budget_s)
    folder = check_out_folder(str(opts.out))
    ident = identity(opts)
    t0, load0 = time.perf_counter(), os.getloadavg()
    # a foreign results.json: refused before the journal is made
    check_results_file(folder, ident, move=False)
    done = _plan_missing(opts, folder, ident, scenes, items)
    wall = time.perf_counter() - t0
    summary = summarise(done.records, configs)
    run = {
        "wall_s": round(wall, 3),
        "computed": done.computed,
        "reused": done.reused,
        "missing": len(items) - len(done.records),
        "workers": opts.workers,
        "scheduler": opts.scheduler,
        "run": RUN_ID,
        "errors": done.errors[:50],
    }
    content = {
        "identity": ident,
        "suite": _suite_options(opts, configs),
        "machine": _machine(load0),
        "run": run,
        "summary": summary,
        "records": done.records,
    }
    results = write_results(folder, content)
    report = write_report(folder, content)
    return SuiteOutcome(
        results, report, summary, done.computed, done.reused, wall, done.notes, done.errors
    )


def _check_options(opts: SuiteOptions) -> None:
    """What ``run_suite`` refuses before any work: nothing to plan, a room width out of
    ``ROOM_WIDTH_LIMITS`` [m], a scheduler that cannot be reached."""
    if opts.n == 0 and not opts.scenes:
        raise SuiteError("suite", "nothing to plan: give --n N (generated scenes) or scene files")
    if opts.room is not None and not ROOM_WIDTH_LIMITS[0] <= opts.room <= ROOM_WIDTH_LIMITS[1]:
        raise SuiteError(
            "--room",
            f"{opts.room:g} m is not within {ROOM_WIDTH_LIMITS[0]:g} to {ROOM_WIDTH_LIMITS[1]:g} m",
        )
    if opts.peers:
        from .peer_ompl import PeerUnavailable, ompl_modules

        try:
            ompl_modules()
        except PeerUnavailable as e:
            raise SuiteError("--peer", e.problem) from None
    if not 0.1 <= opts.peer_budget_s <= 3600.0:
        raise SuiteError("--peer-time", f"{opts.peer_budget_s:g} s is not within 0.1 to 3600 s")
    if opts.scheduler is not None:
        _reachable(opts.scheduler)  # before any work, like every other option


@dataclass(frozen=True)
class _Planned:
    """What the journal holds after a run: the records of the items (in their order), how many
    were planned now and how many reused, the errors of the items that failed on the cluster and
    the notes (a journal or results file moved aside)."""

    records: list[dict[str, Any]]
    computed: int
    reused: int
    errors: list[str]
    notes: list[str]


def _plan_missing(
    opts: SuiteOptions,
    folder: Path,
    ident: dict[str, Any],
    scenes: list[dict[str, Any]],
    items: list[dict[str, Any]],
) -> _Planned:
    """Plan the ``items`` the journal in ``folder`` lacks (serially, or on Dask with
    ``--workers``/``--scheduler``), each record journalled as it comes, with a progress bar."""
    from .progress import Progress

    notes: list[str] = []
    with Journal(folder, ident) as journal:
        notes += journal.notes
        note = check_results_file(folder, ident)
        if note:
            notes.append(note)
        for n in notes:
            log.warning("%s", n)
        _write_scenes(folder, scenes)
        todo = [it for it in items if it["key"] not in journal.records]
        reused = len(items) - len(todo)
        log.info(
            "suite: %d records in %s, %d already in its journal, %d to plan",
            len(items),
            folder,
            reused,
            len(todo),
        )
        with Progress(len(items), "suite", enabled=opts.progress) as bar:
            bar.done = reused

            def on_record(rec: dict[str, Any]) -> None:
                journal.append(rec["key"], rec)
                bar.step(f"{rec['scene']} {rec['configuration']}: {rec['status']}")

            if opts.workers is None and opts.scheduler is None:
                errors = _serial(todo, on_record)
            else:
                errors = _dask(todo, on_record, opts.workers, opts.scheduler)
        records = [journal.records[it["key"]] for it in items if it["key"] in journal.records]
    return _Planned(records, len(todo) - len(errors), reused, errors, notes)


def _machine(load0: tuple[float, float, float]) -> dict[str, Any]:
    """The machine a run took place on: CPUs, load averages at the start (``load0``) and end,
    Python, platform and host name."""
    return {
        "cpus": os.cpu_count(),
        "load_average_start": [round(x, 2) for x in load0],
        "load_average_end": [round(x, 2) for x in os.getloadavg()],
        "python": platform.python_version(),
        "platform": platform.platform(),
        "host": socket.gethostname(),
    }


def _suite_options(opts: SuiteOptions, configs: list[Configuration]) -> dict[str, Any]:
    """The options that make the suite (its scenes and configurations), as the results state
    them; with peers, which and their time budget [s] too."""
    peers = {"peers": list(opts.peers), "peer_budget_s": opts.peer_budget_s} if opts.peers else {}
    return {
        "n": opts.n,
        "seed": opts.seed,
        "scene_files": list(opts.scenes),
        "ablate": list(opts.ablate),
        "sweeps": {k: list(v) for k, v in opts.sweeps},
        "configurations": [c.name for c in configs],
        "density": opts.density,
        "room_m": opts.room,
        "max_tasks": opts.max_tasks,
        **peers,
    }
