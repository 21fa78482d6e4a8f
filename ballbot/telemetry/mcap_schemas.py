"""The channels of a run's MCAP recording: topics, schemas (JSON Schema), message encoding.

Every message is JSON (MCAP's ``json`` encoding) with a JSON Schema, so any MCAP tool reads
it. Images, poses and calibrations use Foxglove's well-known schemas
(``foxglove.CompressedImage``, ``foxglove.PoseInFrame``, ``foxglove.CameraCalibration``:
https://docs.foxglove.dev/docs/visualization/message-schemas), so Foxglove opens the file as it
is; the rest are the HAL's and the stack's own (``ballbot.*``), one per message type, their
fields the messages' own, SI units in the names. Times are the HAL clock's: each message's
``log_time`` is ``t_s`` in nanoseconds, and Foxglove's ``timestamp`` is the same time.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import ballbot.transcendental as tm

FORMAT_VERSION = 1  # the recording's layout; a replay refuses another


@dataclass(frozen=True, slots=True)
class Channel:
    """A topic and the schema of its messages."""

    topic: str
    schema_name: str
    schema: dict[str, Any]


def _object(title: str, description: str, **properties: Any) -> dict[str, Any]:
    return {
        "title": title,
        "description": description,
        "type": "object",
        "properties": properties,
    }


NUMBER = {"type": "number"}
INTEGER = {"type": "integer"}
STRING = {"type": "string"}
BOOLEAN = {"type": "boolean"}
ANY = {}  # a value in ballbot.telemetry.value_codec's form
TIME = _object(
    "time",
    "HAL clock time",
    sec={"type": "integer", "minimum": 0},
    nsec={"type": "integer", "minimum": 0, "maximum": 999999999},
)
VECTOR3 = _object("foxglove.Vector3", "a vector", x=NUMBER, y=NUMBER, z=NUMBER)
QUATERNION = _object("foxglove.Quaternion", "a rotation", x=NUMBER, y=NUMBER, z=NUMBER, w=NUMBER)
POSE3 = {"type": "array", "items": NUMBER, "minItems": 3, "maxItems": 3}  # x_m, y_m, theta_rad

COMPRESSED_IMAGE = _object(
    "foxglove.CompressedImage",
    "A compressed image (here PNG: lossless, so a replay sees the very pixels)",
    timestamp=TIME,
    frame_id=STRING,
    data={"type": "string", "contentEncoding": "base64"},
    format=STRING,
)
POSE_IN_FRAME = _object(
    "foxglove.PoseInFrame",
    "A timestamped pose in a named coordinate frame",
    timestamp=TIME,
    frame_id=STRING,
    pose=_object("foxglove.Pose", "a pose", position=VECTOR3, orientation=QUATERNION),
)
CAMERA_CALIBRATION = _object(
    "foxglove.CameraCalibration",
    "Camera calibration parameters (plumb_bob: OpenCV's k1, k2, p1, p2, k3)",
    timestamp=TIME,
    frame_id=STRING,
    width=INTEGER,
    height=INTEGER,
    distortion_model=STRING,
    D={"type": "array", "items": NUMBER},
    K={"type": "array", "items": NUMBER, "minItems": 9, "maxItems": 9},
    R={"type": "array", "items": NUMBER, "minItems": 9, "maxItems": 9},
    P={"type": "array", "items": NUMBER, "minItems": 12, "maxItems": 12},
)
DRIVE = _object(
    "ballbot.DriveCommand",
    "a drive command",
    speed_mps=NUMBER,
    steering_rad=NUMBER,
    pickup={"type": "string", "enum": ["off", "intake", "eject"]},
)
MOUNT = _object("ballbot.MountCommand", "a mount setpoint", pan_rad=NUMBER, tilt_rad=NUMBER)

RUN = Channel(
    "/ballbot/run",
    "ballbot.Run",
    _object(
        "ballbot.Run",
        "What the stack was made from: the Brief, its generator's state, the start time",
        format_version=INTEGER,
        source=STRING,
        start_s=NUMBER,
        brief=ANY,
        rng_state=ANY,
        stack=ANY,
    ),
)
RIG = Channel(
    "/ballbot/rig",
    "ballbot.Rig",
    _object(
        "ballbot.Rig",
        "The robot as the stack saw it: the rig's calibration and the command limits",
        t_s=NUMBER,
        calibration=ANY,
        limits=ANY,
    ),
)
ODOMETRY = Channel(
    "/hal/odometry",
    "ballbot.Odometry",
    _object(
        "ballbot.Odometry",
        "A base-controller reading (encoder and gyro yaw rate), as the stack got it",
        t_s=NUMBER,
        encoder_count=INTEGER,
        distance_m=NUMBER,
        speed_mps=NUMBER,
        yaw_rate_radps=NUMBER,
    ),
)
MOCAP = Channel(
    "/hal/mocap",
    "ballbot.MocapPose",
    _object("ballbot.MocapPose", "A motion-capture pose (the twin only)", t_s=NUMBER, pose=POSE3),
)
LEFT_IMAGE = Channel("/camera/left/image", "foxglove.CompressedImage", COMPRESSED_IMAGE)
RIGHT_IMAGE = Channel("/camera/right/image", "foxglove.CompressedImage", COMPRESSED_IMAGE)
STEREO = Channel(
    "/hal/stereo_frame",
    "ballbot.StereoFrame",
    _object(
        "ballbot.StereoFrame",
        "A stereo pair's time and mount angles; its images are the two just before it",
        t_s=NUMBER,
        pan_rad=NUMBER,
        tilt_rad=NUMBER,
        width_px=INTEGER,
        height_px=INTEGER,
    ),
)
LEFT_CALIBRATION = Channel(
    "/camera/left/calibration", "foxglove.CameraCalibration", CAMERA_CALIBRATION
)
RIGHT_CALIBRATION = Channel(
    "/camera/right/calibration", "foxglove.CameraCalibration", CAMERA_CALIBRATION
)
TICK = Channel(
    "/stack/tick",
    "ballbot.Tick",
    _object(
        "ballbot.Tick",
        "The loop's clock as handed to the stack after each poll (event or none)",
        t_s=NUMBER,
        poll=INTEGER,
    ),
)
DRIVE_SENT = Channel(
    "/stack/drive",
    "ballbot.DriveSent",
    _object(
        "ballbot.DriveSent",
        "A drive command the stack sent, and what the robot applied after limits",
        t_s=NUMBER,
        poll=INTEGER,
        sent=DRIVE,
        applied=DRIVE,
    ),
)
MOUNT_SENT = Channel(
    "/stack/mount",
    "ballbot.MountSent",
    _object(
        "ballbot.MountSent",
        "A mount setpoint the stack sent, and what the robot applied after limits",
        t_s=NUMBER,
        poll=INTEGER,
        sent=MOUNT,
        applied=MOUNT,
    ),
)
ESTIMATES = Channel(
    "/stack/estimates",
    "ballbot.PoseEstimates",
    _object(
        "ballbot.PoseEstimates",
        "What each of the stack's pose estimators believes (after each stereo frame)",
        t_s=NUMBER,
        estimates={
            "type": "object",
            "additionalProperties": _object(
                "ballbot.PoseEstimate",
                "one estimator's belief",
                pose={"type": ["array", "null"], "items": NUMBER},
                localized=BOOLEAN,
                n_modes=INTEGER,
                quality={"type": ["number", "null"]},
            ),
        },
    ),
)
MISSION = Channel(
    "/stack/mission",
    "ballbot.MissionStatus",
    _object(
        "ballbot.MissionStatus",
        "What the mission says it is doing (on each change)",
        t_s=NUMBER,
        phase=STRING,
        branch=STRING,
        target_m={"type": ["array", "null"], "items": NUMBER},
        carrying=INTEGER,
        delivered=INTEGER,
        gave_up=INTEGER,
        known=INTEGER,
        attempts=INTEGER,
        note=STRING,
    ),
)


def estimate_channel(name: str) -> Channel:
    """The ``foxglove.PoseInFrame`` channel of one estimator (``/stack/pose/mcl``)."""
    return Channel(f"/stack/pose/{name}", "foxglove.PoseInFrame", POSE_IN_FRAME)


CHANNELS = (
    RUN,
    RIG,
    LEFT_CALIBRATION,
    RIGHT_CALIBRATION,
    ODOMETRY,
    MOCAP,
    LEFT_IMAGE,
    RIGHT_IMAGE,
    STEREO,
    TICK,
    DRIVE_SENT,
    MOUNT_SENT,
    ESTIMATES,
    MISSION,
)


def nanoseconds(t_s: float) -> int:
    """A HAL-clock time as MCAP's log time (ns; a clock before 0 is logged at 0)."""
    return max(0, round(t_s * 1e9))


def timestamp(t_s: float) -> dict[str, int]:
    """A HAL-clock time as Foxglove's ``{sec, nsec}``."""
    ns = nanoseconds(t_s)
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def pose_in_frame(t_s: float, pose: tuple[float, float, float]) -> dict[str, Any]:
    """A planar pose (x_m, y_m, theta_rad) in the court frame as ``foxglove.PoseInFrame``."""
    x, y, theta = pose
    return {
        "timestamp": timestamp(t_s),
        "frame_id": "court",
        "pose": {
            "position": {"x": x, "y": y, "z": 0.0},
            "orientation": {"x": 0.0, "y": 0.0, "z": tm.sin(theta / 2), "w": tm.cos(theta / 2)},
        },
    }
