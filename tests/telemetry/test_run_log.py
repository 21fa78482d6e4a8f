"""The run recording's file: what goes in comes out, exactly; a cut file reads up to its cut."""

from __future__ import annotations

import json
import math
import pickle
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from ballbot.geometry import ballbot_robot
from ballbot.hal.calibration import ideal_rig_calibration
from ballbot.hal.messages import (
    DriveCommand,
    Estimator,
    MocapPose,
    MountCommand,
    Odometry,
    Pickup,
    PoseEstimate,
    StereoFrame,
)
from ballbot.hal.robot import command_limits
from ballbot.scenario import load_scenario
from ballbot.telemetry.run_log import (
    RunLogError,
    RunRecorder,
    Sent,
    Tick,
    read_messages,
    read_run_log,
)
from ballbot.telemetry.value_codec import ValueCodecError, decode, encode

SCENARIOS = Path(__file__).parent.parent.parent / "scenarios"


def small_frame(t_s: float, seed: int) -> StereoFrame:
    rng = np.random.default_rng(seed)
    left = rng.integers(0, 256, (3, 4, 3), dtype=np.uint8)
    return StereoFrame(t_s=t_s, left=left, right=left[:, ::-1].copy(), pan_rad=0.1, tilt_rad=0.2)


def write_small(path: Path, compression: str = "none") -> list:
    """A short recording of every kind of message; the events written."""
    rec = RunRecorder(path, compression=compression)
    items = []
    rec.run(source="test", start_s=0.0, brief={"a": (1, 2.5)}, rng_state={"s": 3}, stack={})
    robot = ballbot_robot()
    rec.rig(0.0, ideal_rig_calibration(robot), command_limits(robot))
    odo = Odometry(
        t_s=0.02, encoder_count=3, distance_m=3 / 204, speed_mps=0.1, yaw_rate_radps=-0.0
    )
    frame = small_frame(0.05, 1)
    drive = DriveCommand(speed_mps=0.3, steering_rad=math.pi / 7, pickup=Pickup.INTAKE)
    for event in (odo, frame, MocapPose(t_s=0.06, pose=(1.0, -2.0, 0.5))):
        rec.event(event)
        items.append(event)
    rec.tick(0.06, 0)
    rec.drive(0.06, 0, drive, drive)
    rec.mount(
        0.06, 0, MountCommand(pan_rad=2.0, tilt_rad=0.1), MountCommand(pan_rad=1.5, tilt_rad=0.1)
    )
    rec.estimates(
        0.06, {Estimator.MCL: PoseEstimate(t_s=0.06, pose=(1.0, 2.0, 3.0), localized=True)}
    )
    rec.close()
    return items


def test_what_is_recorded_reads_back_exactly(tmp_path):
    items = write_small(tmp_path / "a.mcap")
    log = read_run_log(tmp_path / "a.mcap")
    assert log.complete and log.run["brief"] == {"a": (1, 2.5)}
    assert log.calibration is not None and log.limits == command_limits(ballbot_robot())
    odo, frame, mocap, tick, drive, mount = log.items
    assert odo == items[0] and math.copysign(1.0, odo.yaw_rate_radps) == -1.0  # -0.0 kept
    assert np.array_equal(frame.left, items[1].left) and np.array_equal(frame.right, items[1].right)
    assert (frame.t_s, frame.pan_rad, frame.tilt_rad) == (0.05, 0.1, 0.2)
    assert mocap == items[2] and tick == Tick(t_s=0.06, poll=0)
    assert isinstance(drive, Sent) and drive.sent.steering_rad == math.pi / 7
    assert mount.applied == MountCommand(pan_rad=1.5, tilt_rad=0.1)


def test_the_file_is_an_mcap_with_foxglove_schemas_that_any_reader_opens(tmp_path):
    write_small(tmp_path / "a.mcap")
    with open(tmp_path / "a.mcap", "rb") as stream:
        reader = make_reader(stream)
        schemas = {s.name for s in reader.get_summary().schemas.values()}
        topics = {c.topic: c for c in reader.get_summary().channels.values()}
        images = [
            json.loads(m.data) for _, c, m in reader.iter_messages(topics=["/camera/left/image"])
        ]
    assert {
        "foxglove.CompressedImage",
        "foxglove.PoseInFrame",
        "foxglove.CameraCalibration",
    } <= schemas
    assert all(c.message_encoding == "json" for c in topics.values())
    assert images[0]["format"] == "png" and images[0]["timestamp"] == {"sec": 0, "nsec": 50_000_000}
    assert set(images[0]) == {"timestamp", "frame_id", "data", "format"}
    assert images[0]["frame_id"] == "cam_left"
    assert "/stack/pose/mcl" in topics


