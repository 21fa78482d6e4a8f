"""The ball boy's camera mount: sweeps, looks at a place, and the parked sweep's bookkeeping.

The mount's pan is the ball boy's only way to look round without driving (the car cannot turn
in place). Every pan setpoint goes through ``Mount.point`` (sent only when it changes, at the
brief's tilt). Parked, the mount sweeps ``SCAN_PANS_DEG`` round and round, except that a place
where a tracked ball was last seen before it left the view (``MatchModel.candidates``) is looked
at first, for a dwell: a ball rolling to rest as the sweep moves on is found there.

A sweep holds each pan for a glance (``GLANCE_S``: the slew and some eight frames, enough for
the tracker to confirm a ball the detector sees) and moves on unless it is told a ball is in
view (``busy``): then it holds the pan for its whole dwell, long enough for the dead-ball rule.
While play is live the parked sweep holds every pan its whole dwell (it watches the point).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ballbot.hal.messages import MountCommand
from ballbot.hal.robot import RobotCommands

SCAN_PANS_DEG = (0.0, 40.0, 80.0, -40.0, -80.0)  # parked: the sweep (a +-30 deg view each)
DWELL_S = 2.4  # at each pan: longer than the dead-ball rule's stationary window
GLANCE_S = 0.6  # at each pan with no ball in view: the slew (~0.1 s) and ~8 frames at 15 Hz
# A viewpoint's or a look round's pan with a ball in view is held the dead-ball rule's window
# and this more: the slew, the sightings that confirm its track, the tracker's window's slack.
SETTLE_S = 1.0
MAX_PAN_RAD = math.radians(90.0)


@dataclass(slots=True)
class Sweep:
    """Pans held in turn from ``start_s``: each a glance, or its whole dwell while busy.

    Attributes:
        pans_deg: the pans, in order.
        start_s: when the first pan's hold began.
        i: the pan held now.
        at_s: when its hold began.
        held_s: per pan, when its last whole hold began (None: not yet held).
    """

    pans_deg: tuple[float, ...]
    start_s: float
    i: int = 0
    at_s: float = 0.0
    held_s: list[float | None] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.at_s = self.start_s
        self.held_s = [None] * len(self.pans_deg)

    def step(self, now_s: float, dwell_s: float, glance_s: float, busy: bool, cycle: bool) -> bool:
        """Move on from a pan held long enough; True once every pan was held (not ``cycle``)."""
        if self.i >= len(self.pans_deg):
            return True
        held = now_s - self.at_s
        if held >= dwell_s - 1e-9 or (held >= glance_s - 1e-9 and not busy):
            self.held_s[self.i] = self.at_s
            self.i, self.at_s = self.i + 1, now_s
            if self.i >= len(self.pans_deg):
                if not cycle:
                    return True
                self.i = 0
        return False

    def whole_since(self, since_s: float) -> bool:
        """Whether every pan was held, each hold begun at or after ``since_s``."""
        return all(t is not None and t >= since_s - 1e-9 for t in self.held_s)


class Mount:
    """The pan setpoint, the sweeps and the parked sweep's progress.

    Args:
        tilt_rad: the brief's tilt, held throughout.
    """

    def __init__(self, tilt_rad: float) -> None:
        self.tilt_rad = tilt_rad
        self.robot: RobotCommands | None = None
        self.pan_rad = 0.0
        self.scan_s: float | None = None  # parked: when the sweep began (None: not parked)
        self.look: tuple[np.ndarray, float] | None = None  # a candidate looked at, since when
        self.looked = False  # a whole sweep seen from the parking spot since the start
        self._sweep: Sweep | None = None  # the sweep under way (parked, a viewpoint's, ...)
        self._parked: Sweep | None = None  # the parked sweep, while parked

    def point(self, pan_rad: float) -> None:
        """Pan to ``pan_rad`` (clipped to the mount's range), if not there already."""
        pan_rad = max(-MAX_PAN_RAD, min(MAX_PAN_RAD, pan_rad))
        if self.robot is None or abs(pan_rad - self.pan_rad) < 1e-6:
            return
        self.pan_rad = pan_rad
        self.robot.send_mount(MountCommand(pan_rad=pan_rad, tilt_rad=self.tilt_rad))

    def sweep(
        self,
        now_s: float,
        since_s: float,
        pans_deg: tuple[float, ...],
        cycle: bool = False,
        dwell_s: float = DWELL_S,
        busy: bool = True,
    ) -> bool:
        """Point at ``pans_deg`` in turn from ``since_s``; True once all were held.

        Each pan is held ``dwell_s`` while ``busy`` (a ball in view), else a glance. The sweep
        is the one begun at ``since_s`` over ``pans_deg``; other arguments start a new one. With
        ``cycle``, round and round (never True).
        """
        sweep = self._sweep
        if sweep is None or sweep.start_s != since_s or sweep.pans_deg != pans_deg:
            sweep = self._sweep = Sweep(pans_deg, since_s)
        return self._step(sweep, now_s, dwell_s, busy, cycle)

    def _step(self, sweep: Sweep, now_s: float, dwell_s: float, busy: bool, cycle: bool) -> bool:
        done = sweep.step(now_s, dwell_s, min(GLANCE_S, dwell_s), busy, cycle)
        if not done:
            self.point(math.radians(sweep.pans_deg[sweep.i]))
        return done

    def parked_sweep(
        self, now_s: float, pose: np.ndarray | None, candidates: list, busy: bool = True
    ) -> None:
        """Parked: look at the first candidate place for a dwell, else sweep round and round.

        A candidate looked at is taken off ``candidates`` (a list of (2,) court points). The
        sweep glances at each pan unless ``busy`` (play live, or a ball in view), after the
        first whole sweep since the start.
        """
        if self.scan_s is None or self._parked is None:
            self.scan_s = now_s
            self._parked = Sweep(SCAN_PANS_DEG, now_s)
        if self.look is None and candidates and pose is not None:
            self.look = (candidates[0], now_s)
        if self.look is not None:
            place, since = self.look
            if pose is not None:
                bearing = math.atan2(place[1] - pose[1], place[0] - pose[0]) - pose[2]
                self.point(math.remainder(bearing, math.tau))
            if now_s - since < DWELL_S:
                return
            self.look = None
            for i, other in enumerate(candidates):
                if other is place:
                    del candidates[i]
                    break
            self._parked.at_s = now_s  # the sweep goes on from the pan it was at
        # The first whole sweep holds every pan: put down by the court, the car has not yet
        # seen what the match is doing (play it cannot see may be on: docs/ball_boy.md).
        self._step(self._parked, now_s, DWELL_S, busy or not self.looked, cycle=True)
        self.swept_since(self.scan_s)

    def swept_since(self, since_s: float) -> bool:
        """Whether the parked sweep held every pan since ``since_s`` (and since it began).

        The first whole sweep since the start sets ``looked``.
        """
        if self.scan_s is None or self._parked is None:
            return False
        self.looked = self.looked or self._parked.whole_since(self.scan_s)
        return self._parked.whole_since(max(self.scan_s, since_s))

    def left_park(self) -> None:
        """The car drives off: the parked sweep starts again when it is back; pan ahead."""
        self.scan_s, self.look, self._parked = None, None, None
        self.point(0.0)
