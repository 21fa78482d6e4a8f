"""Stereo capture on file-backed cameras: the real VideoCapture path, paced on a test clock.

At the end, the robot's own path: SerialRobot with these cameras, recorded and replayed.

Each frame carries its index in its pixels, so a pair is checked to be two frames of one
exposure; the counters are checked against the drops, the stalls and the jitter put in.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import cv2
import numpy as np
import pytest

from ballbot.cli.compose import make_driver
from ballbot.cli.replay import replay
from ballbot.geometry import ballbot_robot
from ballbot.hal.calibration import ideal_rig_calibration, pinhole_intrinsics
from ballbot.hal.serial_robot import SerialRobot, SerialRobotConfig
from ballbot.hal.stereo_capture import (
    CameraMode,
    CameraModeRefused,
    CameraNotFound,
    FileCamera,
    StereoCapture,
    open_camera,
)
from ballbot.hal.stereo_pairing import PairingParams, StereoPairer
from ballbot.mission.driver import run_driver
from ballbot.mission.recording import recording_factory
from ballbot.scenario import load_scenario
from ballbot.telemetry.run_log import RunRecorder, read_run_log
from tests.hal.test_serial_robot import Line

RATE_HZ = 60.0
MODE = CameraMode(width_px=320, height_px=240, rate_hz=RATE_HZ)
CALIBRATION = ideal_rig_calibration(ballbot_robot())


class StepClock:
    """A clock the test moves."""

    def __init__(self) -> None:
        self.t_s = 0.0

    def now_s(self) -> float:
        return self.t_s


def frame(index: int, side: int) -> np.ndarray:
    image = np.zeros((240, 320, 3), np.uint8)
    image[..., 0] = index % 256
    image[..., 1] = side
    image[::8, ::8, 2] = 255  # some texture
    return image


def sequence(folder: Path, indices: list[int], times: list[float] | None, side: int) -> Path:
    """A folder of frames (000000.png, ...) showing ``indices``, with their arrival times."""
    folder.mkdir(parents=True)
    for n, index in enumerate(indices):
        cv2.imwrite(str(folder / f"{n:06d}.png"), frame(index, side))
    if times is not None:
        (folder / "times.txt").write_text("".join(f"{t!r}\n" for t in times))
    return folder


def run(capture: StereoCapture, clock: StepClock, until_s: float, step_s: float = 0.005):
    frames = []
    while clock.t_s < until_s:
        clock.t_s = round(clock.t_s + step_s, 9)
        frames += capture.poll()
    return frames


def rig(tmp_path: Path, left, right, pairing: PairingParams | None = None):
    clock = StepClock()
    cameras = (
        open_camera("left", str(sequence(tmp_path / "left", *left, side=1)), MODE, clock),
        open_camera("right", str(sequence(tmp_path / "right", *right, side=2)), MODE, clock),
    )
    return StereoCapture(cameras, CALIBRATION, clock, pairing=pairing), clock


def indices_of(frames) -> list[tuple[int, int]]:
    return [(int(f.left[0, 0, 0]), int(f.right[0, 0, 0])) for f in frames]


def test_frames_with_jitter_pair_one_exposure_each(tmp_path):
    rng = np.random.default_rng(3)
    n = 40
    base = np.arange(n) / RATE_HZ + 0.01
    # USB jitter of +-2 ms on each camera, and the right one 3 ms behind: within half a period
    left_t = np.sort(base + rng.uniform(-0.002, 0.002, n))
    right_t = np.sort(base + 0.003 + rng.uniform(-0.002, 0.002, n))
    capture, clock = rig(
        tmp_path, (list(range(n)), left_t.tolist()), (list(range(n)), right_t.tolist())
    )
    frames = run(capture, clock, 1.0)
    assert indices_of(frames) == [(k, k) for k in range(n)]
    assert [f.t_s for f in frames] == pytest.approx(((left_t + right_t) / 2).tolist())
    stats = capture.stats
    assert stats.pairs == n and stats.unpaired == {"left": 0, "right": 0}
    assert stats.dropped == {"left": 0, "right": 0} and stats.frames["right"] == n
    assert frames[0].left.shape == (240, 320, 3) and frames[0].pan_rad == 0.0


def test_frames_a_camera_dropped_are_counted_and_their_partners_unpaired(tmp_path):
    n = 40
    kept = [k for k in range(n) if k not in (10, 11, 12)]
    times = [k / RATE_HZ for k in range(n)]
    capture, clock = rig(
        tmp_path, (list(range(n)), times), (kept, [k / RATE_HZ + 0.003 for k in kept])
    )
    frames = run(capture, clock, 1.0)
    assert indices_of(frames) == [(k, k) for k in kept]
    stats = capture.stats
    assert stats.dropped == {"left": 0, "right": 3}
    assert stats.unpaired == {"left": 3, "right": 0} and stats.pairs == n - 3
    assert capture.counters()["right_dropped"] == 3


def test_a_stalled_camera_is_counted_once_and_said_while_it_lasts(tmp_path):
    n = 90
    times = [k / RATE_HZ for k in range(n)]
    capture, clock = rig(tmp_path, (list(range(n)), times), (list(range(15)), times[:15]))
    frames = run(capture, clock, n / RATE_HZ + 0.05)
    assert indices_of(frames) == [(k, k) for k in range(15)]
    stats = capture.stats
    assert stats.stalls == {"left": 0, "right": 1}  # one silence, counted once
    assert capture.stalled("right") and not capture.stalled("left")
    assert stats.unpaired["left"] == n - 15  # every one since, its partner never to come


def test_a_stalled_camera_that_comes_back_pairs_again(tmp_path):
    times = [k / RATE_HZ for k in range(120)]
    back = [k for k in range(120) if not 20 <= k < 80]  # a second's silence
    capture, clock = rig(
        tmp_path, (list(range(120)), times), (back, [k / RATE_HZ + 0.002 for k in back])
    )
    frames = run(capture, clock, 2.1)
    assert indices_of(frames) == [(k, k) for k in back]
    assert capture.stats.stalls["right"] == 1 and capture.stats.dropped["right"] == 60
    assert not capture.stalled("right")


def test_pairs_are_handed_on_at_the_output_rate(tmp_path):
    n = 60
    times = [k / RATE_HZ for k in range(n)]
    pairing = PairingParams(rate_hz=RATE_HZ, output_rate_hz=15.0)
    capture, clock = rig(tmp_path, (list(range(n)), times), (list(range(n)), times), pairing)
    frames = run(capture, clock, 1.1)
    assert indices_of(frames) == [(k, k) for k in range(0, n, 4)]
    assert capture.stats.pairs == 15 and capture.stats.skipped == 45


def test_a_video_file_plays_at_the_mode_rate(tmp_path):
    paths = []
    for side in (1, 2):
        path = tmp_path / f"{side}.avi"
        writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), RATE_HZ, (320, 240))
        for k in range(12):
            writer.write(frame(20 * k, side))
        writer.release()
        paths.append(path)
    clock = StepClock()
    cameras = tuple(
        open_camera(s, str(p), MODE, clock) for s, p in zip(("left", "right"), paths, strict=True)
    )
    capture = StereoCapture(cameras, CALIBRATION, clock)
    frames = run(capture, clock, 0.5)
    assert len(frames) == 12 and [f.t_s for f in frames] == pytest.approx(
        [k / RATE_HZ for k in range(12)]
    )
    assert all(abs(np.median(f.left[..., 0]) - 20 * k) < 6 for k, f in enumerate(frames))  # MJPG


def test_setup_errors_name_the_camera_and_the_fix(tmp_path):
    clock = StepClock()
    with pytest.raises(CameraNotFound, match="camera left: no device or file"):
        open_camera("left", str(tmp_path / "nothing"), MODE, clock)
    with pytest.raises(CameraNotFound, match="no device /dev/ballbot-nothing"):
        open_camera("left", "/dev/ballbot-nothing", MODE, clock)
    big = tmp_path / "big"
    big.mkdir()
    cv2.imwrite(str(big / "000000.png"), np.zeros((480, 640, 3), np.uint8))
    with pytest.raises(CameraModeRefused, match="640x480 frames, not the 320x240"):
        FileCamera("right", str(big), MODE, 0.0)
    (big / "000000.png").unlink()
    with pytest.raises(CameraNotFound, match="holds no frame|cannot read"):
        FileCamera("right", str(big), MODE, 0.0)


def test_a_calibration_for_another_image_size_is_refused(tmp_path):
    clock = StepClock()
    times = [0.0, 1 / RATE_HZ]
    cameras = (
        open_camera("left", str(sequence(tmp_path / "l", [0, 1], times, 1)), MODE, clock),
        open_camera("right", str(sequence(tmp_path / "r", [0, 1], times, 2)), MODE, clock),
    )
    vga = pinhole_intrinsics(540.0, 640, 480)
    wrong = dataclasses.replace(CALIBRATION, left=vga, right=vga)
    with pytest.raises(CameraModeRefused, match="calibration is for 640x480 images"):
        StereoCapture(cameras, wrong, clock)


def test_the_pairer_never_pairs_beyond_its_bound():
    pairer = StereoPairer(PairingParams(rate_hz=RATE_HZ, pair_within_s=0.004))
    image = np.zeros((2, 2, 3), np.uint8)
    pairer.add("left", 0.000, image)
    pairer.add("right", 0.005, image)  # 5 ms after: no partner for either
    pairer.add("left", 0.0167, image)
    pairer.add("right", 0.0197, image)  # 3 ms: partners
    assert [p.t_s for p in pairer.pairs(0.02)] == pytest.approx([0.0182])
    assert pairer.stats.unpaired == {"left": 1, "right": 1}


def test_the_serial_robot_with_file_cameras_is_recorded_and_replays_identical(tmp_path):
    """The robot's own path, recorded, replays to the bit.

    SerialRobot over a pty to the firmware emulator, the cameras from files, the scripted
    driver in the loop.
    """
    line = Line()
    n = 60
    times = [0.1 + k / 30.0 for k in range(n)]
    cameras = tuple(
        open_camera(side, str(sequence(tmp_path / side, list(range(n)), times, s)), MODE, line.host)
        for s, side in ((1, "left"), (2, "right"))
    )
    rig_ = StereoCapture(cameras, CALIBRATION, line.host, pairing=PairingParams(rate_hz=30.0))
    robot = SerialRobot(SerialRobotConfig(port=line.path), clock=line.host, camera_rig=rig_)
    brief = load_scenario(
        Path(__file__).parent.parent.parent / "scenarios" / "pickup_straight.toml"
    ).brief()
    recorder = RunRecorder(tmp_path / "robot.mcap")
    start_s = robot.now_s()
    factory = recording_factory(
        lambda b, rng: make_driver(b, rng, start_s=start_s),
        recorder,
        source="robot",
        stack={"start_s": start_s},
    )
    driver = factory(brief, np.random.default_rng(1))
    try:
        seen = run_driver(robot, driver, poll_s=0.02, until_s=start_s + 2.5)
        stats = robot.stats
    finally:
        recorder.close()
        robot.close()
        line.close()
    assert seen.frames == n and seen.odometry > 100
    assert stats.cameras["pairs"] == n and stats.cameras["left_unpaired"] == 0
    assert line.board.encoder_count() > 0  # the script drove the car
    robot_replay, report = replay(read_run_log(tmp_path / "robot.mcap"))
    assert robot_replay.divergence is None and report["events"] == n + seen.odometry
    assert report["commands"] > 100
