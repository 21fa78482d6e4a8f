"""``ballbot robot check | run`` on file-backed cameras and the firmware emulator on a pty.

The emulator runs in this process on the wall clock (as ``python -m firmware_emulator --pty``
does), with a tap on what the host sends it, so a test can say which command came last.
``robot run`` with the goto runs as a process of its own and is stopped by SIGTERM, as systemd
stops it, with systemd's notify socket and watchdog set.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import os
import select
import signal
import socket
import subprocess
import sys
import threading
import time
import tty
from pathlib import Path

import numpy as np
import pytest
import serial

from ballbot.cli import main
from ballbot.cli.replay import replay
from ballbot.cli.robot_runtime import StopSignals
from ballbot.geometry import ballbot_robot
from ballbot.hal import protocol
from ballbot.hal.calibration import ideal_rig_calibration, pinhole_intrinsics
from ballbot.hal.calibration_file import save_rig_calibration
from ballbot.telemetry.run_log import read_run_log
from firmware_emulator.__main__ import WallBoard
from firmware_emulator.firmware import Firmware
from firmware_emulator.link import FdLink

ROOT = Path(__file__).parent.parent
EXAMPLES = ROOT / "deploy" / "examples"
FILES = EXAMPLES / "robot_files.toml"
GUARD_S = 600.0  # a hang becomes a failure (a guard, not a measurement; qemu is slow)


class TappedLink:
    """The firmware's side of the line, decoding what the host sent as the firmware reads it."""

    def __init__(self, link: FdLink) -> None:
        self.link, self.decoder = link, protocol.FrameDecoder()
        self.received: list[protocol.Message] = []

    @property
    def hung_up(self) -> bool:
        return self.link.hung_up

    def read(self, max_bytes: int) -> bytes:
        data = self.link.read(max_bytes)
        self.received += [r.message for r in self.decoder.feed(data)]
        return data

    def write(self, data: bytes) -> None:
        self.link.write(data)


class WallFirmware:
    """The firmware emulator on a pty's master, ticking on the wall clock in a thread."""

    def __init__(self) -> None:
        self.master, self.slave = os.openpty()
        for fd in (self.master, self.slave):
            tty.setraw(fd)
        self.path = os.ttyname(self.slave)
        self.tap = TappedLink(FdLink(self.master))
        self.board = WallBoard()
        self.firmware = Firmware(self.board, self.tap)
        self._period_s = self.firmware.config.controller.control_period_s
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        next_tick = time.monotonic()
        while not self._stop.is_set():
            self._tick()
            next_tick += self._period_s
            self._stop.wait(max(0.0, next_tick - time.monotonic()))

    def _tick(self) -> None:
        self.firmware.step()
        self.board.advance(self._period_s)

    def drives(self) -> list[protocol.Drive]:
        return [m for m in self.tap.received if isinstance(m, protocol.Drive)]

    def drain(self) -> None:
        """Stop ticking on the clock, then read whatever the host left on the line."""
        self._stop.set()
        self._thread.join()
        for _ in range(1000):
            if not select.select([self.master], [], [], 0.0)[0]:
                break
            self._tick()
        self._tick()  # the UART's ring: the bytes read last are acted on

    def close(self) -> None:
        self._stop.set()
        self._thread.join()
        for fd in (self.master, self.slave):
            with contextlib.suppress(OSError):
                os.close(fd)


@pytest.fixture
def emulator():
    made = WallFirmware()
    yield made
    made.close()


def config_file(tmp_path: Path, replacements: dict[str, str] | None = None) -> Path:
    """The files sample, its paths made absolute, with some of its lines replaced."""
    text = FILES.read_text().replace('"robot_files/', f'"{EXAMPLES}/robot_files/')
    for old, new in (replacements or {}).items():
        assert old in text
        text = text.replace(old, new)
    path = tmp_path / "robot.toml"
    path.write_text(text)
    return path


def calibration_640(tmp_path: Path) -> Path:
    rig = ideal_rig_calibration(ballbot_robot())
    big = pinhole_intrinsics(focal_px=520.0, width_px=640, height_px=480)
    path = tmp_path / "rig640.yaml"
    save_rig_calibration(path, dataclasses.replace(rig, left=big, right=big))
    return path


