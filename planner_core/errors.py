"""Typed failures. Every failure names the stage that raised it and the cause, in words.

``SceneError`` is bad input and ``OutputError`` an output path that cannot be written (exit code 2
on the command line); ``PlanningError`` is a valid scene the planner could not solve (exit code 3).
None should ever escape as a traceback.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Iterable, Sequence


class AerialPnPError(Exception):
    """Base class of every error this package raises on purpose."""


class SceneError(AerialPnPError):
    """A scene (or parameter) file that does not validate.

    ``source`` is the file name (or ``"<scene>"``), ``location`` the field path such as
    ``tasks[1].position``, ``problem`` what is wrong with it.
    """

    def __init__(self, source: str, location: str, problem: str):
        self.source, self.location, self.problem = source, location, problem
        where = f"{source}: {location}: " if location else f"{source}: "
        super().__init__(where + problem)


class FieldProblem(ValueError):
    """Raised inside a model validator that knows the field path of the problem; the loader turns
    it into a ``SceneError`` at that path (pydantic alone would name the whole model)."""

    def __init__(self, location: str, problem: str):
        self.location, self.problem = location, problem
        super().__init__(f"{location}: {problem}")


class OutputError(AerialPnPError):
    """An output path the command may not write (a folder, a missing folder, the input file, ...):
    refused before any work, exit code 2 on the command line like bad input.

    ``option`` is the command-line option (``--out``), ``path`` the path as given, ``problem``
    what is wrong with it."""

    def __init__(self, option: str, path: str, problem: str):
        self.option, self.path, self.problem = option, path, problem
        super().__init__(f"{option} {path}: {problem}")


# The exit codes of every command (the CLI, the studio's commands, the demos, the screenshot):
# done; invalid input (the message names the file, the field and the problem); planned but failed.
EXIT_OK, EXIT_INVALID, EXIT_FAILED = 0, 2, 3

# Stage names, written once: the plan file, the studio and the tests use these strings.
STAGES = (
    "scene",
    "workspace",
    "grasp",
    "grid",
    "path",
    "corridor",
    "base_trajectory",
    "ee_trajectory",
    "collision",
    "samples",
    "verify",
)


@dataclass(frozen=True)
class Failure:
    """A planning failure as data: ``stage`` (one of ``STAGES``), ``reason`` in words, and the
    offending object where one is known (an obstacle name, a task index, a point [m])."""

    stage: str
    reason: str
    obstacle: str | None = None
    task: int | None = None
    point: tuple[float, float, float] | None = None
    details: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"stage": self.stage, "reason": self.reason}
        if self.obstacle is not None:
            d["obstacle"] = self.obstacle
        if self.task is not None:
            d["task"] = self.task
        if self.point is not None:
            d["point"] = [float(x) for x in self.point]
        if self.details:
            d["details"] = self.details
        return d


@dataclass(frozen=True)
class Margin:
    """A clearance [m] and what it is made of, so that a message can say why it is not the
    robot's radius: ``parts`` are ``(what, metres)`` and sum to ``total``, e.g. the sphere
    ``r_S`` 0.5 m + half the diagonal of the corridor's face-point lattice 0.0354 m + the
    corridor's overlap radius 0.05 m. ``float(margin)`` is the total."""

    parts: tuple[tuple[str, float], ...]

    @classmethod
    def of(cls, value: "float | Margin", what: str = "the robot radius") -> "Margin":
        """``value`` itself when a ``Margin``, else a one-part margin named ``what``."""
        return value if isinstance(value, Margin) else cls(((what, float(value)),))

    @property
    def total(self) -> float:
        return math.fsum(v for _, v in self.parts)

    def __float__(self) -> float:
        return self.total

    def describe(self) -> str:
        """In words: ``the robot radius 0.300 m`` for one part, ``the clearance of 0.621 m the
        path keeps (r_S 0.500 m + ... 0.050 m)`` for several."""
        if len(self.parts) == 1:
            what, v = self.parts[0]
            return f"{what} {v:.3f} m"
        return (
            f"the clearance of {self.total:.3f} m the path keeps ("
            + " + ".join(f"{what} {v:.3f} m" for what, v in self.parts)
            + ")"
        )


def point_words(p: Iterable[float], digits: int = 2) -> str:
    """A point [m] (a sequence or an array) for a message: ``[0.50, -1.20, 1.00]`` (``digits``
    decimals)."""
    return "[" + ", ".join(f"{float(x):.{digits}f}" for x in p) + "]"


def names_list(names: Sequence[str], shown: int = 6) -> str:
    """Obstacle names for a message: ``"a", "b" and 3 more``."""
    quoted = ", ".join(f'"{n}"' for n in names[:shown])
    return quoted + (f" and {len(names) - shown} more" if len(names) > shown else "")


class PlanningError(AerialPnPError):
    """Raised inside the pipeline; ``plan()`` turns it into a failed ``Plan`` carrying
    ``failure``."""

    def __init__(self, stage: str, reason: str, **kw: Any):
        assert stage in STAGES, stage
        self.failure = Failure(stage=stage, reason=reason, **kw)
        super().__init__(f"{stage}: {reason}")
