"""The serial link: codec throughput, pty round trips, odometry jitter, firmware-in-the-loop cost.

    python benchmarks/serial_link.py --json out/bench/serial_link.json [--repeats 5]

- encode / decode throughput of ODOMETRY frames (the busiest message), frames per second;
- round-trip latency over a pty: raw bytes echoed by a thread, and PING/PONG with the firmware
  emulator running in real time in its own process (this includes waiting for its next 10 ms
  loop, as on the Arduino);
- odometry interval jitter as the host sees it from that real-time emulator (wall clock: the
  OS scheduler's), and in sim time with firmware in the loop;
- the wall-time cost of ``--hal serial`` against ``--hal direct`` on drive_square, same process.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import threading
import time
import tty
from pathlib import Path

import numpy as np
from report import write_json

from ballbot.hal import protocol
from ballbot.hal.messages import DriveCommand, Odometry
from ballbot.hal.serial_robot import SerialRobot, SerialRobotConfig
from ballbot.mission.script import ScriptedDriver
from ballbot.scenario import load_scenario
from sim.runner import run_scenario, seed_streams, sim_robot_config  # sets MUJOCO_GL=egl
from sim.scene import compile_scene
from sim.serial_sim import FirmwareInTheLoop
from sim.world import World

SCENARIO = Path(__file__).parent.parent / "scenarios" / "drive_square.toml"
ODOMETRY = protocol.Odometry(
    firmware_time_us=123456, encoder_count=4321, speed_mps=0.75, yaw_rate_radps=-0.125, flags=2
)


def codec_rates(frames: int = 20000) -> tuple[float, float]:
    """Encoded and decoded frames per second, one core."""
    start = time.perf_counter()
    stream = b"".join(protocol.encode_frame(ODOMETRY, i) for i in range(frames))
    encode = frames / (time.perf_counter() - start)
    decoder = protocol.FrameDecoder()
    start = time.perf_counter()
    decoded = decoder.feed(stream)
    decode = frames / (time.perf_counter() - start)
    assert len(decoded) == frames
    return encode, decode


def raw_pty_round_trip_ms(count: int = 500) -> float:
    """Median time for 16 bytes to go slave -> master -> (echo thread) -> slave."""
    master, slave = os.openpty()
    for fd in (master, slave):
        tty.setraw(fd)
    stop = threading.Event()

    def echo() -> None:
        while not stop.is_set():
            try:
                os.write(master, os.read(master, 64))
            except OSError:  # closed at the end of the measurement
                return

    thread = threading.Thread(target=echo, daemon=True)
    thread.start()
    times = []
    for _ in range(count):
        start = time.perf_counter()
        os.write(slave, b"x" * 16)
        received = 0
        while received < 16:
            received += len(os.read(slave, 64))
        times.append((time.perf_counter() - start) * 1e3)
    stop.set()
    os.write(slave, b"!")
    os.close(slave)
    os.close(master)
    return statistics.median(times)


def emulator_process(seconds: float = 4.0) -> dict[str, float]:
    """PING round trips and odometry intervals against the real-time emulator process."""
    process = subprocess.Popen(
        [sys.executable, "-m", "firmware_emulator", "--pty"], stdout=subprocess.PIPE, text=True
    )
    try:
        path = process.stdout.readline().split("serving ")[1].split(" ")[0]
        robot = SerialRobot(SerialRobotConfig(port=path, handshake_timeout_s=1.0))
        rng = np.random.default_rng(0)
        rtts = []
        for _ in range(100):
            # Random phase against the firmware's 10 ms loop: back-to-back pings would lock
            # onto it and always wait a whole period.
            time.sleep(float(rng.uniform(0.0, 0.01)))
            rtts.append(robot.ping())
        while robot.next_event(0.0) is not None:  # odometry queued during the pings
            pass
        arrivals, stamps = [], []
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            event = robot.next_event(0.1)
            if isinstance(event, Odometry):
                arrivals.append(time.monotonic())
                stamps.append(event.t_s)
        robot.close()
    finally:
        process.terminate()
        process.wait(timeout=5)
    intervals_ms = np.diff(arrivals) * 1e3
    rtt_ms = [r * 1e3 for r in rtts if r is not None]
    return {
        "ping_rtt_ms_median": round(statistics.median(rtt_ms), 3),
        "ping_rtt_ms_p99": round(float(np.percentile(rtt_ms, 99)), 3),
        "odometry_interval_ms_mean": round(float(intervals_ms.mean()), 3),
        "odometry_jitter_ms_std": round(float(intervals_ms.std()), 3),
        "odometry_jitter_ms_p99_abs": round(float(np.percentile(np.abs(intervals_ms - 20), 99)), 3),
        # The stamps are the firmware's clock (its micros()) mapped onto the host's.
        "odometry_stamp_interval_ms_std": round(float(np.diff(stamps).std() * 1e3), 4),
    }


def sim_jitter_ms(seconds: float = 5.0) -> float:
    """Std of odometry intervals in sim time, firmware in the loop, driving."""
    scenario = load_scenario(SCENARIO)
    rngs = seed_streams(0)
    world = World(compile_scene(scenario, rngs[0]), scenario)
    loop = FirmwareInTheLoop(world, sim_robot_config(scenario), rngs[1])
    times = []
    command = DriveCommand(speed_mps=0.5, steering_rad=0.2)
    while loop.robot.now_s() < seconds:
        event = loop.robot.next_event(0.1)
        if isinstance(event, Odometry):
            times.append(event.t_s)
            loop.robot.send_drive(command)
    loop.close()
    return float(np.std(np.diff(times)) * 1e3)


def hal_costs(repeats: int) -> dict[str, float]:
    """Median wall time of drive_square per HAL; odometry jitter in sim time through serial."""
    scenario = load_scenario(SCENARIO)
    walls: dict[str, list[float]] = {"direct": [], "serial": []}
    for _ in range(repeats):
        for hal in walls:
            result = run_scenario(
                scenario, lambda brief, rng: ScriptedDriver(brief.task.steps), hal=hal
            )
            walls[hal].append(result.wall_time_s)
    direct, serial = statistics.median(walls["direct"]), statistics.median(walls["serial"])
    return {
        "direct_wall_s": round(direct, 3),
        "serial_wall_s": round(serial, 3),
        "serial_over_direct": round(serial / direct, 2),
    }


def main(argv: list[str] | None = None) -> int:
    """Run, print the table, write JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", type=Path, required=True, help="write results here")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args(argv)

    encode, decode = codec_rates()
    results = {
        "encode_frames_per_s": round(encode),
        "decode_frames_per_s": round(decode),
        "pty_round_trip_ms": round(raw_pty_round_trip_ms(), 4),
        **emulator_process(),
        "sim_odometry_jitter_ms_std": round(sim_jitter_ms(), 6),
        **hal_costs(args.repeats),
        "repeats": args.repeats,
        "cpus": os.cpu_count(),
    }
    print(f"{'key':<30} {'value':>12}")
    for key, value in results.items():
        print(f"{key:<30} {value:>12}")
    write_json(args.json, results)
    return 0


if __name__ == "__main__":
    sys.exit(main())
