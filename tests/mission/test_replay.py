"""Record and replay: a run's recording fed to a fresh stack sends the same commands, bit for bit.

On the kinematic car with its flat-court cameras and the whole stack (the particle filter, the
lattice planner, Stanley): a recording replays identical, twice; a tampered event, a stack that
sends less or more, and a cut file are each said for what they are.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from ballbot.cli.compose import make_driver
from ballbot.cli.replay import replay
from ballbot.hal.kinematic_robot import KinematicRobot, KinematicRobotConfig
from ballbot.hal.messages import DriveCommand, Odometry, StereoFrame
from ballbot.mission.driver import run_driver
from ballbot.mission.recording import recording_factory
from ballbot.mission.replay import ReplayRobot, same_bits
from ballbot.scenario import load_scenario
from ballbot.telemetry.run_log import RunRecorder, read_run_log

SCENARIOS = Path(__file__).parent.parent.parent / "scenarios"
RUN_S = 3.0


def record_run(path: Path, seed: int = 7) -> Path:
    """The Fig. 8a goto (parked prior, the filter on) on the kinematic car, recorded."""
    brief = load_scenario(SCENARIOS / "track_fig8a.toml").brief()
    robot = KinematicRobot(KinematicRobotConfig(start_pose=(-9.03, -2.97, math.radians(1.0))))
    recorder = RunRecorder(path)
    factory = recording_factory(
        lambda b, rng: make_driver(b, rng), recorder, source="test", stack={"start_s": 0.0}
    )
    driver = factory(brief, np.random.default_rng(seed))
    try:
        run_driver(robot, driver, poll_s=0.02, until_s=RUN_S)
    finally:
        recorder.close()
        robot.close()
    return path


@pytest.fixture(scope="module")
def recording(tmp_path_factory) -> Path:
    return record_run(tmp_path_factory.mktemp("replay") / "run.mcap")


def test_a_recorded_run_replays_identical_twice(recording):
    for _ in range(2):
        robot, report = replay(read_run_log(recording))
        assert robot.divergence is None, robot.divergence.said()
        assert report["result"] == "identical" and report["complete_file"]
        # odometry at 50 Hz and frames at 15 Hz for 3 s, each in a poll of its own
        assert report["events"] == pytest.approx(RUN_S * (50 + 15), abs=3)
        assert report["polls"] >= report["events"]
        assert report["commands"] > 100  # a drive command at least every odometry


def strided(image: np.ndarray) -> np.ndarray:
    """The same pixels laid out otherwise: every other column of a wider buffer, an odd address."""
    height, width, channels = image.shape
    buffer = np.zeros(1 + height * 2 * width * channels, np.uint8)
    view = buffer[1:].reshape(height, 2 * width, channels)[:, ::2]
    view[...] = image
    return view


def test_a_replay_of_the_same_pixels_in_another_layout_is_identical(recording):
    """What the stack sends depends on the images' values, not on where or how they lie."""
    log = read_run_log(recording)
    frames = 0
    for k, item in enumerate(log.items):
        if isinstance(item, StereoFrame):
            log.items[k] = dataclasses.replace(
                item, left=strided(item.left), right=strided(item.right)
            )
            frames += 1
    moved = next(i for i in log.items if isinstance(i, StereoFrame))
    assert frames > 40 and not moved.left.flags.c_contiguous and moved.left.ctypes.data % 2 == 1
    robot, report = replay(log)
    assert robot.divergence is None, robot.divergence.said()
    assert report["result"] == "identical" and report["commands"] > 100


def test_the_recording_holds_what_the_stack_consumed_and_sent(recording):
    log = read_run_log(recording)
    assert log.run["brief"] == load_scenario(SCENARIOS / "track_fig8a.toml").brief()
    kinds = {type(item).__name__ for item in log.items}
    assert {"Odometry", "StereoFrame", "Tick", "Sent"} <= kinds
    frame = next(item for item in log.items if type(item).__name__ == "StereoFrame")
    assert frame.left.shape == (240, 320, 3) and frame.left.dtype == np.uint8
    moving = [i for i in log.items if type(i).__name__ == "Sent" and i.sent.speed_mps > 0.0]
    assert moving, "the goto drove"


def tampered(recording: Path, out: Path, at_s: float) -> Path:
    """The recording with the first odometry after ``at_s`` reading another yaw rate."""
    data = bytearray(recording.read_bytes())
    log = read_run_log(recording)
    odometry = next(i for i in log.items if isinstance(i, Odometry) and i.t_s >= at_s)
    needle = json.dumps(odometry.t_s).encode() + b',"encoder_count"'
    start = data.index(b'{"t_s":' + needle)
    key = b'"yaw_rate_radps":'
    value_at = data.index(key, start) + len(key)
    end = data.index(b"}", value_at)
    old = bytes(data[value_at:end])
    new = json.dumps(odometry.yaw_rate_radps + 0.5).encode()[: len(old)].ljust(len(old), b"0")
    data[value_at:end] = new  # the same length: the file's record lengths still hold
    out.write_bytes(bytes(data))
    return out


def test_a_tampered_event_is_reported_as_the_first_divergence(recording, tmp_path):
    robot, report = replay(read_run_log(tampered(recording, tmp_path / "bad.mcap", 1.0)))
    d = robot.divergence
    assert report["result"] == "diverged" and d is not None
    assert 1.0 <= d.t_s < 1.2  # at the tampered reading or right after
    assert d.recorded.startswith("DriveCommand(") and d.replayed.startswith("DriveCommand(")
    assert d.recorded != d.replayed
    assert "odometry" in d.event or "stereo" in d.event
    assert report["divergence"]["t_s"] == d.t_s


def test_a_stack_that_sends_nothing_where_it_sent_a_command_diverges(recording):
    robot = ReplayRobot(read_run_log(recording))
    while not robot.finished():  # a stack that never commands
        robot.next_event(0.0)
    d = robot.divergence
    assert d is not None and d.replayed is None and d.recorded.startswith("DriveCommand(")


def test_a_stack_that_sends_more_than_it_did_diverges(recording):
    log = read_run_log(recording)
    robot = ReplayRobot(log)
    robot.next_event(0.0)
    sent = [i for i in log.items if type(i).__name__ == "Sent" and i.poll == 0]
    for item in sent:  # what the recorded stack sent in the first poll, then one more
        robot.send_drive(item.sent)
    assert robot.divergence is None and robot.commands == len(sent)
    robot.send_drive(DriveCommand(speed_mps=0.1, steering_rad=0.0))
    d = robot.divergence
    assert d is not None and d.recorded is None and d.replayed.startswith("DriveCommand(")
    assert d.poll == 0


def test_commands_are_compared_to_the_bit():
    a = DriveCommand(speed_mps=0.0, steering_rad=0.1)
    assert same_bits(a, DriveCommand(speed_mps=0.0, steering_rad=0.1))
    assert not same_bits(a, DriveCommand(speed_mps=-0.0, steering_rad=0.1))  # equal, not the same
    assert not same_bits(a, DriveCommand(speed_mps=0.0, steering_rad=math.nextafter(0.1, 1.0)))
    assert not same_bits(a, dataclasses.replace(a, pickup=type(a.pickup).INTAKE))


def test_a_cut_recording_replays_identical_up_to_its_last_whole_poll(recording, tmp_path):
    data = recording.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2 + 17])
    log = read_run_log(cut)
    assert not log.complete
    robot, report = replay(log)
    assert robot.divergence is None, robot.divergence.said()
    full = read_run_log(recording)
    full_polls = sum(type(i).__name__ == "Tick" for i in full.items)
    assert 0 < report["polls"] < full_polls