def test_check_passes_on_file_cameras_and_the_emulator(emulator, capsys):
    assert main(["robot", "check", str(FILES), "--port", emulator.path]) == 0
    out = capsys.readouterr().out
    assert "robot check: all 11 checks passed" in out
    assert "5 of 5 PINGs answered" in out and "0 unpaired, 0 dropped, 0 stalls" in out
    assert "FAIL" not in out


def test_check_fails_by_name_on_a_missing_port(tmp_path, capsys):
    assert main(["robot", "check", str(FILES), "--port", str(tmp_path / "ttyNone")]) == 1
    out = capsys.readouterr().out
    (row,) = [line for line in out.splitlines() if " FAIL " in line]
    assert row.startswith("base ") and "PortNotFound" in row and "does not exist" in row
    assert "robot check: 1 problem(s): base" in out


@pytest.mark.parametrize(
    ("replace", "failed", "said"),
    [
        ({'left = "': 'left = "/nowhere/left" #'}, ["camera left"], "CameraNotFound"),
        (
            {'calibration = "': 'calibration = "CAL" #'},
            ["calibration left", "calibration right"],
            "recalibrate",
        ),
    ],
    ids=["missing camera", "calibration for 640x480"],
)
def test_check_fails_by_name_on_a_missing_camera_or_a_mismatched_calibration(
    tmp_path, emulator, capsys, replace, failed, said
):
    cal = calibration_640(tmp_path)
    replace = {k: v.replace("CAL", str(cal)) for k, v in replace.items()}
    path = config_file(tmp_path, replace)
    assert main(["robot", "check", str(path), "--port", emulator.path]) == 1
    out = capsys.readouterr().out
    rows = [line for line in out.splitlines() if " FAIL " in line]
    assert [row.split("  ")[0] for row in rows] == failed
    assert all(said in row for row in rows)


def frames_of_size(folder: Path, width: int, height: int) -> Path:
    import cv2

    folder.mkdir()
    for k in range(3):
        cv2.imwrite(str(folder / f"{k:06d}.png"), np.zeros((height, width, 3), np.uint8))
    return folder


def run_error(argv: list[str], capsys) -> str:
    assert main(argv) == 2
    captured = capsys.readouterr()
    (line,) = captured.err.strip().splitlines()
    assert line.startswith("ballbot: ") and "Traceback" not in captured.err
    return line


def test_run_says_a_missing_port_in_one_line(tmp_path, capsys):
    port = tmp_path / "ttyNone"
    line = run_error(["robot", "run", str(FILES), "--port", str(port)], capsys)
    assert f"serial port {port} does not exist" in line


def test_run_says_a_busy_port_in_one_line(emulator, capsys):
    held = serial.Serial(emulator.path, exclusive=True)
    try:
        line = run_error(["robot", "run", str(FILES), "--port", emulator.path], capsys)
    finally:
        held.close()
    assert f"serial port {emulator.path} is busy" in line


def test_run_says_a_missing_camera_a_refused_mode_and_a_wrong_calibration(tmp_path, capsys):
    small = frames_of_size(tmp_path / "small", 160, 120)
    cases = {
        'right = "': (f'right = "{tmp_path}/none" #', "camera right: no device or file"),
        'left = "': (f'left = "{small}" #', "camera left: " + f"{small} has 160x120 frames"),
        'calibration = "': (f'calibration = "{calibration_640(tmp_path)}" #', "recalibrate"),
    }
    for old, (new, said) in cases.items():
        path = config_file(tmp_path, {old: new})
        assert said in run_error(["robot", "run", str(path), "--port", "/dev/null"], capsys)


def test_run_drives_the_script_and_stops_the_car(tmp_path, emulator, capsys):
    script = (
        '[driver]\nkind = "script"\n[[driver.steps]]\nduration_s = 1.0\nspeed_mps = 0.4\n'
        "[[driver.steps]]\nduration_s = 0.5\n"
    )
    text = config_file(tmp_path).read_text()
    text = text[: text.index("[driver]")] + script + "[runtime]\nseed = 1\n"
    text = text.replace("enabled = true", "enabled = false").replace(
        'prior = "parked"\nparked_at = [-1.2, -6.6, 90.0]', 'prior = "corner"'
    )
    path = tmp_path / "script.toml"
    path.write_text(text)
    record = tmp_path / "script.mcap"
    argv = ["robot", "run", str(path), "--port", emulator.path, "--duration", "2.5"]
    assert main([*argv, "--record", str(record)]) == 0
    emulator.drain()
    drives = emulator.drives()
    assert max(d.speed_mps for d in drives) == pytest.approx(0.4)
    assert drives[-1].speed_mps == 0.0 and drives[-1].steering_rad == 0.0
    assert emulator.board.encoder_count() > 0.2 * 204  # the script drove the car
    assert "stopped   by the duration" in capsys.readouterr().out
    robot_replay, _ = replay(read_run_log(record))
    assert robot_replay.divergence is None


