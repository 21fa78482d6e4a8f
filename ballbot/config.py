"""Reading TOML tables strictly: unknown keys, wrong types and out-of-range values are errors.

A typo never falls back to a default. Every error names the file, the dotted key and what was
expected, and suggests the nearest allowed key.
"""

from __future__ import annotations

import difflib
import enum
import math
import unicodedata
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any, TypeVar

E = TypeVar("E", bound=enum.Enum)
T = TypeVar("T")

_MISSING = object()


class ConfigError(ValueError):
    """A configuration file is missing, unreadable or invalid; the message says where and why."""


class UnknownKey(ConfigError):
    """A key the format does not have (a typo, or a key from another table).

    Attributes:
        key: the dotted key, as the message names it (``court.lightning``, ``balls[0].posn``).
    """

    def __init__(self, message: str, key: str) -> None:
        super().__init__(message)
        self.key = key


class SettingError(ValueError):
    """A setting that cannot work as given: which setting, what is wrong, how to fix it.

    Raised at set-up, never in the control loop. The front end that made the setting may say
    the fix in its own terms (a command-line flag for ``key``) and fall back on ``hint``.

    Args:
        problem: what is wrong, in words.
        key: the setting (a scenario key such as ``link.corruption``, a parameter's name).
        hint: how to fix it, for a caller of the Python API.
    """

    def __init__(self, problem: str, *, key: str, hint: str | None = None) -> None:
        super().__init__(problem, key, hint)
        self.problem = problem
        self.key = key
        self.hint = hint

    def __str__(self) -> str:
        return self.said(self.hint)

    def said(self, hint: str | None) -> str:
        """The problem, with ``hint`` as the fix (a front end's own words for it)."""
        return self.problem if hint is None else f"{self.problem}; {hint}"


def _is_control(char: str) -> bool:
    return unicodedata.category(char) in ("Cc", "Cf", "Zl", "Zp")


