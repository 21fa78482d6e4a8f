"""The C firmware's binary on simavr's ATmega2560, behind the same seams as ``Firmware``.

``AvrFirmware`` drives ``firmware/build/ballbot-sim`` (the harness on libsimavr, built by
``make firmware``) over a pipe, one control period per ``step``, in lock-step with the board:

- the board has already advanced to t_k (the tick's time); the harness is at t_{k-1} + phase;
- ``step`` tells it: run one period (to t_k + phase), step the encoder's quadrature to the
  board's count within the part before the tick at t_k (so the tick samples the count the
  board has at t_k, as ``Firmware`` does), the gyro reads the board's yaw rate, the ADC the
  battery, and these bytes from the host join the line (at most what the line carries in a
  period: a host writing faster finds its writes backing up, as on a real port);
- it answers with the pins, half a tick after the tick: servo pulse widths and the motor's PWM
  from the timers that make them, the relay and direction pins, and what USART0 sent, which
  goes to the host's end of the line.

So the host reads at t_k what the tick at t_k sent, and the board runs the period after t_k
on what that tick set: the timing of ``Firmware`` on ``VirtualHost``, with the real binary's
resolution (0.5 us servo counts, 1/800 PWM steps, the servo frames' 20 ms). A passive monitor
decodes both directions of the line (``ballbot.hal.protocol``, as a logic analyser would) for
what only the wire shows: watchdog trips, the firmware's counters from its STATUS.
"""

from __future__ import annotations

import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

from ballbot.hal.protocol import ResetCause
from firmware_emulator import mega

BUILD = Path(__file__).resolve().parent.parent / "firmware" / "build"
ELF = BUILD / "ballbot.elf"
HARNESS = BUILD / "ballbot-sim"
# The pins are read half a tick after the tick: the tick's work (at most a few thousand
# cycles, benchmarks/firmware.py) is long done, and the encoder's edges have the half before.
PHASE_S = 0.005
_RESET_FLAGS = {
    ResetCause.POWER_ON: "por",
    ResetCause.BROWN_OUT: "bor",
    ResetCause.WATCHDOG: "wdr",
    ResetCause.SOFTWARE: "ext",
}


def reset_flag(cause: ResetCause) -> str:
    """The harness's name for the MCUSR flag a reset of this cause sets."""
    return _RESET_FLAGS[cause]


class AvrUnavailable(RuntimeError):
    """The AVR binary or its harness is missing, or cannot run."""


def toolchain_problem() -> str | None:
    """Why ``make firmware`` cannot build here, in a few words; None when it can."""
    missing = [
        tool for tool in ("avr-gcc", "avr-objcopy", "avr-size", "cc") if not shutil.which(tool)
    ]
    if missing:
        return f"{', '.join(missing)} not installed (apt-get install gcc-avr avr-libc binutils-avr)"
    if not Path("/usr/include/simavr/sim_avr.h").exists():
        return "simavr's headers are not installed (apt-get install simavr libsimavr-dev)"
    return None


def build(python: str) -> None:
    """Run ``make firmware`` (the generator runs on ``python``); AvrUnavailable if it fails."""
    problem = toolchain_problem()
    if problem is not None:
        raise AvrUnavailable(f"cannot build the AVR firmware: {problem}")
    root = BUILD.parent.parent
    done = subprocess.run(
        ["make", "--no-print-directory", "-C", str(root), "firmware", f"FW_PYTHON={python}"],
        capture_output=True,
        text=True,
    )
    if done.returncode != 0:
        raise AvrUnavailable(f"make firmware failed:\n{done.stdout}{done.stderr}")


@dataclass(frozen=True, slots=True)
class Pins:
    """What the harness reports after a step.

    Attributes:
        cycle: CPU cycles since the harness started.
        queued: host bytes still on the line.
        servos: (high, period) cycles of the steering, pan and tilt pins; period 0: no pulses.
        motor: (high, period) cycles of the motor's PWM pin.
        levels: INA, INB, top roller, top roller reverse, bottom roller.
        tick_cycles: longest control tick that ended in the step (0: none).
        decode_cycles: longest frame decode that ended in the step (0: none).
        tx: what USART0 sent.
    """

    cycle: int
    queued: int
    servos: tuple[tuple[int, int], ...]
    motor: tuple[int, int]
    levels: tuple[int, ...]
    tick_cycles: int
    decode_cycles: int
    tx: bytes


def _wave(text: str) -> tuple[int, int]:
    high, period = text.split("/")
    return int(high), int(period)


def parse_pins(line: str) -> Pins:
    """A step's answer line."""
    words = line.split()
    if not words or words[0] != "ok" or len(words) != 15:
        raise AvrUnavailable(f"the harness answered {line.strip()!r}")
    return Pins(
        cycle=int(words[1]),
        queued=int(words[2]),
        servos=tuple(_wave(w) for w in words[3:6]),
        motor=_wave(words[6]),
        levels=tuple(int(w) for w in words[7:12]),
        tick_cycles=int(words[12]),
        decode_cycles=int(words[13]),
        tx=b"" if words[14] == "-" else bytes.fromhex(words[14]),
    )


class Harness:
    """The ``ballbot-sim`` process: one command line in, one answer line out."""

    def __init__(self, elf: Path = ELF, harness: Path = HARNESS) -> None:
        for path in (elf, harness):
            if not path.exists():
                raise AvrUnavailable(f"{path} is missing: run make firmware")
        self._process = subprocess.Popen(
            [str(harness), str(elf)],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            text=True,
            bufsize=1,
        )

    def command(self, line: str) -> str:
        """Send one command; its answer."""
        if self._process.poll() is not None:
            raise AvrUnavailable(f"the harness exited ({self._process.returncode})")
        self._process.stdin.write(line + "\n")
        self._process.stdin.flush()
        answer = self._process.stdout.readline()
        if not answer.startswith("ok"):
            raise AvrUnavailable(
                f"the harness said {answer.strip() or 'nothing'!r} to {line[:40]!r}"
            )
        return answer

    def close(self) -> None:
        """Stop the process (never raises)."""
        if self._process.poll() is None:
            try:
                self._process.stdin.write("quit\n")
                self._process.stdin.close()
                self._process.wait(timeout=5)
            except (OSError, subprocess.TimeoutExpired):
                self._process.kill()
                self._process.wait()
        self._process.stdout.close()


def cycles(seconds: float) -> int:
    """CPU cycles in ``seconds``."""
    return round(seconds * mega.F_CPU_HZ)
