"""The planner's tuning, one frozen value shared by the graph, the heuristic and the search."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, slots=True, kw_only=True)
class PlannerParams:
    """Tuning of the search.

    Attributes:
        turn_mult: cost multiplier of a turning primitive.
        reverse_mult: cost multiplier of a reversing one.
        line_weight: weight of the coastal cost (0: off).
        max_expansions: give up after expanding this many states: the search's budget, the
            same on every machine, so a run in the twin and its replay plan alike (some 2 s
            here at ~40 us an expansion; the longest plans of the benchmarks take 250-2000).
        timeout_s: also give up after this long on the planner's clock (asked every 256
            expansions): a wall-clock guard for the robot, whose CPU may be slower than the
            budget assumes; None (the default): no guard, so nothing depends on the machine.
        heuristic_window_m: half size of the obstacle-free heuristic's table; None (the
            default): the whole map, exact everywhere.
        allow_tight_turns: accept primitives the car cannot drive (turning on the spot, say:
            SBPL's sets for a differential drive), to compare with them.
        max_table_bytes: the most the heuristic's one-time tables may take; a lattice whose
            tables would take more (a fine ``.mprim`` file's, say) is refused before anything
            is allocated. The default lattices take some 50 MB (8 headings) and 200 MB (16).
    """

    turn_mult: float = 1.2
    reverse_mult: float = 2.0
    line_weight: float = 0.0
    max_expansions: int = 50_000
    timeout_s: float | None = None
    heuristic_window_m: float | None = None
    allow_tight_turns: bool = False
    max_table_bytes: int = 2**30

    def __post_init__(self) -> None:
        if not (self.turn_mult > 0.0 and self.reverse_mult > 0.0):
            raise ValueError(
                f"turn_mult and reverse_mult must be positive, got {self.turn_mult}, "
                f"{self.reverse_mult}"
            )
        if not (self.line_weight >= 0.0 and (self.timeout_s is None or self.timeout_s >= 0.0)):
            raise ValueError(
                f"line_weight and timeout_s must be non-negative, got {self.line_weight}, "
                f"{self.timeout_s}"
            )
        if isinstance(self.max_expansions, bool) or not (
            isinstance(self.max_expansions, int) and self.max_expansions > 0
        ):
            raise ValueError(
                f"max_expansions must be a positive integer, got {self.max_expansions}"
            )
        if not self.max_table_bytes > 0:
            raise ValueError(f"max_table_bytes must be positive, got {self.max_table_bytes}")
        if self.heuristic_window_m is not None and not self.heuristic_window_m > 0.0:
            raise ValueError(f"heuristic_window_m must be positive, got {self.heuristic_window_m}")
