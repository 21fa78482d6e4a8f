"""Pairing two free-running cameras' frames by time, and counting what does not pair.

The PS Eyes are not synchronized: each runs at the chosen rate with its own phase, and each
frame is stamped when it arrives (``ballbot.hal.stereo_capture``). ``StereoPairer`` pairs a
left and a right frame whose stamps are within a bound (default: half a frame period, so two
cameras at the same rate always have a partner), in time order. What it cannot pair is counted,
never raised: a frame whose partner never came (``unpaired``), a frame the camera never
delivered (``dropped``: a gap of more than 1.5 periods in its stamps), a camera that has sent
nothing for a while (``stalls``, once per silence). Pairs come out at most at ``output_rate_hz``
(the stack's 15 Hz from cameras at 60); the ones left out are ``skipped``, not lost.

Pure: stamps and images in, pairs and counters out; time is the ``now_s`` it is handed.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import asdict, dataclass, field

import numpy as np

SIDES = ("left", "right")


@dataclass(frozen=True, slots=True, kw_only=True)
class PairingParams:
    """How frames are paired.

    Attributes:
        rate_hz: the cameras' frame rate.
        output_rate_hz: the most pairs a second handed on (None: every pair).
        pair_within_s: the largest difference of two partners' stamps (None: half a period).
        stall_after_s: a camera silent this long is stalled.
        latency_s: arrival minus exposure (the USB transfer): the pair's time is its stamps'
            mean minus this.
    """

    rate_hz: float
    output_rate_hz: float | None = None
    pair_within_s: float | None = None
    stall_after_s: float = 0.5
    latency_s: float = 0.0

    def __post_init__(self) -> None:
        for name in ("rate_hz", "stall_after_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be positive, got {value!r}")
        for name in ("output_rate_hz", "pair_within_s"):
            value = getattr(self, name)
            if value is not None and not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be positive (None: the default), got {value!r}")
        if not (math.isfinite(self.latency_s) and self.latency_s >= 0.0):
            raise ValueError(f"latency_s must be >= 0, got {self.latency_s!r}")

    @property
    def period_s(self) -> float:
        """The cameras' frame period."""
        return 1.0 / self.rate_hz

    @property
    def within_s(self) -> float:
        """The pairing bound in force."""
        return self.pair_within_s if self.pair_within_s is not None else 0.5 * self.period_s


@dataclass(slots=True)
class CaptureStats:
    """Counters of the capture, per camera where it matters."""

    frames: dict[str, int] = field(default_factory=lambda: dict.fromkeys(SIDES, 0))
    dropped: dict[str, int] = field(default_factory=lambda: dict.fromkeys(SIDES, 0))
    unpaired: dict[str, int] = field(default_factory=lambda: dict.fromkeys(SIDES, 0))
    stalls: dict[str, int] = field(default_factory=lambda: dict.fromkeys(SIDES, 0))
    pairs: int = 0
    skipped: int = 0

    def as_dict(self) -> dict[str, object]:
        """Plain data for a report."""
        return asdict(self)

    def flat(self) -> dict[str, int]:
        """``{"left_dropped": 3, ..., "pairs": 90}``: the link statistics' form."""
        counts = {"pairs": self.pairs, "skipped": self.skipped}
        for name in ("frames", "dropped", "unpaired", "stalls"):
            for side in SIDES:
                counts[f"{side}_{name}"] = getattr(self, name)[side]
        return counts


@dataclass(frozen=True, slots=True)
class Pair:
    """Two partner frames and the pair's time (HAL clock)."""

    t_s: float
    left: np.ndarray
    right: np.ndarray


class StereoPairer:
    """Pairs left and right frames by their stamps; counts the rest (``stats``)."""

    def __init__(self, params: PairingParams) -> None:
        self.params = params
        self.stats = CaptureStats()
        self._queues: dict[str, deque[tuple[float, np.ndarray]]] = {s: deque() for s in SIDES}
        self._last_s: dict[str, float | None] = dict.fromkeys(SIDES)
        self._silent_since: dict[str, float | None] = dict.fromkeys(SIDES)
        self._stalled: dict[str, bool] = dict.fromkeys(SIDES, False)
        self._last_out_s = -math.inf

    def stalled(self, side: str) -> bool:
        """Whether ``side`` is silent now (since ``stall_after_s``)."""
        return self._stalled[side]

    def start(self, now_s: float) -> None:
        """The capture started at ``now_s``: a camera silent from here on stalls in time."""
        for side in SIDES:
            if self._last_s[side] is None:
                self._silent_since[side] = now_s

    def add(self, side: str, t_s: float, image: np.ndarray) -> None:
        """A frame from ``side`` stamped ``t_s`` (stamps of one side never decrease)."""
        last = self._last_s[side]
        if last is not None and t_s - last > 1.5 * self.params.period_s:
            self.stats.dropped[side] += round((t_s - last) / self.params.period_s) - 1
        self._last_s[side] = self._silent_since[side] = t_s
        self._stalled[side] = False
        self.stats.frames[side] += 1
        self._queues[side].append((t_s, image))

    def pairs(self, now_s: float) -> list[Pair]:
        """The pairs complete by ``now_s``, oldest first; counts what can no longer pair."""
        out: list[Pair] = []
        left, right = self._queues["left"], self._queues["right"]
        within = self.params.within_s
        while left and right:
            (tl, il), (tr, ir) = left[0], right[0]
            if abs(tl - tr) <= within + 1e-9:
                left.popleft()
                right.popleft()
                self._emit(out, 0.5 * (tl + tr) - self.params.latency_s, il, ir)
            else:
                older = "left" if tl < tr else "right"
                self._queues[older].popleft()
                self.stats.unpaired[older] += 1
        self._expire(now_s)
        return out

    def _emit(self, out: list[Pair], t_s: float, left: np.ndarray, right: np.ndarray) -> None:
        rate = self.params.output_rate_hz
        if rate is not None and t_s - self._last_out_s < 1.0 / rate - 0.25 * self.params.period_s:
            self.stats.skipped += 1
            return
        self._last_out_s = t_s
        self.stats.pairs += 1
        out.append(Pair(t_s, left, right))

    def _expire(self, now_s: float) -> None:
        """Frames whose partner can no longer come are unpaired; silent cameras stall."""
        horizon = now_s - self.params.within_s - self.params.period_s
        for side in SIDES:
            queue = self._queues[side]
            while queue and queue[0][0] < horizon:
                queue.popleft()
                self.stats.unpaired[side] += 1
            since = self._silent_since[side]
            silent = since is not None and now_s - since > self.params.stall_after_s
            if silent and not self._stalled[side]:
                self.stats.stalls[side] += 1
            self._stalled[side] = silent
