"""The stack's frozen values as JSON and back, exactly: what a recording says the run was told.

A recording carries the ``Brief`` the stack was made from, the rig's calibration and the
command limits, so that a replay rebuilds the same stack. They are frozen dataclasses of
numbers, strings, enums, tuples and numpy arrays; ``encode`` writes each as plain JSON data
naming its type (``{"__dataclass__": "ballbot.geometry:Court", "fields": {...}}``), and
``decode`` rebuilds it, running each class's own checks again. Floats survive exactly (JSON
numbers in Python's shortest round-tripping form; NaN and infinities are spelt out). Only
classes defined in ``ballbot`` are rebuilt: a recording names data, never code to run.
"""

from __future__ import annotations

import dataclasses
import enum
import importlib
import math
from typing import Any

import numpy as np

PACKAGE = "ballbot"  # the only package whose classes a recording may name


class ValueCodecError(ValueError):
    """A recorded value that cannot be rebuilt: a foreign class, an unknown form."""


def encode(value: Any) -> Any:
    """``value`` as JSON data (dicts, lists, str, int, float, bool, None).

    Raises:
        TypeError: a value of a kind the codec does not know (a set, an object).
    """
    if value is None or isinstance(value, bool | int | str):
        return value
    if isinstance(value, float):
        return value if math.isfinite(value) else {"__float__": repr(value)}
    if isinstance(value, enum.Enum):
        return {"__enum__": _type_name(type(value)), "value": encode(value.value)}
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        fields = {
            f.name: encode(getattr(value, f.name)) for f in dataclasses.fields(value) if f.init
        }
        return {"__dataclass__": _type_name(type(value)), "fields": fields}
    if isinstance(value, np.ndarray):
        return {
            "__ndarray__": [encode(v) for v in value.ravel().tolist()],
            "dtype": value.dtype.str,
            "shape": list(value.shape),
        }
    if isinstance(value, np.generic):
        return {"__numpy__": value.dtype.str, "value": encode(value.item())}
    if isinstance(value, tuple):
        return {"__tuple__": [encode(v) for v in value]}
    if isinstance(value, list):
        return [encode(v) for v in value]
    if isinstance(value, dict):
        return {"__dict__": [[encode(k), encode(v)] for k, v in value.items()]}
    raise TypeError(f"cannot record a {type(value).__name__}: {value!r}")


def decode(data: Any) -> Any:
    """The value ``encode`` made ``data`` of.

    Raises:
        ValueCodecError: a class outside ``ballbot``, one that is not a dataclass or an enum,
            or a form ``encode`` does not write.
    """
    if data is None or isinstance(data, bool | int | float | str):
        return data
    if isinstance(data, list):
        return [decode(v) for v in data]
    if not isinstance(data, dict):
        raise ValueCodecError(f"not a recorded value: {data!r}")
    if "__dataclass__" in data:
        cls = _resolve(data["__dataclass__"])
        if not dataclasses.is_dataclass(cls):
            raise ValueCodecError(f"{data['__dataclass__']} is not a dataclass")
        return cls(**{name: decode(v) for name, v in data["fields"].items()})
    if "__enum__" in data:
        cls = _resolve(data["__enum__"])
        if not (isinstance(cls, type) and issubclass(cls, enum.Enum)):
            raise ValueCodecError(f"{data['__enum__']} is not an enum")
        return cls(decode(data["value"]))
    return _decode_plain(data)


def _decode_plain(data: dict) -> Any:
    if "__float__" in data:
        return float(data["__float__"])
    if "__tuple__" in data:
        return tuple(decode(v) for v in data["__tuple__"])
    if "__ndarray__" in data:
        values = [decode(v) for v in data["__ndarray__"]]
        return np.array(values, dtype=np.dtype(data["dtype"])).reshape(data["shape"])
    if "__numpy__" in data:
        return np.dtype(data["__numpy__"]).type(decode(data["value"]))
    if "__dict__" in data:
        return {_hashable(decode(k)): decode(v) for k, v in data["__dict__"]}
    raise ValueCodecError(f"not a recorded value: {sorted(data)}")


def _hashable(key: Any) -> Any:
    return tuple(key) if isinstance(key, list) else key


def _type_name(cls: type) -> str:
    return f"{cls.__module__}:{cls.__qualname__}"


def _resolve(name: Any) -> Any:
    """The class ``module:Qualname`` names, if it is ``ballbot``'s."""
    if not isinstance(name, str) or ":" not in name:
        raise ValueCodecError(f"not a class name: {name!r}")
    module_name, qualname = name.split(":", 1)
    if module_name != PACKAGE and not module_name.startswith(PACKAGE + "."):
        raise ValueCodecError(f"a recording may name only {PACKAGE}'s classes, not {name}")
    try:
        target: Any = importlib.import_module(module_name)
        for part in qualname.split("."):
            target = getattr(target, part)
    except (ImportError, AttributeError):
        raise ValueCodecError(f"no class {name} in this version of {PACKAGE}") from None
    return target
