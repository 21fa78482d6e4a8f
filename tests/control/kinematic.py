"""A follower driven on the kinematic robot with its true pose: the controller's error alone."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ballbot.control.follower import FollowerParams, FollowStatus, PathFollower
from ballbot.hal.kinematic_robot import KinematicRobot, KinematicRobotConfig
from ballbot.hal.messages import DriveCommand, Odometry

# The kinematic robot's speed lags its command by a first-order 0.25 s: the follower is told so.
KINEMATIC_LAG_S = KinematicRobotConfig().speed_time_constant_s
PARAMS = FollowerParams(lag_s=KINEMATIC_LAG_S)


@dataclass
class Trace:
    """What happened, one row per control step."""

    t_s: list
    pose: list
    speed_mps: list
    command: list
    status: list
    cross_track_m: list

    def array(self, name: str) -> np.ndarray:
        return np.array(getattr(self, name))


def kinematic_robot(start_pose, **config) -> KinematicRobot:
    return KinematicRobot(
        KinematicRobotConfig(start_pose=tuple(start_pose), cameras=False, **config)
    )


def run_follower(
    robot: KinematicRobot,
    follower: PathFollower,
    *,
    until_s: float = 40.0,
    stop_when=(FollowStatus.ARRIVED, FollowStatus.OFF_PATH),
    hold_s: float = 0.0,
    before_step=None,
) -> Trace:
    """Step the follower at each odometry event on the robot's true pose.

    Stops ``hold_s`` after a status in ``stop_when``.
    """
    trace = Trace([], [], [], [], [], [])
    done_s = math.inf
    while robot.now_s() < min(until_s, done_s + hold_s):
        event = robot.next_event(0.02)
        if not isinstance(event, Odometry):
            continue
        if before_step is not None:
            before_step(robot, follower)
        command = follower.step(event.t_s, robot.pose(), event.speed_mps, event.yaw_rate_radps)
        robot.send_drive(
            DriveCommand(speed_mps=command.speed_mps, steering_rad=command.steering_rad)
        )
        trace.t_s.append(event.t_s)
        trace.pose.append(robot.pose())
        trace.speed_mps.append(event.speed_mps)
        trace.command.append((command.speed_mps, command.steering_rad))
        trace.status.append(command.status)
        trace.cross_track_m.append(command.cross_track_m)
        if command.status in stop_when and done_s == math.inf:
            done_s = event.t_s
    return trace


def straight_path(start, heading_rad: float, length_m: float, *, reverse: bool = False):
    """A planner ``Path`` along a straight line.

    ``reverse``: driven backwards, the car facing ``heading_rad``.
    """
    from ballbot.planning.results import Path

    n = round(length_m / 0.02)
    s = np.linspace(0.0, length_m, n + 1)
    direction = -1.0 if reverse else 1.0
    poses = np.column_stack(
        [
            start[0] + direction * s * math.cos(heading_rad),
            start[1] + direction * s * math.sin(heading_rad),
            np.full(n + 1, heading_rad),
        ]
    )
    return Path(
        poses=poses,
        reverse=np.full(n, reverse),
        curvature=np.zeros(n),
        arc_length_m=s,
        cost=length_m,
        primitives=(),
    )


def joined(*paths):
    """Paths end to end (each starting where the last ended) as one ``Path``."""
    from ballbot.planning.results import Path

    poses = np.vstack([paths[0].poses] + [p.poses[1:] for p in paths[1:]])
    reverse = np.concatenate([p.reverse for p in paths])
    curvature = np.concatenate([p.curvature for p in paths])
    steps = np.hypot(*np.diff(poses[:, :2], axis=0).T)
    return Path(
        poses=poses,
        reverse=reverse,
        curvature=curvature,
        arc_length_m=np.concatenate([[0.0], np.cumsum(steps)]),
        cost=float(steps.sum()),
        primitives=(),
    )
