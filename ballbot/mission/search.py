"""The ball boy's search: the tour of viewpoints, lap by lap.

A point over, nothing known, and a whole sweep from the parking spot done, the car drives the
tour (``tour.plan``) and looks from each viewpoint; a ball seen ends the look (the fetch
preempts it), and the tour goes on where it stopped. Once every viewpoint has been looked
from since play was last live, the point has been searched.

A point that starts while the car is out on the tour sends it back to the parking spot (the
wait); once the point is over the tour goes on from the viewpoint the car was at or heading
to, for a whole lap round to the one before it, so the new point's balls are looked for
everywhere.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from py_trees.common import Status

from ballbot.mission import viewpoints

if TYPE_CHECKING:
    from ballbot.mission.ball_boy import BallBoyDriver

VIEW_TOLERANCE = (0.5, math.radians(55.0))  # a viewpoint's arrival (the mount turns the rest)
VIEW_SETTLE_S = 0.6  # a viewpoint's pans are each held ``dead_after_s`` and this


class Search:
    """The search branch's state and steps.

    Args:
        boy: the ball boy, for its pose, match model, legs and mount.
        views: the tour, in order (``tour.plan``).
    """

    def __init__(self, boy: BallBoyDriver, views: list[viewpoints.View]) -> None:
        self.boy, self.views = boy, views
        self.lap = list(range(len(views)))  # the viewpoints still to look from, in turn
        self.touring = False  # out on the tour, until its lap is done or a ball taken ends it
        self.searched = False  # the point searched: the lap done, or ended by a ball taken
        self._view_s: float | None = None  # when the look from the lap's viewpoint began
        self._view_pans: tuple[float, ...] = ()  # its pans, from where the car stopped

    def on_point(self) -> None:
        """Play is live: the next search is a whole lap, from where the tour is, if out on it."""
        self.searched = False
        n = len(self.views)
        if not self.touring or not self.lap:
            self.lap = list(range(n))
        elif len(self.lap) < n:
            self.lap = [(self.lap[0] + j) % n for j in range(n)]

    def end(self) -> None:
        """The point's search ends here (its first ball taken): no lap again until the next."""
        self.searched, self.touring = True, False

    def reset(self) -> None:
        """The branch was preempted: the viewpoint's look again, when the tour goes on."""
        self._view_s = None

    def should_search(self) -> bool:
        """The point over, nothing known, a sweep from the parking spot done, not yet searched."""
        boy = self.boy
        if boy.match.live(boy.now_s) or boy.match.known or self.searched:
            return False
        return self.touring or boy.swept()

    def step(self) -> Status:
        """Drive to the lap's next viewpoint and look from it; after the last, searched.

        A viewpoint the car cannot reach is passed over.
        """
        boy = self.boy
        self.touring = True
        if not self.lap:
            self.searched, self.touring, self.lap = True, False, list(range(len(self.views)))
            boy.say("searched every viewpoint")
            return Status.FAILURE
        view = self.views[self.lap[0]]
        if self._view_s is None:
            if not boy.leg_is("search"):
                boy.start_leg("search", boy.pose_task(view.pose, VIEW_TOLERANCE))
                return Status.RUNNING
            status = boy.leg_status()
            if status is Status.RUNNING:
                return status
            boy.stop_leg("at a viewpoint")
            if status is Status.FAILURE:
                self.lap.pop(0)
                return Status.RUNNING
            self._view_s = boy.now_s
            self._view_pans = self._pans_from(view)
        dwell_s = boy.task.dead_after_s + VIEW_SETTLE_S
        if boy.sweep_mount(self._view_s, self._view_pans, dwell_s):
            self._view_s = None
            self.lap.pop(0)
        return Status.RUNNING

    def _pans_from(self, view: viewpoints.View) -> tuple[float, ...]:
        """The view's pans from where the car stopped: the same bearings on the court.

        A viewpoint's heading tolerance is wide (``VIEW_TOLERANCE``: no loop to square up);
        the mount makes up the difference, up to its stops.
        """
        pose = self.boy.pose()
        if pose is None:
            return view.pans_deg
        off_deg = math.degrees(math.remainder(view.pose[2] - float(pose[2]), math.tau))
        return tuple(pan + off_deg for pan in view.pans_deg)
