import math

import numpy as np
import pytest

from ballbot.geometry import ballbot_robot
from ballbot.hal.messages import DriveCommand, MountCommand, Odometry, Pickup, StereoFrame
from ballbot.hal.robot import command_limits


@pytest.mark.parametrize("field", ["speed_mps", "steering_rad"])
@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_drive_command_rejects_non_finite_values(field, bad):
    values = {"speed_mps": 0.0, "steering_rad": 0.0, field: bad}
    with pytest.raises(ValueError, match=field):
        DriveCommand(**values)


def test_drive_command_pickup_must_be_a_pickup():
    with pytest.raises(TypeError):
        DriveCommand(speed_mps=0.0, steering_rad=0.0, pickup="intake")


def test_odometry_rejects_nan_time():
    with pytest.raises(ValueError, match="t_s"):
        Odometry(t_s=math.nan, encoder_count=0, distance_m=0.0, speed_mps=0.0, yaw_rate_radps=0.0)


def test_stereo_frame_checks_image_shapes_and_types():
    good = np.zeros((240, 320, 3), np.uint8)
    StereoFrame(t_s=0.0, left=good, right=good, pan_rad=0.0, tilt_rad=0.0)
    with pytest.raises(ValueError, match="left"):
        StereoFrame(t_s=0.0, left=good.astype(float), right=good, pan_rad=0.0, tilt_rad=0.0)
    with pytest.raises(ValueError, match="differ in shape"):
        StereoFrame(t_s=0.0, left=good, right=good[:120], pan_rad=0.0, tilt_rad=0.0)


def test_limits_clamp_speed_steering_and_mount_keeping_sign_and_pickup():
    limits = command_limits(ballbot_robot())
    applied = limits.clamp_drive(
        DriveCommand(speed_mps=-9.0, steering_rad=1.0, pickup=Pickup.EJECT)
    )
    assert applied.speed_mps == -2.0
    assert applied.steering_rad == pytest.approx(ballbot_robot().max_steering_rad)
    assert applied.pickup is Pickup.EJECT
    mount = limits.clamp_mount(MountCommand(pan_rad=3.0, tilt_rad=-3.0))
    assert (mount.pan_rad, mount.tilt_rad) == pytest.approx((math.pi / 2, -math.pi / 2))
