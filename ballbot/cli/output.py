"""What the ``ballbot`` command writes: JSON and PNG files, progress lines, numbers."""

from __future__ import annotations

import contextlib
import json
import os
import sys
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any, TextIO

from ballbot.cli.errors import CliError

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg")  # the images the command reads and writes


def write_json(path: Path, data: dict[str, Any]) -> None:
    """Write ``data`` as indented JSON, making the folder; a CliError if it cannot.

    The file is written whole or not at all: a full disk leaves the previous one as it was.
    """
    write_text(path, json.dumps(data, indent=2) + "\n")


def write_text(path: Path, text: str) -> None:
    """Write UTF-8 ``text``, making the folder, whole or not at all; a CliError if it cannot."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with atomic_path(path) as partial:
            partial.write_text(text, encoding="utf-8")
    except OSError as error:
        raise CliError(f"cannot write {path}: {error.strerror or error}") from None


def write_png(path: Path, image: Any) -> None:
    """Write a BGR image, making the folder, whole or not at all; a CliError if it cannot."""
    import cv2  # noqa: PLC0415 - only the commands that draw need it

    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with atomic_path(path) as partial:
            if not cv2.imwrite(str(partial), image):
                raise OSError(f"OpenCV could not write {path.suffix or 'the image'}")
    except (OSError, cv2.error) as error:
        said = " ".join(str(getattr(error, "strerror", None) or error).split())  # OpenCV's: lines
        raise CliError(f"cannot write {path}: {said}") from None


@contextlib.contextmanager
def atomic_path(path: Path) -> Iterator[Path]:
    """A temporary path beside ``path`` (same suffix) that becomes ``path`` if all goes well.

    On any exception the temporary file is removed and ``path`` is left as it was.
    """
    if path.exists() and not path.is_file():
        raise OSError(f"{path} is not a regular file (a device, a FIFO): refusing to replace it")
    partial = path.with_name(f".{path.stem}.{os.getpid()}.partial{path.suffix}")
    try:
        yield partial
        os.replace(partial, path)
    finally:
        partial.unlink(missing_ok=True)


def check_outputs(
    inputs: Sequence[Path | None],
    outputs: Sequence[Path | None],
    images: Sequence[Path | None] = (),
) -> None:
    """Refuse outputs that would overwrite an input or each other, or cannot be written.

    Checked before any work: a folder, a device or a FIFO where a file is to go, a folder
    that cannot be made or written in; ``images`` must also have an image's suffix.
    """
    seen: dict[Path, Path] = {}
    resolved_inputs = {_resolved(p): p for p in inputs if p is not None}
    for output in (o for o in [*outputs, *images] if o is not None):
        key = _resolved(output)
        if key in resolved_inputs:
            raise CliError(f"{output}: refusing to write over the input {resolved_inputs[key]}")
        if key in seen:
            raise CliError(f"{output}: two outputs would be written to the same file")
        seen[key] = output
        if output.is_dir():
            raise CliError(f"{output}: is a folder; give a file name")
        if output.exists() and not output.is_file():
            raise CliError(f"{output}: a device or a FIFO, not a file: refusing to replace it")
        check_folder(output.parent)
    for image in (i for i in images if i is not None):
        if image.suffix.lower() not in IMAGE_SUFFIXES:
            raise CliError(f"{image}: an image is written as {', '.join(IMAGE_SUFFIXES)}")


def check_folder(folder: Path) -> None:
    """Make ``folder`` if needed and check that files can be written in it; a CliError if not."""
    if folder.exists() and not folder.is_dir():
        raise CliError(f"cannot make folder {folder}: not a folder (a file or a device is there)")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise CliError(f"cannot make folder {folder}: {error.strerror or error}") from None
    if not os.access(folder, os.W_OK | os.X_OK):
        raise CliError(f"cannot write in folder {folder}: permission denied")


def unique_names(paths: Sequence[Path], suffix: str) -> list[str]:
    """One output file name per input, unique even where inputs share a name.

    ``a/x.toml`` alone gives ``x<suffix>``; beside ``b/x.toml`` they give ``a_x<suffix>`` and
    ``b_x<suffix>``; names that still clash get a number (``x.2<suffix>``).
    """
    stems = [p.stem for p in paths]
    names = [
        f"{p.resolve().parent.name}_{p.stem}" if stems.count(p.stem) > 1 else p.stem for p in paths
    ]
    counts: dict[str, int] = {}
    unique = []
    for name in names:
        counts[name] = counts.get(name, 0) + 1
        unique.append(name if counts[name] == 1 else f"{name}.{counts[name]}")
    return [f"{name}{suffix}" for name in unique]


def _resolved(path: Path) -> Path:
    try:
        return path.resolve()
    except OSError:
        return path.absolute()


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
        self._width = 0

    def __call__(self, progress: Any) -> None:
        """Show one progress value (``sim_time_s``, ``duration_s``, ``real_time_factor``).

        A ``status`` (the mission's, in a few words) follows, if it has one; on a terminal the
        line is padded so a shorter one overwrites a longer.
        """
        line = (
            f"  sim {progress.sim_time_s:6.1f} / {progress.duration_s:.1f} s   "
            f"{progress.real_time_factor:5.1f}x real time"
        )
        status = getattr(progress, "status", "")
        if status:
            line += f"   {status}"
        if self._tty:
            line = line.ljust(self._width)
            self._width = len(line)
        self._stream.write(("\r" + line) if self._tty else (line + "\n"))
        self._stream.flush()
        self._shown = True

    def done(self) -> None:
        """End the line in place, if one was shown."""
        if self._shown and self._tty:
            self._stream.write("\n")