def test_a_file_cut_at_any_byte_reads_up_to_its_last_complete_message(tmp_path):
    path = tmp_path / "a.mcap"
    write_small(path)
    data = path.read_bytes()
    full, complete = read_messages(path)
    assert complete
    ends = []  # where each message's record ends, found from the full file's structure
    previous = 0
    for n in range(8, len(data)):
        got, complete = read_messages(data[:n])
        assert not complete
        assert got == full[: len(got)]  # a prefix, never a garbled message
        assert len(got) >= previous  # more file, never fewer messages
        if len(got) > previous:
            ends.append(n)
        previous = len(got)
    assert previous == len(full)  # the cut before the footer's end still has every message
    assert len(ends) >= 5


@pytest.mark.parametrize("behind", [True, False])
def test_messages_are_on_disk_as_they_are_written(tmp_path, behind):
    path = tmp_path / "a.mcap"
    rec = RunRecorder(path, behind=behind)
    rec.run(source="test", start_s=0.0, brief=None, rng_state=None, stack={})
    rec.event(
        Odometry(t_s=0.02, encoder_count=0, distance_m=0.0, speed_mps=0.0, yaw_rate_radps=0.0)
    )
    rec.tick(0.02, 0)  # flushed (behind the loop: once written): a power cut now keeps both
    if behind:
        rec.drain()
    got, complete = read_messages(path)
    assert not complete and [t for t, _, _ in got] == [
        "/ballbot/run",
        "/hal/odometry",
        "/stack/tick",
    ]
    rec.close()


def test_lz4_chunks_read_back_and_a_cut_one_loses_only_its_last_chunk(tmp_path):
    path = tmp_path / "a.mcap"
    write_small(path, compression="lz4")
    full, complete = read_messages(path)
    assert complete and len(full) > 5
    data = path.read_bytes()
    (tmp_path / "cut.mcap").write_bytes(data[: len(data) - 40])
    got, complete = read_messages(tmp_path / "cut.mcap")
    assert not complete and got == full[: len(got)]


def test_not_a_recording_is_refused(tmp_path):
    (tmp_path / "x.mcap").write_bytes(b"hello world, not mcap")
    with pytest.raises(RunLogError, match="not an MCAP file"):
        read_run_log(tmp_path / "x.mcap")


@pytest.mark.parametrize("path", sorted(SCENARIOS.glob("*.toml")), ids=lambda p: p.stem)
def test_every_shipped_brief_survives_the_codec_exactly(path):
    brief = load_scenario(path).brief()
    again = decode(json.loads(json.dumps(encode(brief))))
    assert pickle.dumps(again) == pickle.dumps(brief)


def test_the_codec_keeps_floats_arrays_and_refuses_foreign_classes():
    values = {"x": (math.nextafter(1.0, 2.0), -0.0, math.inf), "a": np.arange(6.0).reshape(2, 3)}
    again = decode(json.loads(json.dumps(encode(values))))
    assert again["x"][0] == math.nextafter(1.0, 2.0) and math.copysign(1, again["x"][1]) == -1
    assert again["x"][2] == math.inf and np.array_equal(again["a"], values["a"])
    with pytest.raises(ValueCodecError, match="only ballbot"):
        decode({"__dataclass__": "os:system", "fields": {}})
    with pytest.raises(TypeError):
        encode({1, 2})


def test_written_behind_the_loop_or_not_the_file_is_the_same(tmp_path):
    paths = []
    for behind in (True, False):
        path = tmp_path / f"{behind}.mcap"
        rec = RunRecorder(path, behind=behind)
        rec.run(source="test", start_s=0.0, brief=None, rng_state=None, stack={})
        for k in range(40):
            rec.event(small_frame(0.05 * k, k))
            rec.tick(0.05 * k, k)
        rec.close()
        paths.append(path)
    assert paths[0].read_bytes() == paths[1].read_bytes()


def test_an_image_changed_after_it_was_handed_over_is_recorded_as_it_was(tmp_path):
    """The camera may fill the same buffer with its next frame while the worker encodes."""
    rec = RunRecorder(tmp_path / "a.mcap")
    rec.run(source="test", start_s=0.0, brief=None, rng_state=None, stack={})
    frame = small_frame(0.05, 1)
    was = frame.left.copy()
    rec.event(frame)
    frame.left[:] = 0
    rec.close()
    (got,) = read_run_log(tmp_path / "a.mcap").items
    assert np.array_equal(got.left, was)


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="needs Linux's /dev/full")
def test_a_write_that_fails_behind_the_loop_raises_its_error_at_the_next_call():
    rec = RunRecorder("/dev/full")  # every flush: ENOSPC, no space left on the device
    rec.run(source="test", start_s=0.0, brief=None, rng_state=None, stack={})
    rec.tick(0.0, 0)
    with pytest.raises(OSError, match="No space left"):
        rec.drain()
    with pytest.raises(RuntimeError, match="failed earlier"):
        rec.tick(0.1, 1)  # nothing more is written
    rec.close()  # the file closed; the error was raised once
