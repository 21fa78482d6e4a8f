"""The C firmware: its size, its worst-case cycles, simavr's speed, and --hal avr's cost.

    python benchmarks/firmware.py --json out/bench/firmware.json

- flash and RAM use of firmware/build/ballbot.elf (of the ATmega2560's 256 KB and 8 KB);
- worst-case cycles of one control tick and of decoding one frame, from simavr's cycle
  counter (the timing pins' pulses, firmware_emulator/mega.py), under a 3 s flood of PINGs,
  MOUNTs and line noise on a driving car, against the 160000 cycles of a 10 ms tick;
- simavr's speed: simulated seconds per wall second on the kinematic board;
- drive_square's wall time with --hal avr against --hal serial and direct, same process.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

from report import print_table, write_json

from ballbot.hal import protocol
from ballbot.mission.script import ScriptedDriver
from ballbot.scenario import load_scenario
from firmware_emulator import avr, mega
from firmware_emulator.avr_firmware import AvrFirmware
from firmware_emulator.board import KinematicBoard
from firmware_emulator.link import MemoryLine
from sim.runner import run_scenario  # sets MUJOCO_GL=egl

SCENARIO = Path(__file__).parent.parent / "scenarios" / "drive_square.toml"
FLASH_BYTES, RAM_BYTES = 256 * 1024, 8 * 1024
TICK_CYCLES = round(mega.F_CPU_HZ * 0.01)


def sizes() -> dict[str, int]:
    """Flash (.text + .data) and RAM (.data + .bss + .noinit) bytes, from avr-size."""
    out = subprocess.run(["avr-size", "-A", str(avr.ELF)], capture_output=True, text=True).stdout
    section = {
        w[0]: int(w[1])
        for w in (line.split() for line in out.splitlines())
        if len(w) >= 2 and w[1].isdigit()
    }
    flash = section.get(".text", 0) + section.get(".data", 0)
    ram = section.get(".data", 0) + section.get(".bss", 0) + section.get(".noinit", 0)
    return {"flash_bytes": flash, "ram_bytes": ram}


def worst_cycles(seconds: float = 3.0) -> dict[str, float]:
    """Worst tick and frame decode under a flood, and simavr's speed."""
    line, board = MemoryLine(), KinematicBoard()
    firmware = AvrFirmware(board, line)
    flood = [protocol.Ping(nonce=i) for i in range(4)] + [protocol.Mount(pan_rad=0.2, tilt_rad=0.1)]
    line.send(protocol.Hello())
    start = time.perf_counter()
    steps = round(seconds / 0.01)
    for i in range(steps):
        line.send(protocol.Drive(speed_mps=1.0, steering_rad=0.1))
        for message in flood if i > 10 else ():
            line.send(message)
        line.to_firmware += b"\x17\x42 line noise"
        board.advance(0.01)
        firmware.step()
        line.received()
    wall = time.perf_counter() - start
    firmware.close()
    return {
        "tick_cycles_worst": firmware.tick_cycles_max,
        "tick_fraction_of_period": firmware.tick_cycles_max / TICK_CYCLES,
        "decode_cycles_worst": firmware.decode_cycles_max,
        "simavr_sim_s_per_wall_s": seconds / wall,
    }


def drive_square_wall_s() -> dict[str, float]:
    """Wall time of drive_square per HAL, one after the other in this process."""
    scenario = load_scenario(SCENARIO)
    out = {}
    for hal in ("direct", "serial", "avr"):
        start = time.perf_counter()
        run_scenario(scenario, lambda brief, rng: ScriptedDriver(brief.task.steps), hal=hal)
        out[f"drive_square_{hal}_wall_s"] = time.perf_counter() - start
    out["avr_over_serial"] = out["drive_square_avr_wall_s"] / out["drive_square_serial_wall_s"]
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", type=Path, required=True, help="where to write the results")
    args = parser.parse_args()
    avr.build(sys.executable)
    results = {**sizes(), **worst_cycles(), **drive_square_wall_s()}
    results["flash_fraction"] = results["flash_bytes"] / FLASH_BYTES
    results["ram_fraction"] = results["ram_bytes"] / RAM_BYTES
    print_table(results, {"tick_fraction_of_period": ("<", 0.5), "ram_fraction": ("<", 0.5)})
    write_json(args.json, results)
    return 0


if __name__ == "__main__":
    sys.exit(main())
