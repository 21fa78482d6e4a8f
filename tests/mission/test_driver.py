"""The stack's loop: any Robot's events to a Driver, until told to stop, hooks around it."""

from __future__ import annotations

import pytest

from ballbot.hal.kinematic_robot import KinematicRobot, KinematicRobotConfig
from ballbot.hal.messages import Pickup, StereoFrame
from ballbot.mission.driver import LoopHooks, run_driver
from ballbot.mission.script import ScriptedDriver, ScriptStep


def forward(duration_s: float, speed_mps: float = 0.5) -> ScriptedDriver:
    step = ScriptStep(
        duration_s=duration_s,
        speed_mps=speed_mps,
        steering_rad=0.0,
        pickup=Pickup.OFF,
        mount_rad=None,
    )
    return ScriptedDriver([step])


class Journal(LoopHooks):
    """Writes down when each hook ran, and what the driver had seen by then."""

    def __init__(self, driver) -> None:
        self.driver, self.entries = driver, []

    def before_poll(self, now_s: float) -> None:
        self.entries.append(("before", now_s))

    def after_event(self, event) -> None:
        # The driver has handled it: its command is refreshed for this odometry's time.
        self.entries.append(("event", type(event).__name__, self.driver.last_command.speed_mps))

    def after_poll(self, now_s: float) -> None:
        self.entries.append(("after", now_s))


def test_the_loop_feeds_every_event_to_the_driver_until_the_end_time():
    robot = KinematicRobot(KinematicRobotConfig(camera_rate_hz=10.0))
    driver = forward(10.0)
    seen = run_driver(robot, driver, poll_s=0.02, until_s=2.0)
    assert seen.end_s == pytest.approx(2.0, abs=1e-9)
    assert seen.odometry == pytest.approx(100, abs=1)  # 50 Hz
    assert seen.frames == pytest.approx(20, abs=1)  # 10 Hz
    # It drove: about 0.5 m/s behind a 0.25 s lag for 2 s.
    assert robot.pose()[0] == pytest.approx(0.5 * (2.0 - 0.25), abs=0.05)
    assert driver.last_command.speed_mps == 0.5


def test_the_loop_stops_when_asked_and_leaves_the_robot_to_its_owner():
    robot = KinematicRobot()
    driver = forward(10.0)
    frames: list[StereoFrame] = []

    class Frames(LoopHooks):
        def after_event(self, event) -> None:
            if isinstance(event, StereoFrame):
                frames.append(event)

    seen = run_driver(
        robot, driver, poll_s=0.02, should_stop=lambda: len(frames) >= 3, hooks=Frames()
    )
    assert seen.frames == 3 and seen.end_s < 1.0
    assert robot.next_event(0.1) is not None  # still open: closing it is the caller's


def test_hooks_run_around_each_poll_and_after_the_driver():
    robot = KinematicRobot(KinematicRobotConfig(cameras=False))
    driver = forward(10.0)
    journal = Journal(driver)
    run_driver(robot, driver, poll_s=0.05, until_s=0.1, hooks=journal)
    kinds = [entry[0] for entry in journal.entries]
    assert kinds[0] == "before" and kinds[-1] == "after"
    # Each poll: before, then perhaps an event, then after.
    for i, kind in enumerate(kinds):
        if kind == "event":
            assert kinds[i - 1] == "before" and kinds[i + 1] == "after"
    events = [entry for entry in journal.entries if entry[0] == "event"]
    assert events and all(name == "Odometry" for _, name, _ in events)
    assert all(speed == 0.5 for _, _, speed in events)  # the driver saw each one first
    befores = [entry[1] for entry in journal.entries if entry[0] == "before"]
    assert befores == sorted(befores) and max(befores) < 0.1


def test_waits_never_pass_the_end_time():
    robot = KinematicRobot(KinematicRobotConfig(cameras=False))
    seen = run_driver(robot, forward(1.0), poll_s=1.0, until_s=0.35)
    assert seen.end_s == pytest.approx(0.35, abs=1e-9)  # 0.35 s, not 1 s
    assert seen.odometry == pytest.approx(0.35 * 50, abs=1)


@pytest.mark.parametrize(
    ("poll_s", "until_s", "named"),
    [(0.0, 1.0, "poll_s"), (float("nan"), 1.0, "poll_s"), (0.02, float("nan"), "until_s")],
)
def test_a_loop_that_could_never_end_or_wait_is_refused(poll_s, until_s, named):
    with pytest.raises(ValueError, match=named):
        run_driver(KinematicRobot(), forward(1.0), poll_s=poll_s, until_s=until_s)


def test_a_script_without_a_finite_start_is_refused():
    with pytest.raises(ValueError, match="finite time"):
        ScriptedDriver([], start_s=float("nan"))


def test_a_driver_is_handed_the_robots_commands_and_nothing_behind_them():
    """No events to pull, no close, no backend: not the kinematic robot's true pose either."""
    robot = KinematicRobot(KinematicRobotConfig(cameras=False))
    handed = []

    class Peek(ScriptedDriver):
        def on_event(self, event, robot):
            handed.append(robot)
            super().on_event(event, robot)

    run_driver(robot, Peek([]), poll_s=0.02, until_s=0.05)
    port = handed[0]
    for name in ("next_event", "close", "pose", "config", "_robot_state"):
        assert not hasattr(port, name), name
    assert port.now_s() == pytest.approx(robot.now_s(), abs=0.05)
    assert port.limits == robot.limits and port.calibration() is robot.calibration()
