"""``--record FILE.mcap``: the stack's run written down as it goes (``sim run``, ``robot run``).

The recorder (``ballbot.telemetry.run_log.RunRecorder``) is handed to the driver factory
(``ballbot.mission.recording.recording_factory``), which writes what the stack is made from
and wraps the driver it makes; ``ballbot replay`` reads the file back.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ballbot.cli.errors import CliError
from ballbot.mission.recording import recording_factory
from ballbot.telemetry.run_log import COMPRESSIONS, RunRecorder


def open_recorder(path: Path, compression: str) -> RunRecorder:
    """An MCAP recorder into ``path`` (its folder made), or a CliError naming it."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        return RunRecorder(path, compression=compression)
    except OSError as error:
        raise CliError(f"cannot write recording {path}: {error.strerror or error}") from None


def recorded(
    driver: Any, path: Path | None, compression: str, *, source: str, stack: dict[str, Any]
) -> tuple[Any, RunRecorder | None]:
    """The driver factory, recording into ``path`` if given, and the recorder (None: none).

    Args:
        driver: builds the stack's driver from a brief and a generator.
        path: the recording (None: none).
        compression: ``none`` or ``lz4``.
        source: where the run happens (``sim``, ``robot``).
        stack: how ``driver`` builds the stack besides the brief and the generator (the
            composition's options: ``start_s``, ``planner_timeout_s``).
    """
    if path is None:
        return driver, None
    recorder = open_recorder(path, compression)
    return recording_factory(driver, recorder, source=source, stack=stack), recorder


def add_record_arguments(parser: argparse.ArgumentParser) -> None:
    """``--record FILE.mcap`` and ``--record-compression``."""
    parser.add_argument(
        "--record",
        metavar="FILE.mcap",
        help="record every HAL event the stack consumes and every command it sends (MCAP, "
        "Foxglove opens it); ballbot replay checks a fresh stack sends the same",
    )
    parser.add_argument(
        "--record-compression",
        choices=COMPRESSIONS,
        default=None,
        help="none (a file cut off anywhere reads up to its last message) or lz4 (chunks: "
        "smaller, a cut file reads up to its last chunk); default none",
    )
