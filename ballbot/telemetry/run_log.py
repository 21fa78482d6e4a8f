"""A run's MCAP recording: every HAL event the stack consumed and every command it sent.

``RunRecorder`` writes, in the order the stack saw them: what it was made from (the Brief,
its generator's state), the robot it was handed (calibration, limits), each event (odometry,
motion capture, stereo frames with PNG images: lossless, ``ballbot.telemetry.png``), each tick
of the loop's clock, each command sent with what was applied, and after each frame its
estimates and the mission's status. ``read_run_log`` reads it back in that order into HAL messages.

By default the file is unchunked, each message a record of its own flushed at every tick (by the
worker thread that writes behind the loop, once it has caught up: ``RunRecorder.drain``), so a
file cut off at any byte (power lost on the robot) reads up to its last complete message;
``compression="lz4"`` groups messages in LZ4-compressed chunks (smaller; a cut file then reads
up to its last complete chunk). No zstandard: the robot's Python has none. Channels and
schemas: ``ballbot.telemetry.mcap_schemas``.
"""

from __future__ import annotations

import base64
import contextlib
import functools
import io
import json
import struct
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO

import cv2
import numpy as np
from mcap.exceptions import McapError
from mcap.records import Channel as McapChannel
from mcap.records import Message
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

from ballbot.hal.calibration import CameraIntrinsics, RigCalibration
from ballbot.hal.messages import (
    DriveCommand,
    Estimator,
    Event,
    MocapPose,
    MountCommand,
    Odometry,
    Pickup,
    PoseEstimate,
    StereoFrame,
)
from ballbot.hal.robot import CommandLimits
from ballbot.telemetry import mcap_schemas as ch
from ballbot.telemetry.png import encode_png
from ballbot.telemetry.value_codec import decode, encode
from ballbot.telemetry.write_behind import WriteBehind

COMPRESSIONS = ("none", "lz4")
LZ4_CHUNK_BYTES = 256 * 1024
MCAP_MAGIC = b"\x89MCAP0\r\n"


class RunLogError(ValueError):
    """A file that is not a run recording of this format (its first messages say so)."""


def _json(data: dict[str, Any]) -> bytes:
    return json.dumps(data, separators=(",", ":"), allow_nan=False).encode()


def drive_data(cmd: DriveCommand) -> dict[str, Any]:
    """A drive command's fields."""
    return {
        "speed_mps": cmd.speed_mps,
        "steering_rad": cmd.steering_rad,
        "pickup": cmd.pickup.value,
    }


def mount_data(cmd: MountCommand) -> dict[str, Any]:
    """A mount setpoint's fields."""
    return {"pan_rad": cmd.pan_rad, "tilt_rad": cmd.tilt_rad}


def camera_calibration(t_s: float, side: str, intrinsics: CameraIntrinsics) -> dict[str, Any]:
    """One camera's intrinsics as ``foxglove.CameraCalibration`` (unrectified: R = I)."""
    k = intrinsics.camera_matrix
    return {
        "timestamp": ch.timestamp(t_s),
        "frame_id": f"cam_{side}",
        "width": intrinsics.width_px,
        "height": intrinsics.height_px,
        "distortion_model": "plumb_bob",
        "D": intrinsics.distortion.tolist(),
        "K": k.ravel().tolist(),
        "R": np.eye(3).ravel().tolist(),
        "P": np.hstack([k, np.zeros((3, 1))]).ravel().tolist(),
    }


