"""Replay: a recorded run's events fed to a fresh stack, and what it sends checked to the bit.

``ReplayRobot`` is a Robot backend made of a recording (``ballbot.telemetry.run_log``): each
poll of the loop gets the event that poll got (or none), the clock reads what the stack was
handed, the calibration and limits are the recorded ones. Every command the stack sends is
compared with the one sent in the same poll of the recording: the kind, and each field's bits
(``-0.0`` is not ``0.0``). The first difference is kept as a ``Divergence`` (when, the event
that came before it, both commands) and ends the replay; a stack that sends less than it did,
or more, diverges too. A recording cut off short is replayed up to its last whole poll.
"""

from __future__ import annotations

import struct
from collections import deque
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ballbot.hal.calibration import RigCalibration
from ballbot.hal.messages import DriveCommand, Event, MocapPose, MountCommand, Odometry, StereoFrame
from ballbot.hal.robot import CommandLimits
from ballbot.telemetry.run_log import RunLog, RunLogError, Sent, Tick, drive_data, mount_data

BIT_GENERATORS = ("PCG64", "PCG64DXSM", "Philox", "SFC64", "MT19937")  # numpy's, by name
Command = DriveCommand | MountCommand


@dataclass(frozen=True, slots=True, kw_only=True)
class Divergence:
    """Where a replayed stack first sent something else than the recorded one.

    Attributes:
        t_s: the HAL clock then.
        poll: the loop's poll (0 first).
        event: the last event handed to the stack before it, in words.
        recorded: the command the recording has there, in words (None: it sent nothing more).
        replayed: what the replayed stack sent (None: nothing).
    """

    t_s: float
    poll: int
    event: str
    recorded: str | None
    replayed: str | None

    def said(self) -> str:
        """One line for people."""
        return (
            f"diverged at t = {self.t_s:.6f} s (poll {self.poll}, after {self.event}): recorded "
            f"{self.recorded or 'nothing'}, replayed {self.replayed or 'nothing'}"
        )


@dataclass(slots=True)
class _Poll:
    event: Event | None
    t_s: float
    sent: deque[Sent] = field(default_factory=deque)


def described(event: Event | None) -> str:
    """An event in words, with the values that tell it apart."""
    if event is None:
        return "no event yet"
    if isinstance(event, Odometry):
        return (
            f"odometry t={event.t_s!r} count={event.encoder_count} speed={event.speed_mps!r} "
            f"yaw_rate={event.yaw_rate_radps!r}"
        )
    if isinstance(event, StereoFrame):
        return f"stereo frame t={event.t_s!r} pan={event.pan_rad!r} tilt={event.tilt_rad!r}"
    if isinstance(event, MocapPose):
        return f"mocap t={event.t_s!r} pose={event.pose!r}"
    return repr(event)


def command_said(cmd: Command) -> str:
    """A command in words, floats exact (repr) and as their bits (hex)."""
    data = drive_data(cmd) if isinstance(cmd, DriveCommand) else mount_data(cmd)
    fields = ", ".join(
        f"{k}={v!r} ({v.hex()})" if isinstance(v, float) else f"{k}={v}" for k, v in data.items()
    )
    return f"{type(cmd).__name__}({fields})"


def same_bits(a: Command, b: Command) -> bool:
    """Whether two commands are of one kind and equal to the bit."""
    if type(a) is not type(b):
        return False
    da = drive_data(a) if isinstance(a, DriveCommand) else mount_data(a)
    db = drive_data(b) if isinstance(b, DriveCommand) else mount_data(b)
    return all(_bits(da[k]) == _bits(db[k]) for k in da)


def _bits(value: Any) -> Any:
    return struct.pack("<d", value) if isinstance(value, float) else value


def replay_generator(state: dict[str, Any]) -> np.random.Generator:
    """The stack's generator in the recorded state.

    Raises:
        RunLogError: a bit generator numpy does not have under that name.
    """
    name = state.get("bit_generator")
    if name not in BIT_GENERATORS:
        raise RunLogError(f"the recording's generator is {name!r}, not one of {BIT_GENERATORS}")
    bit_generator = getattr(np.random, name)()
    bit_generator.state = state
    return np.random.Generator(bit_generator)


