"""Hardware abstraction: the Robot Protocol, its messages, calibration and backends."""

from ballbot.hal.calibration import CameraIntrinsics, RigCalibration
from ballbot.hal.messages import DriveCommand, Event, MountCommand, Odometry, Pickup, StereoFrame
from ballbot.hal.robot import Clock, CommandLimits, Robot, command_limits

__all__ = [
    "CameraIntrinsics",
    "Clock",
    "CommandLimits",
    "DriveCommand",
    "Event",
    "MountCommand",
    "Odometry",
    "Pickup",
    "RigCalibration",
    "Robot",
    "StereoFrame",
    "command_limits",
]
