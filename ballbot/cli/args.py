"""Argument types of the ``ballbot`` command: checked as argparse reads them."""

from __future__ import annotations

import argparse
import math
import re
from collections.abc import Callable, Sequence


def numbers(count: int, what: str) -> Callable[[str], tuple[float, ...]]:
    """An argparse type: ``count`` comma-separated finite numbers."""

    def parse(text: str) -> tuple[float, ...]:
        try:
            values = tuple(float(v) for v in text.split(","))
        except ValueError:
            values = ()
        if len(values) != count or not all(math.isfinite(v) for v in values):
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}")
        return values

    return parse


def bounded(low: float, high: float) -> Callable[[str], float]:
    """An argparse type: a number in [low, high] (never NaN or infinite)."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(
                f"expected a number in [{low:g}, {high:g}], got {text!r}"
            )
        return value

    return parse


def whole(low: int, high: int) -> Callable[[str], int]:
    """An argparse type: an integer in [low, high]."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"expected an integer in [{low}, {high}], got {value}")
        return value

    return parse


def seed(text: str) -> int:
    """An argparse type: a seed in [0, 2^32)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {text!r}") from None
    if not 0 <= value < 2**32:
        raise argparse.ArgumentTypeError(f"seed must be in [0, 2^32), got {value}")
    return value


COORDINATE_OPTIONS = ("--start", "--goal", "--ball", "--obstacle")


def glue_negative_values(argv: Sequence[str]) -> list[str]:
    """``--start -3,-2,0`` as ``--start=-3,-2,0`` (argparse takes -3,... for an option)."""
    out: list[str] = []
    for token in argv:
        if out and out[-1] in COORDINATE_OPTIONS and re.match(r"-[\d.]", token):
            out[-1] = f"{out[-1]}={token}"
        else:
            out.append(token)
    return out