def _polls(log: RunLog) -> list[_Poll]:
    """The recording's polls; a cut file's last, whose commands may be cut, left out."""
    polls: list[_Poll] = []
    event: Event | None = None
    sent: dict[int, deque[Sent]] = {}
    for item in log.items:
        if isinstance(item, Tick):
            polls.append(_Poll(event, item.t_s))
            event = None
        elif isinstance(item, Sent):
            sent.setdefault(item.poll, deque()).append(item)
        else:
            event = item
    if not log.complete and polls:
        polls.pop()
    for k, poll in enumerate(polls):
        poll.sent = sent.get(k, deque())
    return polls


class ReplayRobot:
    """The Robot Protocol over a recording, checking every command the stack sends.

    Raises:
        RunLogError: the recording has no rig (calibration and limits).
    """

    def __init__(self, log: RunLog) -> None:
        if log.calibration is None or log.limits is None:
            raise RunLogError("the recording has no rig (calibration, limits): nothing ran")
        self._calibration, self._limits = log.calibration, log.limits
        self._polls = _polls(log)
        self._k = -1
        self._now_s = float(log.run["start_s"])
        self._event: Event | None = None
        self.divergence: Divergence | None = None
        self.commands = 0  # compared and found the same
        self.events = 0

    @property
    def polls(self) -> int:
        """The polls the recording holds (what a replay to its end runs)."""
        return len(self._polls)

    @property
    def limits(self) -> CommandLimits:
        """The recorded limits."""
        return self._limits

    def now_s(self) -> float:
        """The clock the recorded stack was handed in this poll."""
        return self._now_s

    def calibration(self) -> RigCalibration:
        """The recorded calibration."""
        return self._calibration

    def finished(self) -> bool:
        """Whether the replay is over: diverged, or every poll replayed (checked)."""
        if self.divergence is None and self._k == len(self._polls) - 1:
            self._check_poll_done()
            self._k += 1
        return self.divergence is not None or self._k >= len(self._polls)

    def next_event(self, timeout_s: float) -> Event | None:
        """The next poll's event (None: that poll got none); the clock moves to its tick."""
        if self._k >= 0:
            self._check_poll_done()
        self._k += 1
        if self._k >= len(self._polls):
            return None
        poll = self._polls[self._k]
        self._now_s = poll.t_s
        if poll.event is not None:
            self._event = poll.event
            self.events += 1
        return poll.event

    def send_drive(self, cmd: DriveCommand) -> DriveCommand:
        """Compare with the recording; the recorded applied command (the limits' if it differs)."""
        return self._compare(cmd, self._limits.clamp_drive(cmd))

    def send_mount(self, cmd: MountCommand) -> MountCommand:
        """Compare with the recording; the recorded applied setpoint (the limits' if it differs)."""
        return self._compare(cmd, self._limits.clamp_mount(cmd))

    def close(self) -> None:
        """Nothing to release."""

    def _compare(self, cmd: Command, clamped: Command) -> Any:
        if self.divergence is not None or not 0 <= self._k < len(self._polls):
            return clamped
        expected = self._polls[self._k].sent
        if expected and same_bits(expected[0].sent, cmd):
            self.commands += 1
            return expected.popleft().applied
        recorded = command_said(expected[0].sent) if expected else None
        self._diverged(recorded, command_said(cmd))
        return clamped

    def _check_poll_done(self) -> None:
        """A poll whose recorded commands were not all sent again diverges."""
        left = self._polls[self._k].sent if 0 <= self._k < len(self._polls) else None
        if self.divergence is None and left:
            self._diverged(command_said(left[0].sent), None)

    def _diverged(self, recorded: str | None, replayed: str | None) -> None:
        self.divergence = Divergence(
            t_s=self._now_s,
            poll=self._k,
            event=described(self._event),
            recorded=recorded,
            replayed=replayed,
        )