class RunRecorder:
    """Writes a run's recording to ``path`` (MCAP, JSON messages).

    The writing is done behind the caller (``behind``): each call hands its message to a
    worker thread (``WriteBehind``), which encodes the images and writes in the order given,
    on the other core; the caller's share is building the small messages and copying the
    images. The file is the same either way. A write that fails there (a full disk) raises
    its error at the recorder's next call.

    Args:
        path: the ``.mcap`` file (replaced).
        compression: ``none`` (unchunked: a cut file loses at most its last message) or
            ``lz4`` (chunked).
        behind: write on a worker thread (False: each call writes before it returns).

    Raises:
        ValueError: an unknown compression.
        OSError: the file cannot be written.
    """

    def __init__(self, path: Path | str, *, compression: str = "none", behind: bool = True) -> None:
        if compression not in COMPRESSIONS:
            raise ValueError(f"unknown compression {compression!r}: one of {COMPRESSIONS}")
        self.path = Path(path)
        self._file: BinaryIO = open(self.path, "wb")  # noqa: SIM115 - closed in close()
        chunked = compression == "lz4"
        self._writer = Writer(
            self._file,
            chunk_size=LZ4_CHUNK_BYTES,
            compression=CompressionType.LZ4 if chunked else CompressionType.NONE,
            use_chunking=chunked,
        )
        self._writer.start(profile="", library="ballbot")
        self._channels: dict[str, int] = {}
        for channel in ch.CHANNELS:
            self._register(channel)
        self._last_mission: dict[str, Any] | None = None
        self.messages = 0
        self._behind = WriteBehind(name="recorder") if behind else None

    def _do(self, job: Callable[[], None]) -> None:
        """Run ``job`` now, or behind the caller, after the jobs before it."""
        if self._behind is None:
            job()
        else:
            self._behind.submit(job)

    def _register(self, channel: ch.Channel) -> int:
        schema_id = self._writer.register_schema(
            name=channel.schema_name, encoding="jsonschema", data=_json(channel.schema)
        )
        self._channels[channel.topic] = self._writer.register_channel(
            topic=channel.topic, message_encoding="json", schema_id=schema_id
        )
        return self._channels[channel.topic]

    def _write(self, channel: ch.Channel, t_s: float, data: dict[str, Any]) -> None:
        self._write_json(channel, t_s, _json(data))

    def _write_json(self, channel: ch.Channel, t_s: float, payload: bytes) -> None:
        self._do(functools.partial(self._add, channel, t_s, lambda: payload))

    def _write_image(self, channel: ch.Channel, t_s: float, image: np.ndarray, side: str) -> None:
        """An image, copied now (its buffer may be the camera's next frame), encoded behind."""
        copy = image.copy()
        self._do(functools.partial(self._add, channel, t_s, lambda: _png_message(t_s, copy, side)))

    def _add(self, channel: ch.Channel, t_s: float, payload: Callable[[], bytes]) -> None:
        channel_id = self._channels.get(channel.topic) or self._register(channel)
        ns = ch.nanoseconds(t_s)
        self._writer.add_message(channel_id, log_time=ns, data=payload(), publish_time=ns)
        self.messages += 1

    def run(self, *, source: str, start_s: float, brief: Any, rng_state: Any, stack: Any) -> None:
        """What the stack was made from; first, before anything else."""
        data = {
            "format_version": ch.FORMAT_VERSION,
            "source": source,
            "start_s": start_s,
            "brief": encode(brief),
            "rng_state": encode(rng_state),
            "stack": encode(stack),
        }
        self._write(ch.RUN, start_s, data)

    def rig(self, t_s: float, calibration: RigCalibration, limits: CommandLimits) -> None:
        """The robot the stack was handed: its calibration and limits (before its first event)."""
        data = {"t_s": t_s, "calibration": encode(calibration), "limits": encode(limits)}
        self._write(ch.RIG, t_s, data)
        self._write(ch.LEFT_CALIBRATION, t_s, camera_calibration(t_s, "left", calibration.left))
        self._write(ch.RIGHT_CALIBRATION, t_s, camera_calibration(t_s, "right", calibration.right))

    def event(self, event: Event) -> None:
        """A HAL event, as the stack got it (a stereo frame: its two images, then its times)."""
        if isinstance(event, Odometry):
            data = {
                "t_s": event.t_s,
                "encoder_count": event.encoder_count,
                "distance_m": event.distance_m,
                "speed_mps": event.speed_mps,
                "yaw_rate_radps": event.yaw_rate_radps,
            }
            self._write(ch.ODOMETRY, event.t_s, data)
        elif isinstance(event, StereoFrame):
            for channel, image, side in (
                (ch.LEFT_IMAGE, event.left, "left"),
                (ch.RIGHT_IMAGE, event.right, "right"),
            ):
                self._write_image(channel, event.t_s, image, side)
            height, width = event.left.shape[:2]
            data = {
                "t_s": event.t_s,
                "pan_rad": event.pan_rad,
                "tilt_rad": event.tilt_rad,
                "width_px": width,
                "height_px": height,
            }
            self._write(ch.STEREO, event.t_s, data)
        elif isinstance(event, MocapPose):
            self._write(ch.MOCAP, event.t_s, {"t_s": event.t_s, "pose": list(event.pose)})
        else:
            raise TypeError(f"not a HAL event: {type(event).__name__}")

    def tick(self, t_s: float, poll: int) -> None:
        """The loop's clock as handed to the stack after poll ``poll``; flushed to the file."""
        self._write(ch.TICK, t_s, {"t_s": t_s, "poll": poll})
        self._do(self._file.flush)

    def drive(self, t_s: float, poll: int, sent: DriveCommand, applied: DriveCommand) -> None:
        """A drive command the stack sent during poll ``poll``, and what was applied."""
        data = {"t_s": t_s, "poll": poll, "sent": drive_data(sent), "applied": drive_data(applied)}
        self._write(ch.DRIVE_SENT, t_s, data)

    def mount(self, t_s: float, poll: int, sent: MountCommand, applied: MountCommand) -> None:
        """A mount setpoint the stack sent during poll ``poll``, and what was applied."""
        data = {"t_s": t_s, "poll": poll, "sent": mount_data(sent), "applied": mount_data(applied)}
        self._write(ch.MOUNT_SENT, t_s, data)

    def estimates(self, t_s: float, estimates: dict[Estimator, PoseEstimate]) -> None:
        """The estimators' beliefs: one JSON message, and a Foxglove pose per estimator."""
        beliefs = {
            name.value: {
                "pose": None if e.pose is None else list(e.pose),
                "localized": e.localized,
                "n_modes": e.n_modes,
                "quality": e.quality,
            }
            for name, e in estimates.items()
        }
        self._write(ch.ESTIMATES, t_s, {"t_s": t_s, "estimates": beliefs})
        for name, e in estimates.items():
            if e.pose is not None:
                pose = tuple(float(v) for v in e.pose)
                self._write(ch.estimate_channel(name.value), t_s, ch.pose_in_frame(t_s, pose))

    def mission(self, t_s: float, status: Any) -> None:
        """A mission's status (``ballbot.mission.driver.MissionStatus``), when it changed."""
        data = {
            "phase": status.phase,
            "branch": status.branch,
            "target_m": None if status.target_m is None else np.asarray(status.target_m).tolist(),
            "carrying": status.carrying,
            "delivered": status.delivered,
            "gave_up": status.gave_up,
            "known": status.known,
            "attempts": status.attempts,
            "note": status.note,
        }
        if data != self._last_mission:
            self._last_mission = data
            self._write(ch.MISSION, t_s, {"t_s": t_s, **data})

    def drain(self) -> None:
        """Wait until what was handed over is written (and, to the last tick, flushed).

        Raises:
            OSError: a write failed.
        """
        if self._behind is not None:
            self._behind.drain()

    @property
    def bytes_written(self) -> int:
        """The file's length so far (everything handed to it, flushed or not)."""
        self.drain()
        return self._file.tell()

    @property
    def worker_cpu_s(self) -> float:
        """The CPU time the worker thread spent writing (0 without one), once closed."""
        return 0.0 if self._behind is None else self._behind.worker_cpu_s

    def close(self) -> None:
        """Write what is waiting, finish the file (its summary) and close it; safe twice.

        After a failed write the file is closed unfinished: the messages after it were
        dropped, and a reader takes it for what it is, a file cut off there.

        Raises:
            OSError: a write failed (the file is closed all the same).
        """
        if self._file.closed:
            return
        behind = self._behind
        try:
            if behind is not None:
                behind.close()
            if behind is None or not behind.failed:
                self._writer.finish()
        finally:
            if behind is not None and behind.failed:
                _close_quietly(self._file)
            else:
                self._file.close()


