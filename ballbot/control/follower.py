"""The path follower: a steering law, a speed profile, cusps, arrival and the stop (§V-B).

Each call of ``step`` takes the stack's pose estimate (rear axle), the measured speed and yaw
rate and the time, and returns the drive command and where the follower stands:

- progress is the rear axle's nearest point on the current segment, searched around the last
  progress (never across to a neighbouring loop of the path);
- the speed is the segment's profile (``speed.speed_profile``: curvature, clearance, the pickup's
  contact, acceleration both ways) at that progress, and near the segment's end the stopping law
  sqrt(2 a d), with a creep speed the firmware's encoder can hold until ``stop_m`` remains;
- at a cusp the car stops fully (measured speed under ``stopped_mps``) before the next segment,
  in the other direction, starts from standstill;
- at the goal it settles: stopped for ``settle_s``, then ``ARRIVED`` if the rear axle is within
  the tolerances of the goal (and it stays there: no hunting about the goal), a short creep
  (``nudges``) if only the distance along the path is off, or ``OFF_PATH`` if not;
- a cross-track error beyond ``off_path_m`` is ``OFF_PATH`` (the caller replans);
- the next ``check_ahead_s`` of travel (at least ``check_ahead_m`` and the braking distance) is
  checked with the caller's ``clear`` function: the car slows to stop ``stop_gap_m`` short of
  the first pose there that is not clear (sqrt(2 a d)), and stands (``BLOCKED``) until it is.

The steering is clamped to full lock and slewed at the servo's rate, so what is commanded is
what the servo can do.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ballbot.control.reference import Reference, Segment, wrap
from ballbot.control.speed import SpeedLimits, speed_profile
from ballbot.control.steering import Steer, SteeringLaw


class FollowStatus(enum.Enum):
    """Where the follower stands."""

    FOLLOWING = "following"
    CUSP = "cusp"  # stopping, or stopped, to change direction
    SETTLING = "settling"  # at the goal, waiting to stand still
    ARRIVED = "arrived"
    OFF_PATH = "off_path"  # replan
    BLOCKED = "blocked"  # stopped: something is on the path ahead


@dataclass(frozen=True, slots=True, kw_only=True)
class FollowerParams:
    """Tolerances and limits of the follower.

    Attributes:
        limits: the speed profile's.
        max_steering_rad: full lock.
        steering_rate_radps: the servo's slew.
        creep_mps: the least speed while more than ``stop_m`` remains of a segment.
        stop_m: stop commanding motion this near a segment's end ...
        lag_s: ... with what the car covers at its measured speed in this time added (the speed
            loop's lag behind its command: it goes on for about this long after a stop).
        stopped_mps: slower than this is standing still.
        settle_s: stand still this long before arrival is judged ...
        stand_s: ... or hold the stop this long, however the speed reading flickers.
        goal_tolerance_m: arrival: the rear axle this near the goal ...
        goal_tolerance_rad: ... and its heading this near.
        nudges: creeps allowed after settling when only the distance along the path is off.
        off_path_m: a cross-track error beyond this asks for a replan.
        check_ahead_s: travel time checked ahead for obstacles ...
        check_ahead_m: ... and at least this distance (and the braking distance); the car
            slows to stop ``stop_gap_m`` short of the first pose there that is not clear.
        stop_gap_m: see ``check_ahead_m``.
        resume_m: stopped for something in the way, the car goes on once this much more is
            clear (it does not creep and stop again as its own roll-out changes the reach).
    """

    limits: SpeedLimits = field(default_factory=SpeedLimits)
    max_steering_rad: float = 0.3519
    steering_rate_radps: float = 6.5
    creep_mps: float = 0.15
    stop_m: float = 0.012
    lag_s: float = 0.08
    stopped_mps: float = 0.03
    settle_s: float = 0.3
    stand_s: float = 1.5
    goal_tolerance_m: float = 0.05
    goal_tolerance_rad: float = math.radians(5.0)
    nudges: int = 2
    off_path_m: float = 0.4
    check_ahead_s: float = 1.0
    check_ahead_m: float = 0.5
    stop_gap_m: float = 0.1
    resume_m: float = 0.1


@dataclass(frozen=True, slots=True, kw_only=True)
class FollowCommand:
    """What the follower says for one step.

    Attributes:
        speed_mps: signed speed to command.
        steering_rad: steering to command (clamped and slewed).
        status: where it stands.
        cross_track_m: the steering law's error (signed).
        progress_m: the rear axle's arc length along the whole reference.
        target_xy: (2,) the law's aim point (for telemetry).
    """

    speed_mps: float
    steering_rad: float
    status: FollowStatus
    cross_track_m: float
    progress_m: float
    target_xy: np.ndarray


Clear = Callable[[np.ndarray], np.ndarray]  # (M, 3) poses -> (M,) whether each is free


class PathFollower:
    """Drives one ``Reference`` to its end with a steering law.

    Args:
        ref: the path.
        law: Stanley or pure pursuit.
        params: tolerances and limits.
        start_speed_mps: the car's speed now (the first profile starts from it).
        clearance_m: (K,) footprint clearance at each sample (None: not slowed for obstacles).
        contact_s_m: where along the reference the pickup meets a ball (None: no ball).
        clear: which poses are free now (None: the path is not checked ahead).
    """

    def __init__(
        self,
        ref: Reference,
        law: SteeringLaw,
        params: FollowerParams | None = None,
        *,
        start_speed_mps: float = 0.0,
        clearance_m: np.ndarray | None = None,
        contact_s_m: float | None = None,
        clear: Clear | None = None,
    ) -> None:
        self.ref, self.law = ref, law
        self.params = params or FollowerParams()
        self._clearance = clearance_m
        self._contact_s = contact_s_m
        self._clear = clear
        self._segments = ref.segments
        self._k = 0
        self._around = 0
        self._rear = 0  # the rear axle's progress (a sample index)
        self._progress_m = 0.0
        self._steering = 0.0
        self._last_t: float | None = None
        self._still_since: float | None = None
        self._nudges = 0
        self._final = False  # the segment's end is reached: stop (cusp) or settle (goal)
        self._stop_s = math.inf  # when the stop at the segment's end was first commanded
        self.status = FollowStatus.FOLLOWING
        self._profile = self._make_profile(abs(start_speed_mps))

    @property
    def segment(self) -> Segment:
        """The segment being driven."""
        return self._segments[self._k]

    @property
    def progress_m(self) -> float:
        """The rear axle's arc length along the reference at the last step."""
        return self._progress_m

    def retarget(self, ref: Reference) -> None:
        """Follow ``ref`` from here on: the same path with its end moved.

        (A ball seen where it is.) Its samples and segments must be the current reference's;
        progress is kept.
        """
        if len(ref.poses) != len(self.ref.poses) or ref.segments != self._segments:
            raise ValueError("a retargeted reference keeps the samples and segments")
        self.ref = ref

    def _make_profile(self, start_mps: float) -> np.ndarray:
        seg = self.segment
        span = slice(seg.start, seg.end + 1)
        clearance = None if self._clearance is None else self._clearance[span]
        contact = self._contact_s if self._k == len(self._segments) - 1 else None
        return speed_profile(
            self.ref.s_m[span],
            self.ref.curvature[span],
            seg.reverse,
            self.params.limits,
            start_mps=max(start_mps, self._creep_mps),
            clearance_m=clearance,
            contact_s_m=contact,
        )

    def step(
        self, t_s: float, pose: np.ndarray, speed_mps: float, yaw_rate_radps: float = 0.0
    ) -> FollowCommand:
        """The command for now (``pose``: the rear axle's estimate)."""
        dt = 0.0 if self._last_t is None else max(0.0, t_s - self._last_t)
        self._last_t = t_s
        pose = np.asarray(pose, dtype=float)
        steer = self.law.steer(
            self.ref, self.segment, self._around, pose, speed_mps, yaw_rate_radps
        )
        self._around = steer.projection.index
        rear = self.ref.project(pose[:2], self.segment, self._rear, rear=True)
        self._rear, self._progress_m = rear.index, rear.s_m
        remaining = self.ref.s_m[self.segment.end] - rear.s_m
        coast = self._coast_m(speed_mps)
        if self.status is FollowStatus.ARRIVED:
            return self._command(0.0, self._steering, steer, rear.s_m)
        still = abs(speed_mps) < self.params.stopped_mps
        if not still:
            self._still_since = None
        elif self._still_since is None:
            self._still_since = t_s
        if abs(steer.cross_track_m) > self.params.off_path_m:
            self.status = FollowStatus.OFF_PATH
            return self._command(0.0, self._steering, steer, rear.s_m)
        if remaining <= self.params.stop_m + coast and not self._final:
            self._final, self._stop_s = True, t_s  # latched: stop, then settle (or go on)
        if self._final and self._last_segment:
            return self._settle(t_s, pose, rear.s_m, remaining, steer, dt)
        if self._final:
            return self._cusp(t_s, steer, rear.s_m)
        free_m = self._free_ahead_m(rear.index, speed_mps) - coast - self.params.stop_gap_m
        blocked = self.status is FollowStatus.BLOCKED
        if free_m <= self.params.stop_m + (self.params.resume_m if blocked else 0.0):
            self.status = FollowStatus.BLOCKED
            return self._command(0.0, self._steering, steer, rear.s_m)
        if self.status is FollowStatus.BLOCKED:
            self._profile = self._make_profile(abs(speed_mps))
        self.status = FollowStatus.FOLLOWING
        cap = min(steer.speed_cap_mps, math.sqrt(2.0 * self.params.limits.decel_mps2 * free_m))
        speed = self._speed(rear, remaining - coast, cap)
        return self._command(speed, self._slewed(steer.steering_rad, dt), steer, rear.s_m)

    @property
    def _last_segment(self) -> bool:
        return self._k == len(self._segments) - 1

    def _speed(self, rear, remaining: float, cap: float) -> float:
        """The profile at the rear axle's progress, the stopping law and the creep, signed."""
        p, seg = self.params, self.segment
        s = self.ref.s_m[seg.start : seg.end + 1]
        profile = float(np.interp(rear.s_m, s, self._profile))
        stopping = math.sqrt(2.0 * p.limits.decel_mps2 * max(remaining - p.stop_m, 0.0))
        speed = max(min(profile, stopping, cap), self._creep_mps)
        return -speed if seg.reverse else speed

    @property
    def _creep_mps(self) -> float:
        """The creep, never above the segment's own top speed."""
        limits = self.params.limits
        top = limits.reverse_mps if self.segment.reverse else limits.cruise_mps
        return min(self.params.creep_mps, top)

    def _coast_m(self, speed_mps: float) -> float:
        """How far the car goes after a stop is commanded now, at ``speed_mps``."""
        return abs(speed_mps) * self.params.lag_s

    def _stood(self, t_s: float, hold_s: float) -> bool:
        """Whether the car has stood still ``hold_s`` (or the stop has been held ``stand_s``).

        The second: stopped on an encoder count's edge, the count flickers and the speed
        reading with it (0.07 m/s every 60 ms), though the car does not move.
        """
        if self._still_since is not None and t_s - self._still_since >= hold_s - 1e-9:
            return True
        return t_s - self._stop_s >= self.params.stand_s - 1e-9

    def _cusp(self, t_s: float, steer: Steer, progress_m: float) -> FollowCommand:
        """Stop; once stopped, take the next segment (from standstill)."""
        self.status = FollowStatus.CUSP
        if self._stood(t_s, 0.0):
            self._k += 1
            self._final, self._stop_s = False, math.inf
            self._around = self._rear = self.segment.start
            self._profile = self._make_profile(0.0)
            self.status = FollowStatus.FOLLOWING
        return self._command(0.0, self._steering, steer, progress_m)

    def _settle(
        self,
        t_s: float,
        pose: np.ndarray,
        progress_m: float,
        remaining: float,
        steer: Steer,
        dt: float,
    ) -> FollowCommand:
        """At the goal: stand still, then judge; creep a little if only the distance is off."""
        p = self.params
        self.status = FollowStatus.SETTLING
        if not self._stood(t_s, p.settle_s):
            return self._command(0.0, self._steering, steer, progress_m)
        goal = self.ref.goal_pose
        distance = math.hypot(*(pose[:2] - goal[:2]))
        heading = abs(float(wrap(pose[2] - goal[2])))
        if distance <= p.goal_tolerance_m and heading <= p.goal_tolerance_rad:
            self.status = FollowStatus.ARRIVED
            return self._command(0.0, self._steering, steer, progress_m)
        short = remaining > p.stop_m and abs(steer.cross_track_m) < p.goal_tolerance_m
        if short and self._nudges < p.nudges:
            self._nudges += 1
            self._final, self._stop_s = False, math.inf  # stopped short: creep on, settle again
            speed = -self._creep_mps if self.segment.reverse else self._creep_mps
            self.status = FollowStatus.FOLLOWING
            return self._command(speed, self._slewed(steer.steering_rad, dt), steer, progress_m)
        self.status = FollowStatus.OFF_PATH
        return self._command(0.0, self._steering, steer, progress_m)

    def _free_ahead_m(self, index: int, speed_mps: float) -> float:
        """How far along the segment the path is clear from sample ``index``.

        Inf: all the stretch checked is, which is the next ``check_ahead_s`` of travel, at least
        ``check_ahead_m`` and at least the braking distance.
        """
        if self._clear is None:
            return math.inf
        p, seg = self.params, self.segment
        braking = speed_mps**2 / (2.0 * p.limits.decel_mps2) + p.stop_gap_m
        reach = max(p.check_ahead_m, abs(speed_mps) * p.check_ahead_s, braking)
        end = int(np.searchsorted(self.ref.s_m, self.ref.s_m[index] + reach, side="right"))
        end = min(end, seg.end + 1)
        if end <= index:
            return math.inf
        free = np.asarray(self._clear(self.ref.poses[index:end]), dtype=bool)
        if free.all():
            return math.inf
        first = index + int(np.argmin(free))
        return float(self.ref.s_m[first] - self.ref.s_m[index])

    def _slewed(self, steering_rad: float, dt: float) -> float:
        p = self.params
        target = min(max(steering_rad, -p.max_steering_rad), p.max_steering_rad)
        if dt > 0.0:
            step = p.steering_rate_radps * dt
            target = self._steering + min(max(target - self._steering, -step), step)
        self._steering = target
        return target

    def _command(
        self, speed: float, steering: float, steer: Steer, progress_m: float
    ) -> FollowCommand:
        return FollowCommand(
            speed_mps=speed,
            steering_rad=steering,
            status=self.status,
            cross_track_m=steer.cross_track_m,
            progress_m=progress_m,
            target_xy=steer.target_xy,
        )
