"""The ball boy's drives: one ``goto`` at a time, each made for one goal, and the court's keep-out.

A leg is a ``GotoDriver`` (plan, follow, avoid players, approach a ball) for one goal, named
after the tree branch that started it so that only that branch's end stops it. A leg that
starts with the car off the court plans round the court's lines (``KEEP_OUT``, a polygon in
the shared cost map) so it never crosses the court, whatever the match does on the way; a
fetch, or a leg that starts on the court, plans without it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from py_trees.common import Status

from ballbot.geometry import Court
from ballbot.mission import viewpoints
from ballbot.mission.goto import GotoDriver, GotoParts, Phase
from ballbot.mission.goto_task import GotoTask
from ballbot.planning.costmap import Shape
from ballbot.telemetry import Telemetry

KEEP_OUT = "keep_out/court"  # the court's lines in the cost map, for a leg that keeps off it


@dataclass(slots=True)
class Leg:
    """One drive: a goto made for one goal, and whether it plans round the court."""

    name: str
    goto: GotoDriver
    keep_out: bool
    avoid: tuple[str, ...] = ()  # the other obstacles it put in the cost map


class Legs:
    """The leg under way (at most one) over the goto parts all legs share."""

    def __init__(self, parts: GotoParts, court: Court, telemetry: Telemetry) -> None:
        self.parts, self.court, self.telemetry = parts, court, telemetry
        self.leg: Leg | None = None

    def start(
        self, name: str, task: GotoTask, *, keep_out: bool, avoid: dict[str, Shape] | None = None
    ) -> None:
        """Drop the leg under way and start ``name``'s for ``task``, round ``avoid`` too."""
        self.stop(f"{name} starts")
        costmap = self.parts.planner.costmap
        if keep_out:
            costmap.add(KEEP_OUT, viewpoints.keep_out(self.court))
        for shape_name, shape in (avoid or {}).items():
            costmap.add(shape_name, shape)
        goto = GotoDriver(task, self.parts)
        self.leg = Leg(name=name, goto=goto, keep_out=keep_out, avoid=tuple(avoid or ()))
        goal = task.goal if task.goal is not None else task.ball
        self.telemetry.text(f"ball boy: {name} to {np.round(goal, 2).tolist()}")

    def stop(self, why: str, owner: str | None = None) -> None:
        """Drop the leg (``owner``'s only, if given) and lift the keep-out it planned round."""
        if self.leg is None or (owner is not None and self.leg.name != owner):
            return
        if self.leg.keep_out:
            self.parts.planner.costmap.remove(KEEP_OUT)
        for shape_name in self.leg.avoid:
            self.parts.planner.costmap.remove(shape_name)
        self.telemetry.text(f"ball boy: {self.leg.name} ends ({why})")
        self.leg = None

    def is_(self, name: str) -> bool:
        """Whether ``name``'s leg is under way."""
        return self.leg is not None and self.leg.name == name

    def status(self) -> tuple[Status, str]:
        """The leg's status (SUCCESS: arrived; FAILURE: it gave up, and is dropped) and note."""
        assert self.leg is not None
        goto = self.leg.goto
        if goto.phase is Phase.ARRIVED:
            return Status.SUCCESS, goto.note
        if goto.phase is Phase.FAILED:
            note = goto.note
            self.stop(f"failed: {note}")
            return Status.FAILURE, note
        return Status.RUNNING, goto.note
