"""Computed tables kept in a folder between processes: the planner's ``TableStore`` on disk.

An edge of the stack (the algorithm cores do no I/O): ``ballbot plan`` passes one to the
planner, and so can the robot's own process. One ``.npz`` file per key, named by a hash of it.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import warnings
import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np


class TableFiles:
    """A folder of computed tables (``.npz``), one file per key.

    A file that cannot be read (cut short, not an archive, the wrong arrays) is computed again
    and replaced, with a warning that names it; a folder that cannot be written to is warned
    about and the tables are used from memory.
    """

    def __init__(self, folder: Path | str) -> None:
        self.folder = Path(folder)

    def path(self, kind: str, key: tuple) -> Path:
        """Where the tables of ``kind`` for ``key`` live."""
        digest = hashlib.sha256(repr((kind, key)).encode()).hexdigest()[:24]
        return self.folder / f"{kind}-{digest}.npz"

    def get(
        self,
        kind: str,
        key: tuple,
        compute: Callable[[], dict[str, np.ndarray]],
        valid: Callable[[dict[str, np.ndarray]], bool],
    ) -> dict[str, np.ndarray]:
        """The stored arrays of ``kind`` for ``key`` if ``valid``, else ``compute()``'s, stored."""
        path = self.path(kind, key)
        try:
            with np.load(path, allow_pickle=False) as data:
                arrays = {name: data[name] for name in data.files}
            if valid(arrays):
                return arrays
            warnings.warn(f"{path}: not the tables expected; computing them again", stacklevel=2)
        except (FileNotFoundError, NotADirectoryError):
            pass  # not there yet
        except (OSError, ValueError, EOFError, zipfile.BadZipFile) as error:
            warnings.warn(f"{path}: unreadable ({error}); computing it again", stacklevel=2)
        arrays = compute()
        partial = path.with_name(f"{path.name}.{os.getpid()}.part")
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
            with partial.open("wb") as out:
                np.savez(out, **arrays)
            os.replace(partial, path)  # whole or not at all, even with two writers
        except OSError as error:
            warnings.warn(f"cannot keep planner tables in {self.folder}: {error}", stacklevel=2)
            with contextlib.suppress(OSError):  # nothing written, or nowhere to write it
                partial.unlink()
        return arrays