def _close_quietly(file: BinaryIO) -> None:
    """Close a file whose writing failed already (its error was raised): flushing may fail too."""
    with contextlib.suppress(OSError):
        file.close()


def _png_message(t_s: float, image: np.ndarray, side: str) -> bytes:
    """``foxglove.CompressedImage`` as JSON, put together around the PNG's base64 text.

    The base64 alphabet needs no JSON escaping, so the image is never scanned by the JSON
    encoder; the rest is the same JSON ``_json`` writes (``tests/telemetry/test_run_log.py``).
    """
    head = _json({"timestamp": ch.timestamp(t_s), "frame_id": f"cam_{side}"})
    return b"".join(
        (head[:-1], b',"data":"', base64.b64encode(encode_png(image)), b'","format":"png"}')
    )


def _png_image(message: dict[str, Any]) -> np.ndarray:
    data = np.frombuffer(base64.b64decode(message["data"]), dtype=np.uint8)
    image = cv2.imdecode(data, cv2.IMREAD_COLOR)
    if image is None:
        raise RunLogError(f"an image that is not PNG on {message.get('frame_id')}")
    return image


@dataclass(frozen=True, slots=True, kw_only=True)
class Sent:
    """A command as recorded: the poll it was sent in, what was sent, what was applied."""

    t_s: float
    poll: int
    sent: DriveCommand | MountCommand
    applied: DriveCommand | MountCommand


@dataclass(frozen=True, slots=True, kw_only=True)
class Tick:
    """The loop's clock after poll ``poll``."""

    t_s: float
    poll: int


@dataclass(slots=True, kw_only=True)
class RunLog:
    """A recording read back.

    Attributes:
        run: the ``/ballbot/run`` message, its values decoded (brief, rng_state, stack).
        calibration: the rig's calibration the stack was handed (None: none recorded).
        limits: the command limits (None: none recorded).
        items: events (HAL messages), ``Tick`` and ``Sent`` in the order they were recorded.
        complete: whether the file ended properly (False: cut off; read up to its last
            complete message).
        messages: complete messages read.
    """

    run: dict[str, Any]
    calibration: RigCalibration | None = None
    limits: CommandLimits | None = None
    items: list[Event | Tick | Sent] = field(default_factory=list)
    complete: bool = False
    messages: int = 0