class Table:
    """A TOML table being read: each value is taken once, by name, with its type and range.

    Call ``finish()`` after reading to reject the keys nobody asked for.
    """

    def __init__(self, source: Path | str, data: dict[str, Any], prefix: str = "") -> None:
        self._source = str(source)
        self._data = data
        self._prefix = prefix
        self._read: set[str] = set()
        self._optional: set[str] = set()  # asked about with has(): allowed, if not read

    def key(self, name: str) -> str:
        """Return the dotted key of ``name`` in this table, for messages."""
        return f"{self._prefix}{name}"

    def error(self, name: str, message: str) -> ConfigError:
        """Build a ConfigError for key ``name`` that names the file and the key."""
        return ConfigError(f"{self._source}: key '{self.key(name)}': {message}")

    def _take(self, name: str, default: Any) -> Any:
        self._read.add(name)
        value = self._data.get(name, _MISSING)
        if value is _MISSING:
            if default is _MISSING:
                unread = [k for k in self._data if k not in self._read]
                typo = difflib.get_close_matches(name, unread, n=1)
                if typo:
                    raise self.error(
                        typo[0],
                        f"unknown key (did you mean '{name}'?); '{self.key(name)}' is required",
                    )
                raise ConfigError(f"{self._source}: missing required key '{self.key(name)}'")
            return default
        return value

    def number(
        self,
        name: str,
        default: Any = _MISSING,
        *,
        minimum: float | None = None,
        maximum: float | None = None,
        exclusive_minimum: bool = False,
    ) -> float:
        """Read a finite number (int or float) within [minimum, maximum]."""
        value = self._take(name, default)
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.error(name, f"expected a number, got {_describe(value)}")
        value = float(value)
        if not math.isfinite(value):
            raise self.error(name, f"expected a finite number, got {value}")
        _check_range(self, name, value, minimum, maximum, exclusive_minimum)
        return value

    def integer(
        self,
        name: str,
        default: Any = _MISSING,
        *,
        minimum: int | None = None,
        maximum: int | None = None,
    ) -> int:
        """Read an integer within [minimum, maximum]."""
        value = self._take(name, default)
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(name, f"expected an integer, got {_describe(value)}")
        _check_range(self, name, value, minimum, maximum, False)
        return value

    def raw(self, name: str, default: Any = _MISSING) -> Any:
        """Read a value of any type, as TOML gave it; the caller checks it."""
        return self._take(name, default)

    def boolean(self, name: str, default: Any = _MISSING) -> bool:
        """Read true or false."""
        value = self._take(name, default)
        if not isinstance(value, bool):
            raise self.error(name, f"expected true or false, got {_describe(value)}")
        return value

    def string(self, name: str, default: Any = _MISSING, *, lines: bool = False) -> str:
        """Read a string: one line without control characters, or several with ``lines``.

        A name with a newline, an escape or a NUL in it would break every table, log line and
        file name it is printed into.
        """
        value = self._take(name, default)
        if not isinstance(value, str):
            raise self.error(name, f"expected a string, got {_describe(value)}")
        allowed = "\n\t" if lines else ""
        bad = next((c for c in value if _is_control(c) and c not in allowed), None)
        if bad is not None:
            raise self.error(
                name, f"control character {bad!r} at {value.index(bad)}: give printable text"
            )
        return value

    def choice(
        self, name: str, enum_type: type[E], default: Any = _MISSING, what: str = "value"
    ) -> E:
        """Read a string that must be the value of one of ``enum_type``'s members."""
        value = self._take(name, default)
        if isinstance(value, enum_type):
            return value
        allowed = [str(member.value) for member in enum_type]
        if not isinstance(value, str) or value not in allowed:
            hint = _suggest(value, allowed) if isinstance(value, str) else ""
            shown = repr(value) if isinstance(value, str) else _describe(value)
            raise self.error(
                name, f"unknown {what} {shown}; expected one of {', '.join(allowed)}{hint}"
            )
        return enum_type(value)

    def numbers(self, name: str, length: int, default: Any = _MISSING) -> tuple[float, ...]:
        """Read an array of exactly ``length`` finite numbers."""
        value = self._take(name, default)
        if (
            not isinstance(value, list | tuple)
            or len(value) != length
            or not all(
                isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
                for v in value
            )
        ):
            raise self.error(name, f"expected an array of {length} numbers, got {_describe(value)}")
        return tuple(float(v) for v in value)

    def points(
        self, name: str, *, min_count: int, max_count: int = 1000
    ) -> tuple[tuple[float, float], ...]:
        """Read an array of ``min_count`` to ``max_count`` [x, y] pairs of finite numbers."""
        value = self._take(name, _MISSING)
        if isinstance(value, list) and len(value) > max_count:
            raise self.error(name, f"at most {max_count} points, got {len(value)}")
        if (
            not isinstance(value, list)
            or len(value) < min_count
            or not all(
                isinstance(p, list)
                and len(p) == 2
                and all(
                    isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
                    for v in p
                )
                for p in value
            )
        ):
            raise self.error(
                name,
                f"expected an array of at least {min_count} [x, y] number "
                f"pairs, got {_describe(value)}",
            )
        return tuple((float(p[0]), float(p[1])) for p in value)

    def rows(
        self, name: str, columns: str, *, min_count: int, max_count: int = 1000
    ) -> tuple[tuple[float, ...], ...]:
        """Read an array of ``min_count`` to ``max_count`` rows of finite numbers.

        Args:
            name: the key.
            columns: what each row holds, comma-separated (``"t_s, x, y"``): its width.
            min_count: the fewest rows.
            max_count: the most rows.
        """
        width = len(columns.split(","))
        value = self._take(name, _MISSING)
        if isinstance(value, list) and len(value) > max_count:
            raise self.error(name, f"at most {max_count} rows, got {len(value)}")
        if (
            not isinstance(value, list)
            or len(value) < min_count
            or not all(
                isinstance(row, list)
                and len(row) == width
                and all(
                    isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
                    for v in row
                )
                for row in value
            )
        ):
            least = f"at least {min_count} " if min_count else ""
            raise self.error(
                name,
                f"expected an array of {least}[{columns}] rows of numbers, got {_describe(value)}",
            )
        return tuple(tuple(float(v) for v in row) for row in value)

    def has(self, name: str) -> bool:
        """Return whether the table sets ``name`` (without reading it; it is an allowed key)."""
        self._optional.add(name)
        return name in self._data

    def strings(self, name: str, default: Any = _MISSING) -> tuple[str, ...]:
        """Read an array of strings."""
        value = self._take(name, default)
        if not isinstance(value, list | tuple) or not all(isinstance(v, str) for v in value):
            raise self.error(name, f"expected an array of strings, got {_describe(value)}")
        return tuple(value)

    def table(self, name: str, default: Any = _MISSING) -> Table:
        """Read a sub-table."""
        value = self._take(name, {} if default is not _MISSING else _MISSING)
        if not isinstance(value, dict):
            raise self.error(name, f"expected a table, got {_describe(value)}")
        return Table(self._source, value, prefix=f"{self.key(name)}.")

    def tables(
        self, name: str, read: Callable[[Table], T], *, max_count: int = 1000
    ) -> tuple[T, ...]:
        """Read at most ``max_count`` tables (``[[name]]``), each with ``read``; missing: none."""
        value = self._take(name, [])
        if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
            raise self.error(
                name, f"expected an array of tables ([[{self.key(name)}]]), got {_describe(value)}"
            )
        if len(value) > max_count:
            raise self.error(name, f"at most {max_count} tables, got {len(value)}")
        items = []
        for index, item in enumerate(value):
            sub = Table(self._source, item, prefix=f"{self.key(name)}[{index}].")
            items.append(read(sub))
            sub.finish()
        return tuple(items)

    def finish(self) -> None:
        """Raise ConfigError for the first key that was never read (a typo or an unknown key)."""
        for name in self._data:
            if name not in self._read:
                allowed = sorted(self._read | self._optional)
                said = f"unknown key; allowed: {', '.join(allowed)}{_suggest(name, allowed)}"
                raise UnknownKey(str(self.error(name, said)), self.key(name))


def _check_range(
    table: Table,
    name: str,
    value: float,
    minimum: float | None,
    maximum: float | None,
    exclusive_minimum: bool,
) -> None:
    low_bad = minimum is not None and (value <= minimum if exclusive_minimum else value < minimum)
    high_bad = maximum is not None and value > maximum
    if low_bad or high_bad:
        low = "-inf" if minimum is None else _said(minimum)
        high = "inf" if maximum is None else _said(maximum)
        bracket = "(" if exclusive_minimum else "["
        raise table.error(name, f"must be in {bracket}{low}, {high}], got {_said(value)}")


def _said(value: float) -> str:
    """A bound or a value in an error: whole numbers in full (4294967295, not 4.29497e+09)."""
    if isinstance(value, int) or (float(value).is_integer() and abs(value) < 1e15):
        return str(int(value))
    return f"{value:g}"


def _suggest(value: str, allowed: Iterable[str]) -> str:
    close = difflib.get_close_matches(value, list(allowed), n=1)
    return f" (did you mean '{close[0]}'?)" if close else ""


def _describe(value: Any) -> str:
    if value is _MISSING:
        return "nothing"
    kind = {
        bool: "boolean",
        int: "integer",
        float: "number",
        str: "string",
        list: "array",
        dict: "table",
    }.get(type(value), type(value).__name__)
    text = repr(value)
    return f"{kind} {text if len(text) <= 40 else text[:37] + '...'}"
