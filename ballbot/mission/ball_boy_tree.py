"""The ball boy's behaviour tree (py_trees): safety first, then the match's needs, then waiting.

Ticked at the task's rate from the stack's loop (``BallBoyDriver.on_tick``). The root is a
selector without memory: every tick it runs the first branch whose condition holds, so a
higher branch (a lost fix, play restarting with the car on the court) preempts whatever a
lower one was doing, and the lower one's leg is stopped (``terminate``)::

    ball_boy (selector)
    ├── safety (sequence): trouble? -> hold still (and relocalize in place)
    ├── clear court (sequence): play live and the car on the court? -> leave by the shortest way
    ├── deliver (sequence): balls aboard and the trip done? -> drive to the delivery pose, eject
    ├── fetch (sequence): the point over and a dead ball known? -> fetch it (retry, give up)
    ├── search (sequence): the point over, nothing known, not yet searched? -> tour viewpoints
    └── wait (sequence): re-park -> scan the court with the mount

The behaviours are thin: each asks the driver (``BallBoyDriver``, the ``Mission`` protocol
below) to do the work, so the work is tested without a tree and the tree without a robot.
"""

from __future__ import annotations

from typing import Protocol

import py_trees
from py_trees.common import Status


class Mission(Protocol):
    """What the tree's behaviours ask of the ball boy; each ``*_step`` returns a Status."""

    def trouble(self) -> str | None:
        """Why the car must hold still now (None: no trouble)."""
        ...

    def hold_step(self) -> Status:
        """Stand still and relocalize in place."""
        ...

    def must_clear_court(self) -> bool:
        """Whether play is live with the car's footprint on the court."""
        ...

    def clear_step(self) -> Status:
        """Drive off the court by the shortest safe way."""
        ...

    def should_deliver(self) -> bool:
        """Whether the balls aboard are to be delivered now."""
        ...

    def deliver_step(self) -> Status:
        """Drive to the delivery pose and eject the balls, one per request."""
        ...

    def can_fetch(self) -> bool:
        """Whether the point is over and a dead ball is known that no player stands over."""
        ...

    def fetch_step(self) -> Status:
        """Drive into the target ball, confirm the pickup, retry or give up."""
        ...

    def should_search(self) -> bool:
        """Whether to tour the viewpoints: the point over, nothing known, not yet searched."""
        ...

    def search_step(self) -> Status:
        """Drive to the next viewpoint and scan there."""
        ...

    def park_step(self) -> Status:
        """Drive back to the parking spot (SUCCESS once there)."""
        ...

    def scan_step(self) -> Status:
        """Parked: sweep the court with the mount (always RUNNING)."""
        ...

    def stop_leg(self, why: str, owner: str | None = None) -> None:
        """Stop the drive under way (only ``owner``'s leg, if given)."""
        ...


class Check(py_trees.behaviour.Behaviour):
    """A condition: SUCCESS while ``test()`` holds, else FAILURE."""

    def __init__(self, name: str, test) -> None:
        super().__init__(name)
        self._test = test

    def update(self) -> Status:
        """Ask the condition."""
        return Status.SUCCESS if self._test() else Status.FAILURE


class Act(py_trees.behaviour.Behaviour):
    """An action: ``step()`` each tick; its drive stopped when preempted or done."""

    def __init__(self, name: str, step, mission: Mission) -> None:
        super().__init__(name)
        self._step, self._mission = step, mission

    def update(self) -> Status:
        """One step of the action."""
        return self._step()

    def terminate(self, new_status: Status) -> None:
        """Preempted (INVALID) or done: stop the leg it drove."""
        if new_status is Status.INVALID:
            self._mission.stop_leg(f"{self.name} preempted", owner=self.name)


def _branch(name: str, mission: Mission, test, step) -> py_trees.composites.Sequence:
    return py_trees.composites.Sequence(
        name,
        memory=False,
        children=[Check(f"{name}?", test), Act(name, step, mission)],
    )


def build_tree(mission: Mission) -> py_trees.trees.BehaviourTree:
    """The ball boy's tree over ``mission``."""
    wait = py_trees.composites.Sequence(
        "wait",
        memory=False,
        children=[
            Act("re-park", mission.park_step, mission),
            Act("scan", mission.scan_step, mission),
        ],
    )
    root = py_trees.composites.Selector(
        "ball_boy",
        memory=False,
        children=[
            _branch("safety", mission, lambda: mission.trouble() is not None, mission.hold_step),
            _branch("clear court", mission, mission.must_clear_court, mission.clear_step),
            _branch("deliver", mission, mission.should_deliver, mission.deliver_step),
            _branch("fetch", mission, mission.can_fetch, mission.fetch_step),
            _branch("search", mission, mission.should_search, mission.search_step),
            wait,
        ],
    )
    return py_trees.trees.BehaviourTree(root)


def active_branch(tree: py_trees.trees.BehaviourTree) -> str:
    """The name of the top-level branch that ran last tick ("" before the first)."""
    for child in tree.root.children:
        if child.status in (Status.RUNNING, Status.SUCCESS):
            return child.name
    return ""


def drawing(tree: py_trees.trees.BehaviourTree) -> str:
    """The tree as text (docs/ball_boy.md draws it from this)."""
    return py_trees.display.unicode_tree(tree.root)
