"""The ball boy's fetch: into the nearest dead ball, confirm the pickup, retry, give up; look round.

One ball at a time, the nearest known dead ball no player stands over. The approach is a goto
leg into the ball (rollers on for its last metre; the goto servos on the ball's sightings
there). Arrived, the car holds still with the rollers running for ``CONFIRM_S`` and looks: a
ball still lying near the target out of the rollers' reach was missed (pushed ahead, or
bounced off), and is tried again from where it now lies, a new approach planned from where the
car stands; after ``BallBoyTask.retries`` more tries it is given up on (and its place with it).
Otherwise its track ended under the pickup: taken (if it was seen from within ``CLOSE_M`` on
the approach: a ball not seen there was not there, and is forgotten; one seen from there
more than ``RETARGET_M`` from where it was thought, a far sighting's error, is approached
again from where the car is). A target seen from within ``JUDGE_M`` where no ball is fetched
(``viewpoints.fetchable``: against the net or the fence, where the car's nose meets them before
its rollers reach the ball) is given up on at once, no pickup tried. With room for more
aboard, the car then looks round (``LOOK_PANS_DEG``) before the trip goes on.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from py_trees.common import Status

import ballbot.transcendental as tm
from ballbot.mission import approach
from ballbot.mission.goto_task import GotoTask
from ballbot.mission.match_phase import KnownBall
from ballbot.telemetry import Level

if TYPE_CHECKING:
    from ballbot.mission.ball_boy import BallBoyDriver

CONFIRM_S = 1.2  # after arriving on a ball: look this long for a ball left behind
MISSED_WITHIN_M = 1.5  # a track this near the target after the approach: the ball was missed
GHOST_M = 0.7  # known balls this near one taken were that ball, placed from afar
RETARGET_M = 0.3  # seen from near this far from where it was thought: the approach is planned again
MAX_RETARGETS = 2  # ... at most this often a try
CLOSE_M = 3.5  # the target must be seen from this near on the approach, or it is not there
JUDGE_M = 2.0  # seen this near (ranging error ~7 cm) against the net or the fence: out of reach
LOOK_PANS_DEG = (75.0, -75.0)  # after a pickup with room for more (ahead was seen on the way)
ON_BALL_M = 1.0  # this near the target the approach steers by the ball (``on_ball``)
LOOK_SETTLE_S = 0.4  # each held ``dead_after_s`` and this (the pan's slew, a first sighting)


class Fetch:
    """The fetch branch's state and steps, over the ball boy's perception, legs and mount."""

    def __init__(self, boy: BallBoyDriver) -> None:
        self.boy = boy
        self.target: KnownBall | None = None
        self.arrived_s: float | None = None  # on the target ball: when
        self.look_s: float | None = None  # after a pickup: when the look round began
        self.attempts = 0  # approaches into a ball, all balls
        self.gave_up = 0  # balls given up on
        self.seen_close = False  # the target seen from near on this approach
        self.retargets = 0  # approaches planned again on this try (the ball seen elsewhere)
        self.planned_m: np.ndarray | None = None  # where the approach's leg was planned to

    def reset(self) -> None:
        """The branch was preempted: start over from the approach when it runs again."""
        self.look_s = self.arrived_s = None

    def can_fetch(self) -> bool:
        """The point over, room aboard, and a ball known that no player stands over."""
        boy = self.boy
        if boy.match.live(boy.now_s) or boy.carrying >= boy.task.max_balls or not boy.mount.looked:
            return False
        if self.look_s is not None:
            return True  # looking round after a pickup, for the trip's next ball
        if self.target is not None and self._known(self.target):
            return True
        return self._choose() is not None

    def on_ball(self) -> bool:
        """In the last ``ON_BALL_M`` of an approach to the target, or confirming its pickup."""
        if self.arrived_s is not None:
            return True
        pose, target = self.boy.pose(), self.target
        if pose is None or target is None or not self.boy.leg_is("fetch"):
            return False
        return float(tm.hypot(*(pose[:2] - target.position_m))) < ON_BALL_M

    def step(self) -> Status:
        """Look round after a pickup; else approach the target, confirm, retry or give up."""
        boy = self.boy
        if self.look_s is not None:
            dwell_s = boy.task.dead_after_s + LOOK_SETTLE_S
            if not boy.sweep_mount(self.look_s, LOOK_PANS_DEG, dwell_s):
                return Status.RUNNING
            self.look_s = None
            boy.point_mount(0.0)
            return Status.SUCCESS
        if self.target is None or not self._known(self.target):
            self.target, self.arrived_s = self._choose(), None
            if self.target is None:
                return Status.FAILURE
        ball = self.target
        if self.arrived_s is None:
            return self._approach(ball)
        if boy.now_s - self.arrived_s < CONFIRM_S:
            return Status.RUNNING  # the leg's goto holds still with the rollers on
        left = self._left_behind(ball)
        if left is not None:
            boy.match.move(ball, left)
            return self._missed(ball, "the ball is still there")
        return self._taken(ball)

    def _approach(self, ball: KnownBall) -> Status:
        boy = self.boy
        if not boy.leg_is("fetch"):
            self.attempts += 1
            self.seen_close, self.retargets = False, 0
            ball.attempts += 1
            boy.say(f"fetching #{ball.ball_id} (try {ball.attempts})")
            self._plan_into(ball)
            return Status.RUNNING
        status = boy.leg_status()
        if status is Status.FAILURE:
            return self._missed(ball, f"the approach failed: {boy.note}")
        if status is Status.SUCCESS:
            if not self.seen_close:  # nothing where it was: taken by someone, or never there
                boy.stop_leg("no ball there")
                boy.match.remove(ball)
                self.target = None
                boy.say(f"#{ball.ball_id} was not there", Level.WARN)
                return Status.FAILURE
            self.arrived_s = boy.now_s
            return Status.RUNNING
        seen = self._seen_close(ball)
        self.seen_close = self.seen_close or seen is not None
        if seen is not None and self._out_of_reach(seen):
            return self._out_of_reach_give_up(ball, seen)
        # against where the leg goes, not the known ball (which follows its sightings); the
        # last ``ON_BALL_M`` is the servo's
        assert self.planned_m is not None
        moved = seen is not None and float(tm.hypot(*(seen - self.planned_m))) > RETARGET_M
        if moved and self.retargets < MAX_RETARGETS and not self.on_ball():
            self.retargets += 1
            boy.match.move(ball, seen)
            boy.say(f"#{ball.ball_id} is at {np.round(seen, 2).tolist()}, seen from near")
            self._plan_into(ball)
        return status

    def _plan_into(self, ball: KnownBall) -> None:
        """Start the fetch leg into ``ball`` where it is now thought to lie."""
        self.planned_m = ball.position_m.copy()
        task = GotoTask(ball=tuple(self.planned_m), cruise_mps=self.boy.task.cruise_mps)
        self.boy.start_leg("fetch", task, keep_out=False)

    def _seen_close(self, ball: KnownBall) -> np.ndarray | None:
        """A track at the target (within ``MISSED_WITHIN_M``), the car within ``CLOSE_M`` of it."""
        pose = self.boy.pose()
        if pose is None or float(tm.hypot(*(pose[:2] - ball.position_m))) > CLOSE_M:
            return None
        near = [
            t.position_m
            for t in self.boy.balls.tracker.targets(self.boy.now_s)
            if float(tm.hypot(*(t.position_m - ball.position_m))) < MISSED_WITHIN_M
        ]
        return min(near, key=lambda xy: float(tm.hypot(*(xy - ball.position_m)))) if near else None

    def _out_of_reach(self, seen: np.ndarray) -> bool:
        """Seen from within ``JUDGE_M`` where no ball is fetched (against the net, the fence)."""
        pose = self.boy.pose()
        near = pose is not None and float(tm.hypot(*(pose[:2] - seen))) < JUDGE_M
        return near and not bool(self.boy.match.fetchable(seen[None])[0])

    def _out_of_reach_give_up(self, ball: KnownBall, seen: np.ndarray) -> Status:
        """Stop short of a ball the rollers cannot reach: no pickup tried, the ball given up."""
        boy = self.boy
        boy.stop_leg("out of the rollers' reach")
        self.attempts, ball.attempts = self.attempts - 1, ball.attempts - 1
        self.gave_up += 1
        boy.match.move(ball, seen)
        boy.match.give_up(ball)
        self.target, self.arrived_s = None, None
        where = np.round(seen, 2).tolist()
        boy.say(f"gave up on #{ball.ball_id}: at {where}, against the net or the fence", Level.WARN)
        return Status.FAILURE

    def _taken(self, ball: KnownBall) -> Status:
        boy = self.boy
        boy.stop_leg("ball taken")
        boy.carrying += 1
        # The point's search ends with its first ball, unless the brief says the tour goes on
        # after the delivery (docs/ball_boy.md, "Measured": what each costs).
        if not boy.task.tour_after_delivery:
            boy.search.end()
        boy.match.remove(ball)
        boy.match.forget_near(ball.position_m, GHOST_M)  # its doubles, seen from far, are it
        self.target, self.arrived_s = None, None
        boy.say(f"took #{ball.ball_id}; {boy.carrying} aboard")
        if boy.carrying < boy.task.max_balls:
            self.look_s = boy.now_s
            return Status.RUNNING
        return Status.SUCCESS

    def _known(self, ball: KnownBall) -> bool:
        return any(b is ball for b in self.boy.match.known)

    def _choose(self) -> KnownBall | None:
        pose = self.boy.pose()
        if pose is None:
            return None
        return self.boy.match.nearest(pose[:2], self.boy.players)

    def _missed(self, ball: KnownBall, why: str) -> Status:
        boy = self.boy
        boy.stop_leg(why)
        self.arrived_s = None
        if ball.attempts > boy.task.retries:
            self.gave_up += 1
            boy.match.give_up(ball)
            self.target = None
            boy.say(f"gave up on #{ball.ball_id} after {ball.attempts} tries ({why})", Level.WARN)
            return Status.FAILURE
        boy.say(f"missed #{ball.ball_id} ({why}): trying again")
        return Status.RUNNING

    def _left_behind(self, ball: KnownBall) -> np.ndarray | None:
        """Where a ball still lies near the target, out of the rollers' reach (None: none)."""
        boy = self.boy
        pose = boy.pose()
        for track in boy.balls.tracker.targets(boy.now_s):
            xy = track.position_m
            near = float(tm.hypot(*(xy - ball.position_m))) < MISSED_WITHIN_M
            if near and not (pose is not None and approach.ball_taken(pose, xy, boy.parts.robot)):
                return xy
        return None
