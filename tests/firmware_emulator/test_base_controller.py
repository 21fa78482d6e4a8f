"""The base controller as a state machine: time is an argument, nothing sleeps."""

import math

import pytest

from ballbot.hal.protocol import PickupCode
from firmware_emulator.base_controller import BaseController, BaseControllerConfig

CFG = BaseControllerConfig()
DT = CFG.control_period_s


def run(controller, start_s, duration_s, counts_per_tick=0, count0=0):
    """Tick for a while with a constant count rate; return the last outputs and count."""
    count = count0
    outputs = controller.outputs
    for i in range(round(duration_s / DT)):
        count += counts_per_tick
        outputs = controller.tick(start_s + (i + 1) * DT, count)
    return outputs, count


def test_watchdog_stops_the_motor_250_ms_after_the_last_drive_command():
    controller = BaseController(CFG)
    controller.on_drive(0.0, 1.0, 0.0, PickupCode.INTAKE)
    stopped_at = None
    for i in range(1, 60):
        out = controller.tick(i * DT, 0)
        if stopped_at is None and out.duty == 0.0:
            stopped_at = i * DT
    assert stopped_at == pytest.approx(0.25, abs=DT)
    assert controller.watchdog_tripped and controller.watchdog_trips == 1
    assert (out.top_roller, out.bottom_roller) == (0, 0)


def test_a_fresh_drive_command_clears_the_watchdog():
    controller = BaseController(CFG)
    controller.on_drive(0.0, 1.0, 0.0, PickupCode.OFF)
    run(controller, 0.0, 0.5)
    assert controller.watchdog_tripped
    controller.on_drive(0.5, 1.0, 0.0, PickupCode.OFF)
    out = controller.tick(0.51, 0)
    assert not controller.watchdog_tripped and out.duty > 0.0


def test_eject_reverses_the_top_roller_for_one_pulse_per_command():
    controller = BaseController(CFG)
    reversed_ticks = 0
    for i in range(200):  # EJECT held for 2 s, refreshed like the stack does
        now = i * DT
        controller.on_drive(now, 0.0, 0.0, PickupCode.EJECT)
        out = controller.tick(now, 0)
        reversed_ticks += out.top_roller == -1
        assert out.bottom_roller == 0
    assert reversed_ticks * DT == pytest.approx(CFG.eject_pulse_s, abs=DT)


def test_intake_runs_both_rollers_inwards():
    controller = BaseController(CFG)
    controller.on_drive(0.0, 0.0, 0.0, PickupCode.INTAKE)
    out = controller.tick(DT, 0)
    assert (out.top_roller, out.bottom_roller) == (1, 1)


def test_steering_slews_at_the_servo_rate_and_stops_at_full_lock():
    controller = BaseController(CFG)
    controller.on_drive(0.0, 0.0, 1.0, PickupCode.OFF)  # beyond full lock
    out = controller.tick(DT, 0)
    assert out.steering_rad == pytest.approx(CFG.steering_rate_radps * DT)
    out, _ = run(controller, DT, 0.2)
    assert out.steering_rad == pytest.approx(CFG.max_steering_rad)


def test_mount_setpoints_are_clamped_to_90_degrees_and_slewed():
    controller = BaseController(CFG)
    controller.on_mount(3.0, -0.2)
    out = controller.tick(DT, 0)
    assert out.pan_rad == pytest.approx(CFG.mount_rate_radps * DT)
    controller.on_drive(0.0, 0.0, 0.0, PickupCode.OFF)
    out, _ = run(controller, DT, 1.0)
    assert out.pan_rad == pytest.approx(math.pi / 2)
    assert out.tilt_rad == pytest.approx(-0.2)


def test_speed_estimate_is_counts_over_the_window():
    controller = BaseController(CFG)
    # 1 m/s at 204 counts/m is 2.04 counts per 10 ms tick; feed 2 per tick = 0.98 m/s.
    run(controller, 0.0, 0.5, counts_per_tick=2)
    assert controller.speed_mps == pytest.approx(2 / CFG.counts_per_m / DT)


def test_pid_pushes_harder_when_the_car_is_slower_than_commanded():
    duty = {}
    for counts_per_tick in (1, 3):  # about 0.5 and 1.5 m/s against a 1 m/s command
        controller = BaseController(CFG)
        for i in range(100):
            controller.on_drive(i * DT, 1.0, 0.0, PickupCode.OFF)
            duty[counts_per_tick] = controller.tick(i * DT, counts_per_tick * i).duty
    assert duty[1] > duty[3]


def test_zero_command_when_stopped_leaves_the_motor_braked():
    controller = BaseController(CFG)
    controller.on_drive(0.0, 0.0, 0.0, PickupCode.OFF)
    out, _ = run(controller, 0.0, 0.2)
    assert out.duty == 0.0


def test_firmware_constants_match_the_robot_geometry():
    """The firmware is flashed with its own constants; they must be the robot's."""
    from ballbot.geometry import ballbot_robot

    robot = ballbot_robot()
    assert CFG.max_steering_rad == pytest.approx(robot.max_steering_rad, abs=1e-4)
    assert CFG.counts_per_m == robot.encoder_counts_per_m
    assert CFG.max_mount_rad == pytest.approx(robot.pan_range_rad)