class NotifySocket:
    """systemd's end of ``$NOTIFY_SOCKET``: a datagram socket read as they come, in a thread."""

    def __init__(self, path: Path) -> None:
        self.path, self.said = path, []
        self._sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
        self._sock.bind(str(path))
        self._sock.settimeout(0.2)
        self._open = True
        self._thread = threading.Thread(target=self._read, daemon=True)
        self._thread.start()

    def _read(self) -> None:
        while self._open:
            with contextlib.suppress(TimeoutError):
                self.said.append(self._sock.recv(256).decode())

    def close(self) -> list[str]:
        self._open = False
        self._thread.join()
        self._sock.setblocking(False)
        with contextlib.suppress(BlockingIOError):  # what came after the thread's last read
            while True:
                self.said.append(self._sock.recv(256).decode())
        self._sock.close()
        return self.said


def read_until(process: subprocess.Popen, text: str) -> list[str]:
    """The process's output lines up to the one holding ``text`` (a guard stops a hang)."""
    lines, end = [], time.monotonic() + GUARD_S
    while time.monotonic() < end:
        if select.select([process.stdout], [], [], 1.0)[0]:
            line = process.stdout.readline()
            assert line, f"the run ended before {text!r}: {lines}"
            lines.append(line)
            if text in line:
                return lines
    raise AssertionError(f"no {text!r} in {GUARD_S} s: {lines}")


def test_run_drives_the_goto_there_and_sigterm_stops_the_car(tmp_path, emulator):
    notify = NotifySocket(tmp_path / "notify")
    record = tmp_path / "goto.mcap"
    env = {**os.environ, "NOTIFY_SOCKET": str(tmp_path / "notify"), "WATCHDOG_USEC": "400000"}
    env["PYTHONPATH"] = str(ROOT)
    command = ["robot", "run", str(FILES), "--port", emulator.path, "--record", str(record)]
    process = subprocess.Popen(
        [sys.executable, "-m", "ballbot.cli", *command],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    try:
        read_until(process, "arrived")
        process.send_signal(signal.SIGTERM)
        out, err = process.communicate(timeout=GUARD_S)
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
        said = notify.close()
    assert process.returncode == 0, err
    assert "stopped   by SIGTERM" in out and err == ""
    emulator.drain()
    drives = emulator.drives()
    assert max(d.speed_mps for d in drives) > 0.2
    assert drives[-1].speed_mps == 0.0 and drives[-1].steering_rad == 0.0
    travelled_m = math.hypot(*emulator.board.pose[:2])
    # The goal: 1.2 m straight on. Real time on both sides: on a loaded machine (the suite's
    # other worker) the stack's late commands let the car run on (0.25 m over, measured).
    assert travelled_m == pytest.approx(1.2, abs=0.4)
    assert said[0] == "READY=1" and said[-1] == "STOPPING=1"
    assert said.count("WATCHDOG=1") >= 2 and set(said[1:-1]) == {"WATCHDOG=1"}
    robot_replay, report = replay(read_run_log(record))
    assert robot_replay.divergence is None and report["commands"] > 50


def test_sigterm_and_sigint_ask_to_stop_and_the_handlers_come_back():
    before = signal.getsignal(signal.SIGTERM)
    with StopSignals() as stop:
        assert not stop.requested()
        os.kill(os.getpid(), signal.SIGTERM)
        assert stop.requested() and stop.received == "SIGTERM"
        with pytest.raises(KeyboardInterrupt):  # a second Ctrl-C does not wait for the loop
            os.kill(os.getpid(), signal.SIGINT)
    assert signal.getsignal(signal.SIGTERM) is before