def read_messages(
    source: Path | str | bytes,
) -> tuple[list[tuple[str, int, dict[str, Any]]], bool]:
    """(topic, log time ns, message) of every complete message, and whether the file ended well.

    A file cut off anywhere gives the messages before the cut, and False.

    Args:
        source: the file, or its contents.

    Raises:
        RunLogError: not an MCAP file.
        OSError: it cannot be read.
    """
    if isinstance(source, bytes):
        return _read_stream(io.BytesIO(source), "the recording")
    with open(source, "rb") as stream:
        return _read_stream(stream, str(source))


def _read_stream(stream: BinaryIO, name: str) -> tuple[list[tuple[str, int, dict[str, Any]]], bool]:
    topics: dict[int, str] = {}
    found: list[tuple[str, int, dict[str, Any]]] = []
    if stream.read(8) != MCAP_MAGIC:
        raise RunLogError(f"{name}: not an MCAP file (no MCAP magic at its start)")
    stream.seek(0)
    try:
        for record in StreamReader(stream).records:
            if isinstance(record, McapChannel):
                topics[record.id] = record.topic
            elif isinstance(record, Message) and record.channel_id in topics:
                found.append((topics[record.channel_id], record.log_time, json.loads(record.data)))
    # The file was cut: mcap says EndOfFile, or fails to unpack a short field (struct.error).
    except (McapError, ValueError, struct.error, EOFError):
        return found, False
    return found, True


def read_run_log(path: Path | str) -> RunLog:
    """A run's recording, up to its last complete message.

    Raises:
        RunLogError: not an MCAP file, no run header first, or another format version.
    """
    messages, complete = read_messages(path)
    if not messages or messages[0][0] != ch.RUN.topic:
        raise RunLogError(f"{path}: not a ballbot run recording (it does not start with its run)")
    run = dict(messages[0][2])
    if run.get("format_version") != ch.FORMAT_VERSION:
        raise RunLogError(
            f"{path}: recording format {run.get('format_version')}, this version reads "
            f"{ch.FORMAT_VERSION}"
        )
    for key in ("brief", "rng_state", "stack"):
        run[key] = decode(run[key])
    log = RunLog(run=run, complete=complete, messages=len(messages))
    images: dict[str, np.ndarray] = {}
    for topic, _, message in messages[1:]:
        _add(log, images, topic, message)
    return log


def _sent(kind: type[DriveCommand] | type[MountCommand], m: dict[str, Any]) -> Sent:
    make = _drive if kind is DriveCommand else (lambda data: MountCommand(**data))
    return Sent(t_s=m["t_s"], poll=m["poll"], sent=make(m["sent"]), applied=make(m["applied"]))


# topic -> the log item its message is (events, ticks, commands).
_ITEMS = {
    ch.ODOMETRY.topic: lambda m: Odometry(**m),
    ch.MOCAP.topic: lambda m: MocapPose(t_s=m["t_s"], pose=tuple(m["pose"])),
    ch.TICK.topic: lambda m: Tick(t_s=m["t_s"], poll=m["poll"]),
    ch.DRIVE_SENT.topic: lambda m: _sent(DriveCommand, m),
    ch.MOUNT_SENT.topic: lambda m: _sent(MountCommand, m),
}


def _add(log: RunLog, images: dict[str, np.ndarray], topic: str, m: dict[str, Any]) -> None:
    """One message into the log (an image waits for its frame's times)."""
    if topic in _ITEMS:
        log.items.append(_ITEMS[topic](m))
    elif topic in (ch.LEFT_IMAGE.topic, ch.RIGHT_IMAGE.topic):
        images[topic] = _png_image(m)
    elif topic == ch.STEREO.topic:
        left, right = images.pop(ch.LEFT_IMAGE.topic, None), images.pop(ch.RIGHT_IMAGE.topic, None)
        if left is not None and right is not None:
            log.items.append(
                StereoFrame(
                    t_s=m["t_s"],
                    left=left,
                    right=right,
                    pan_rad=m["pan_rad"],
                    tilt_rad=m["tilt_rad"],
                )
            )
    elif topic == ch.RIG.topic:
        log.calibration, log.limits = decode(m["calibration"]), decode(m["limits"])


def _drive(data: dict[str, Any]) -> DriveCommand:
    return DriveCommand(
        speed_mps=data["speed_mps"],
        steering_rad=data["steering_rad"],
        pickup=Pickup(data["pickup"]),
    )
