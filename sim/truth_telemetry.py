"""What the twin shows people of the truth at each stereo frame (never shown to the stack).

The car's true pose with the cameras' frusta where the mount points them, the balls where they
are (and whether the pickup holds each), the true and commanded speeds, and how far each of the
stack's estimators is from the truth; and the ball a goto drives into, where the stack believes
it is (``Driver.tracking``). Published through the run's telemetry, beside what the
stack publishes of itself.
"""

from __future__ import annotations

import numpy as np

from ballbot.hal.calibration import RigCalibration
from ballbot.hal.messages import StereoFrame
from ballbot.hal.rig_frames import Side, T_robot_from_camera
from ballbot.mission.driver import Driver
from ballbot.telemetry import Telemetry
from sim.world import World


def publish_truth(
    telemetry: Telemetry,
    world: World,
    driver: Driver,
    frame: StereoFrame,
    calibration: RigCalibration | None,
) -> None:
    """Publish the truth at ``frame``'s time: pose, frusta, balls, speeds, estimators' errors.

    Args:
        telemetry: where to publish.
        world: the twin, read for truth.
        driver: the stack, read for its last command and its estimates.
        frame: the frame just handed to the stack (its time and mount angles).
        calibration: the rig's (the frusta); None: no frusta.
    """
    truth = world.car_pose()
    telemetry.set_time(frame.t_s)
    telemetry.pose("truth", truth)
    if calibration is not None:
        for side, intrinsics in ((Side.LEFT, calibration.left), (Side.RIGHT, calibration.right)):
            extrinsics = T_robot_from_camera(calibration, frame.pan_rad, frame.tilt_rad, side)
            telemetry.camera(f"cam_{side.value}", "truth", extrinsics, intrinsics)
    telemetry.balls("truth", world.ball_positions_m())
    for index, held in enumerate(world.balls_held()):
        telemetry.state(f"referee/ball_{index}", "in the pickup" if held else "on the court")
    tracking = driver.tracking()
    if tracking is not None and tracking.ball_m is not None:  # where the stack believes it is
        telemetry.balls("target", np.asarray(tracking.ball_m)[None])
    telemetry.scalar("series/speed_mps/truth", world.car_speed_mps())
    telemetry.scalar("series/speed_mps/command", driver.last_command.speed_mps)
    for name, estimate in driver.estimates().items():
        if estimate.pose is not None:
            error = float(np.hypot(*(np.asarray(estimate.pose[:2]) - truth[:2])))
            telemetry.scalar(f"series/position_error_m/{name}", error)
