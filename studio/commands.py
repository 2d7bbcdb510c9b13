"""The studio's subcommands of ``aerial-pnp``: ``studio``, ``screenshot`` and ``demos``
(``register(sub)`` is called by ``studio.cli`` with the argparse subparsers). Exit codes: 0 ok,
2 bad input, 3 plan failed."""

from __future__ import annotations

import signal
import sys
import time

from planner_core.bundled import bundled_scenes_dir, resolve_scene
from planner_core.errors import EXIT_INVALID, EXIT_OK

DEFAULT_SCENE = bundled_scenes_dir() / "aerial_transport.json"


def _err(msg: str) -> None:
    print(f"aerial-pnp studio: {msg}", file=sys.stderr)


def _load(args):
    """``(scene, its file or None, the recorded plan or None)`` of the command's arguments: the
    scene file (default ``DEFAULT_SCENE``), or with ``--plan`` the plan file and its scene.
    ``SceneError`` naming the file when it cannot be read."""
    from planner_core.scene import load_scene

    from .recorded import read_plan

    if getattr(args, "plan", None):
        recorded = read_plan(args.plan)
        return recorded.scene, None, recorded
    path = resolve_scene(args.scene) if args.scene else DEFAULT_SCENE
    return load_scene(path), path, None


def cmd_studio(args) -> int:
    from planner_core.errors import SceneError

    from .app import PortBusyError, StudioServer, warn_if_public

    try:
        scene, path, recorded = _load(args)
    except SceneError as e:
        _err(str(e))
        return EXIT_INVALID
    if not 0 <= args.port <= 65535:
        _err(f"--port {args.port} is not a port number (0 to 65535)")
        return EXIT_INVALID
    if not 1 <= args.planners <= 16:
        _err(f"--planners {args.planners} is not from 1 to 16")
        return EXIT_INVALID
    warn_if_public(args.host)

    def _interrupt(signum, frame):
        raise KeyboardInterrupt

    # Ctrl-C even when started in the background by a shell that ignores SIGINT; SIGTERM alike.
    # Installed before the studio starts and says so: a Ctrl-C right after that line must stop it
    # cleanly (under Python's default handler it would escape as exit 130).
    signal.signal(signal.SIGINT, _interrupt)
    signal.signal(signal.SIGTERM, _interrupt)
    studio = StudioServer(
        scene, path, scenes_dir=args.scenes_dir, recorded=recorded, planners=args.planners
    )
    try:
        try:
            studio.start(args.host, args.port)
        except PortBusyError as e:
            _err(str(e))
            return EXIT_INVALID
        except OSError as e:
            _err(f"cannot serve on {args.host}:{args.port}: {e}")
            return EXIT_INVALID
        shown = path if recorded is None else f"recorded plan {args.plan}"
        print(f"aerial-pnp studio: {shown} on {studio.url} (Ctrl-C stops)", flush=True)
        while True:
            time.sleep(0.5)
    except KeyboardInterrupt:
        print("\naerial-pnp studio: stopping", flush=True)
    finally:
        studio.stop()
    return EXIT_OK


def register(sub) -> None:
    """Add ``studio`` and ``screenshot`` to the ``aerial-pnp`` subparsers ``sub``."""
    from .screenshot import cmd_screenshot

    s = sub.add_parser("studio", help="serve the interactive studio in the browser (viser)")
    what = s.add_mutually_exclusive_group()
    what.add_argument(
        "scene", nargs="?", help="scene file or bundled scene name (default: aerial_transport)"
    )
    what.add_argument(
        "--plan",
        metavar="PLAN.json",
        help="show a plan file (aerial-pnp/plan@1) as it was planned, read-only until you edit "
        "(an edit replans from its scene); not with SCENE",
    )
    s.add_argument(
        "--host",
        default="127.0.0.1",
        help="address to bind (default 127.0.0.1; anything else is reachable from the network)",
    )
    s.add_argument(
        "--port", type=int, default=8080, help="port (default 8080; a busy port is an error)"
    )
    s.add_argument(
        "--planners",
        type=int,
        default=1,
        metavar="N",
        help="planning processes working at once during a drag (default 1; 2 pays only with "
        "cores to spare: on two cores shared with the browser it is slower, docs/performance.md)",
    )
    s.add_argument(
        "--scenes-dir",
        default=None,
        metavar="DIR",
        help="folder of your saved scenes and the autosave (default: $AERIAL_PNP_SCENES, else "
        "the scenes folder in the platform's data folder, ~/.local/share/aerial-pnp on Linux)",
    )
    s.set_defaults(func=cmd_studio)

    sh = sub.add_parser("screenshot", help="capture the studio page in headless Chromium")
    sh.add_argument("scene", help="scene file or bundled scene name")
    sh.add_argument("--out", required=True, help="PNG file to write")
    sh.add_argument(
        "--edit",
        action="append",
        metavar="NAME=x,y,z",
        help="move NAME (an obstacle's name, start, end, or task-N) to x,y,z before the capture; "
        "repeatable",
    )
    sh.add_argument("--time", type=float, default=None, help="time of the plan to show [s]")
    sh.add_argument("--size", default="1280x800", help="page size WIDTHxHEIGHT (default 1280x800)")
    sh.add_argument(
        "--gizmos",
        action="store_true",
        help="show the edit gizmos in the picture (hidden by default)",
    )
    sh.set_defaults(func=cmd_screenshot)

    from .demos import register as register_demos

    register_demos(sub)
