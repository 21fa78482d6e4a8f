"""What the ``ballbot`` command writes: JSON and PNG files, progress lines, numbers."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any, TextIO

from ballbot.cli.errors import CliError


def write_json(path: Path, data: dict[str, Any]) -> None:
    """Write ``data`` as indented JSON, making the folder; a CliError if it cannot."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")
    except OSError as error:
        raise CliError(f"cannot write report {path}: {error.strerror}") from None


def write_png(path: Path, image: Any) -> None:
    """Write a BGR image, making the folder; a CliError if it cannot."""
    import cv2  # noqa: PLC0415 - only the commands that draw need it

    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        written = cv2.imwrite(str(path), image)
    except (OSError, cv2.error):
        written = False
    if not written:
        raise CliError(f"cannot write {path}")


def fmt(value: float | None) -> str:
    """A report's number for people: four significant digits, n/a for none."""
    return "n/a" if value is None else f"{value:.4g}"


class ProgressLine:
    """Prints sim time and real-time factor to stderr while a run goes on.

    On a terminal the line is rewritten in place; elsewhere (a CI log) one line per call.
    """

    def __init__(self, stream: TextIO = sys.stderr) -> None:
        self._stream = stream
        self._tty = hasattr(stream, "isatty") and stream.isatty()
        self._shown = False

    def __call__(self, progress: Any) -> None:
        """Show one progress value (``sim_time_s``, ``duration_s``, ``real_time_factor``)."""
        line = (
            f"  sim {progress.sim_time_s:6.1f} / {progress.duration_s:.1f} s   "
            f"{progress.real_time_factor:5.1f}x real time"
        )
        self._stream.write(("\r" + line) if self._tty else (line + "\n"))
        self._stream.flush()
        self._shown = True

    def done(self) -> None:
        """End the line in place, if one was shown."""
        if self._shown and self._tty:
            self._stream.write("\n")
