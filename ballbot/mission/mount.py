"""The ball boy's camera mount: sweeps, looks at a place, and the parked sweep's bookkeeping.

The mount's pan is the ball boy's only way to look round without driving (the car cannot turn
in place). Every pan setpoint goes through ``Mount.point`` (sent only when it changes, at the
brief's tilt). Parked, the mount sweeps ``SCAN_PANS_DEG`` round and round, except that a place
where a tracked ball was last seen before it left the view (``MatchModel.candidates``) is looked
at first, for a dwell: a ball rolling to rest as the sweep moves on is found there.
"""

from __future__ import annotations

import math

import numpy as np

import ballbot.transcendental as tm
from ballbot.hal.messages import MountCommand
from ballbot.hal.robot import RobotCommands

SCAN_PANS_DEG = (0.0, 40.0, 80.0, -40.0, -80.0)  # parked: the sweep (a +-30 deg view each)
DWELL_S = 2.4  # at each pan: longer than the dead-ball rule's stationary window
MAX_PAN_RAD = math.radians(90.0)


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
        self.sweep_off_deg: float | None = None  # parked: the car's heading short of the spot's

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
    ) -> bool:
        """Point at ``pans_deg`` in turn from ``since_s``, ``dwell_s`` each; True once all held.

        With ``cycle``, round and round (never True).
        """
        elapsed = now_s - since_s
        if cycle:
            elapsed %= len(pans_deg) * dwell_s
        i = int(elapsed // dwell_s)
        if i >= len(pans_deg):
            return True
        self.point(math.radians(pans_deg[i]))
        return False

    def parked_sweep(
        self, now_s: float, pose: np.ndarray | None, candidates: list, facing_rad: float
    ) -> None:
        """Parked: look at the first candidate place for a dwell, else sweep round and round.

        A candidate looked at is taken off ``candidates`` (a list of (2,) court points). The
        sweep's pans are for a car facing ``facing_rad`` (the parking spot's heading): a car
        parked some degrees off it (``PARKED_NEAR`` allows 25) pans that much the other way, so
        the sweep covers the same court (clipped to the mount's range).
        """
        if self.scan_s is None:
            self.scan_s = now_s
        if self.look is None and candidates and pose is not None:
            self.look = (candidates[0], now_s)
        if self.look is not None:
            place, since = self.look
            if pose is not None:
                bearing = tm.arctan2(place[1] - pose[1], place[0] - pose[0]) - pose[2]
                self.point(math.remainder(bearing, math.tau))
            if now_s - since < DWELL_S:
                return
            self.look = None
            for i, other in enumerate(candidates):
                if other is place:
                    del candidates[i]
                    break
        if self.sweep_off_deg is None and pose is not None:
            # fixed for the stay: the estimate's heading jitters, the pans should not
            self.sweep_off_deg = math.degrees(math.remainder(facing_rad - pose[2], math.tau))
        pans = tuple(p + (self.sweep_off_deg or 0.0) for p in SCAN_PANS_DEG)
        self.sweep(now_s, self.scan_s, pans, cycle=True)
        self.swept_since(now_s, self.scan_s)

    def swept_since(self, now_s: float, since_s: float) -> bool:
        """Whether a whole parked sweep fits between ``since_s`` (or the sweep's start) and now.

        The first whole sweep since the start sets ``looked``.
        """
        if self.scan_s is None:
            return False
        sweep_s = len(SCAN_PANS_DEG) * DWELL_S
        self.looked = self.looked or now_s - self.scan_s >= sweep_s
        return now_s - max(self.scan_s, since_s) >= sweep_s

    def left_park(self) -> None:
        """The car drives off: the parked sweep starts again when it is back; pan ahead."""
        self.scan_s, self.look, self.sweep_off_deg = None, None, None
        self.point(0.0)
