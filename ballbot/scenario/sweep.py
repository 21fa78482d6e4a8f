"""Sweep specs: a base scenario and the distributions its keys are drawn from, run by run.

A spec (TOML, loaded as strictly as a scenario) names a base scenario file, how many runs, a
seed, and ``[[vary]]`` entries. Run *i* is a pure function of (spec, seed, i): its generator is
seeded with ``[seed, i]``, so the same run is drawn on any machine, backend and worker count.
The scenario's own seed is drawn first, then each entry in order. A draw the scenario loader
refuses (a ball in the net, a start on a post, a value out of range) is drawn again; each
redraw is counted with the loader's reason. The format is in docs/sweeps.md.
"""

from __future__ import annotations

import copy
import dataclasses
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ballbot.config import ConfigError, Table, UnknownKey
from ballbot.scenario import placement
from ballbot.scenario.loader import parse_scenario, read_toml_file
from ballbot.scenario.regions import Rect, court_regions, shrunk
from ballbot.scenario.schema import Scenario

REGIONS = court_regions(placement.COURT)
KINDS = ("uniform", "integer", "choice", "point", "pose", "heading", "keep")
MAX_RUNS = 1_000_000
MAX_REDRAWS = 10_000
MAX_INTEGER = 2**53  # the ends of an integer range: whole in a float, and drawable
DECIMALS = 4  # drawn numbers are rounded: 0.1 mm, 1e-4 degree; the files stay readable
_SEGMENT = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)")

Path_ = tuple[str | int, ...]  # a key's path in the scenario's TOML: names and array indices


@dataclass(frozen=True, slots=True, kw_only=True)
class Vary:
    """One ``[[vary]]`` entry: which keys get the value, and what it is drawn from.

    Attributes:
        keys: the dotted keys (``robot.start``, ``balls[0].position``) that all get the value.
        kind: one of KINDS.
        low, high: the range of ``uniform``, ``integer`` and ``heading`` (degrees), and the
            heading of ``pose``.
        values, weights: the options of ``choice`` and their probabilities.
        rect: the rectangle of ``point`` and ``pose`` (court frame, metres).
        p: the probability that ``keep`` keeps the base's value (else the key is removed).
    """

    keys: tuple[str, ...]
    kind: str
    low: float = 0.0
    high: float = 0.0
    values: tuple[Any, ...] = ()
    weights: tuple[float, ...] | None = None
    rect: Rect = (0.0, 0.0, 0.0, 0.0)
    p: float = 0.5

    @property
    def name(self) -> str:
        """What the drawn value is recorded as: the first key."""
        return self.keys[0]

    def draw(self, rng: np.random.Generator) -> Any:
        """One value (TOML-ready: numbers, strings, booleans, arrays of them)."""
        if self.kind in ("uniform", "heading"):
            return round(float(rng.uniform(self.low, self.high)), DECIMALS)
        if self.kind == "integer":
            return int(rng.integers(int(self.low), int(self.high), endpoint=True))
        if self.kind == "choice":
            pick = int(rng.choice(len(self.values), p=self.weights))
            return copy.deepcopy(self.values[pick])
        if self.kind == "keep":
            return bool(rng.random() < self.p)
        x0, x1, y0, y1 = self.rect
        xy = [
            round(float(rng.uniform(x0, x1)), DECIMALS),
            round(float(rng.uniform(y0, y1)), DECIMALS),
        ]
        if self.kind == "pose":
            xy.append(round(float(rng.uniform(self.low, self.high)), DECIMALS))
        return xy


@dataclass(frozen=True, slots=True, kw_only=True)
class SweepSpec:
    """A loaded sweep spec; ``base`` is the base scenario's TOML as parsed (plain data)."""

    name: str
    description: str
    source: str
    base_source: str
    base: dict[str, Any]
    runs: int
    seed: int
    max_redraws: int
    vary: tuple[Vary, ...]

    def with_runs(self, runs: int) -> SweepSpec:
        """The same spec with another run count (run *i* is the same for any count)."""
        return dataclasses.replace(self, runs=runs)


@dataclass(frozen=True, slots=True, kw_only=True)
class DrawnRun:
    """Run ``index`` of a sweep: what was drawn and the scenario it made.

    Attributes:
        seed: the scenario's seed.
        values: each entry's drawn value, by its name.
        redraws: how many draws the loader refused before this one.
        problems: why each was refused (the loader's message), in order.
        data: the scenario's TOML as data, for writing it out.
    """

    index: int
    seed: int
    values: dict[str, Any]
    redraws: int
    problems: tuple[str, ...]
    data: dict[str, Any]
    scenario: Scenario


class Undrawable(ConfigError):
    """No valid scenario within the spec's ``max_redraws``: the distributions cannot work.

    Attributes:
        problems: why each draw was refused (the loader's message), in order.
    """

    def __init__(self, message: str, problems: tuple[str, ...] = ()) -> None:
        super().__init__(message)
        self.problems = problems


def load_sweep_spec(path: Path | str) -> SweepSpec:
    """Load a sweep spec and its base scenario, and draw run 0 to show the spec can work.

    Raises:
        ConfigError: the spec or its base is missing, not TOML or invalid; a varied key the
            scenario format does not have; an empty range; no valid draw in ``max_redraws``.
    """
    path = Path(path)
    top = Table(path, read_toml_file(path, "sweep spec"))
    base_path = path.parent / top.string("base")
    base = _load_base(base_path, top)
    spec = SweepSpec(
        name=top.string("name", path.stem),
        description=top.string("description", "", lines=True),
        source=str(path),
        base_source=str(base_path),
        base=base,
        runs=top.integer("runs", minimum=1, maximum=MAX_RUNS),
        seed=top.integer("seed", 0, minimum=0, maximum=2**32 - 1),
        max_redraws=top.integer("max_redraws", 100, minimum=0, maximum=MAX_REDRAWS),
        vary=top.tables("vary", _vary, max_count=100),
    )
    top.finish()
    if not spec.vary:
        raise top.error("vary", "a sweep varies something: add at least one [[vary]] entry")
    _check_keys(spec, top)
    draw_run(spec, 0)  # refuses a key the format lacks, and distributions that cannot work
    return spec


def _load_base(base_path: Path, top: Table) -> dict[str, Any]:
    base = read_toml_file(base_path, "base scenario")
    if "base" in base and "vary" in base:
        raise ConfigError(f"{base_path}: a sweep spec; a sweep's base is a scenario file")
    parse_scenario(copy.deepcopy(base), source=str(base_path))  # the base must be valid alone
    return base


def _vary(table: Table) -> Vary:
    keys = _keys(table)
    kind = table.string("kind")
    if kind not in KINDS:
        raise table.error("kind", f"unknown kind {kind!r}; expected one of {', '.join(KINDS)}")
    readers = {
        "uniform": _range_vary,
        "integer": _range_vary,
        "heading": _range_vary,
        "choice": _choice_vary,
        "point": _place_vary,
        "pose": _place_vary,
        "keep": _keep_vary,
    }
    return readers[kind](table, keys, kind)


def _keys(table: Table) -> tuple[str, ...]:
    raw = table.raw("key")  # a string or an array of them; missing: said, with a typo's name
    keys = (raw,) if isinstance(raw, str) else tuple(raw) if isinstance(raw, list) else ()
    if not keys or not all(isinstance(k, str) for k in keys):
        raise table.error("key", "give the scenario key to vary: a string, or an array of them")
    for key in keys:
        parse_key(key, table)
    return keys


def _range(table: Table, name: str, default: Any = None) -> tuple[float, float]:
    low, high = table.numbers(name, 2) if default is None else table.numbers(name, 2, default)
    if not low < high:
        raise table.error(
            name, f"empty range [{low:g}, {high:g}]: give [low, high] with low < high"
        )
    return low, high


def _range_vary(table: Table, keys: tuple[str, ...], kind: str) -> Vary:
    low, high = _range(table, "range", [-180.0, 180.0] if kind == "heading" else None)
    if kind == "integer" and not (low.is_integer() and high.is_integer()):
        raise table.error("range", f"an integer range has whole ends, got [{low:g}, {high:g}]")
    if kind == "integer" and max(abs(low), abs(high)) > MAX_INTEGER:
        raise table.error(
            "range", f"an integer range is within [-2^53, 2^53], got [{low:g}, {high:g}]"
        )
    return Vary(keys=keys, kind=kind, low=low, high=high)


def _choice_vary(table: Table, keys: tuple[str, ...], kind: str) -> Vary:
    values = table.raw("values")  # missing: said, with a misspelt key's name
    if not isinstance(values, list) or not values:
        raise table.error("values", "a choice needs a non-empty array of values")
    weights = None
    if table.has("weights"):
        weights = table.numbers("weights", len(values))
        if min(weights) < 0.0 or sum(weights) <= 0.0:
            raise table.error("weights", "weights are non-negative, and not all zero")
        weights = tuple(w / sum(weights) for w in weights)
    return Vary(keys=keys, kind=kind, values=tuple(values), weights=weights)


def _place_vary(table: Table, keys: tuple[str, ...], kind: str) -> Vary:
    if table.has("region") and (table.has("x") or table.has("y")):
        raise table.error("region", "give a region, or x = [min, max] and y = [min, max]")
    if not (table.has("x") or table.has("y")):
        name = table.string("region")  # missing: said, with a misspelt key's name
        if name not in REGIONS:
            raise table.error(
                "region", f"unknown region {name!r}; expected one of {', '.join(REGIONS)}"
            )
        x0, x1, y0, y1 = REGIONS[name]
    else:
        (x0, x1), (y0, y1) = _range(table, "x"), _range(table, "y")
    margin = table.number("margin_m", 0.0, minimum=0.0, maximum=10.0)
    rect = shrunk((x0, x1, y0, y1), margin)
    if rect is None:
        raise table.error("margin_m", f"a margin of {margin:g} m leaves nothing of the region")
    low, high = _range(table, "heading_deg", [-180.0, 180.0]) if kind == "pose" else (0.0, 0.0)
    return Vary(keys=keys, kind=kind, rect=rect, low=low, high=high)


def _keep_vary(table: Table, keys: tuple[str, ...], kind: str) -> Vary:
    return Vary(keys=keys, kind=kind, p=table.number("p", 0.5, minimum=0.0, maximum=1.0))


def parse_key(key: str, table: Table | None = None) -> Path_:
    """``balls[0].position`` -> ``("balls", 0, "position")``; a ConfigError if malformed."""
    path: list[str | int] = []
    for segment in key.split("."):
        match = _SEGMENT.fullmatch(segment)
        if match is None:
            message = f"{key!r} is not a scenario key (like robot.start or balls[0].position)"
            if table is None:
                raise ConfigError(message)
            raise table.error("key", message)
        path.append(match.group(1))
        path += [int(i) for i in re.findall(r"\[(\d+)\]", match.group(2))]
    return tuple(path)


def _check_keys(spec: SweepSpec, top: Table) -> None:
    """Each key's arrays and their items must be in the base; ``keep`` keys must be there.

    A key is varied by one entry only: each entry's draw is recorded by its first key, and two
    entries setting one key would leave only the last one's value, recorded under either name.
    """
    seen: dict[str, int] = {}
    for index, vary in enumerate(spec.vary):
        for key in vary.keys:
            if key in seen:
                raise top.error(
                    f"vary[{index}].key", f"{key!r} is varied twice (vary[{seen[key]}] too)"
                )
            seen[key] = index
            where, problem = _lookup(spec.base, parse_key(key), must_exist=vary.kind == "keep")
            if problem is not None:
                raise top.error(f"vary[{index}].key", f"{key!r}: {problem} in {spec.base_source}")


def _lookup(data: Any, path: Path_, *, must_exist: bool) -> tuple[Any, str | None]:
    """The value at ``path`` (or None where a table's key is missing) and what is wrong."""
    node = data
    for depth, step in enumerate(path):
        at = _said_path(path[: depth + 1])
        if isinstance(step, int):
            if not isinstance(node, list) or step >= len(node):
                count = len(node) if isinstance(node, list) else 0
                return None, f"no {at}: the base has {count} of them"
            node = node[step]
        elif not isinstance(node, dict):
            return None, f"{_said_path(path[:depth])} is not a table"
        elif step not in node:
            if must_exist:
                return None, f"the base has no {at} to keep or drop"
            arrays = [i for i, s in enumerate(path) if isinstance(s, int) and i > depth]
            if arrays:  # set_key makes missing tables, but not the items of an array
                return None, f"no {_said_path(path[: arrays[0] + 1])}: the base has 0 of them"
            return None, None
        else:
            node = node[step]
    return node, None


def _said_path(path: Path_) -> str:
    return "".join(f"[{s}]" if isinstance(s, int) else f".{s}" for s in path).lstrip(".")


def set_key(data: dict[str, Any], path: Path_, value: Any) -> None:
    """Put ``value`` at ``path`` in ``data``, making missing tables on the way."""
    node: Any = data
    for step, following in zip(path[:-1], path[1:], strict=True):
        if isinstance(step, str) and step not in node:
            node[step] = [] if isinstance(following, int) else {}
        node = node[step]
    node[path[-1]] = value


def drop_key(data: dict[str, Any], path: Path_) -> None:
    """Remove the key at ``path`` (a ``keep`` entry's draw said no); gone already: nothing."""
    node: Any = data
    for depth, step in enumerate(path):
        there = step in node if isinstance(node, dict) else step < len(node)
        if not there:
            return  # a table or an item above it was dropped by another entry
        if depth == len(path) - 1:
            del node[step]
            return
        node = node[step]


def run_seed(spec: SweepSpec, index: int) -> np.random.Generator:
    """Run ``index``'s generator: a pure function of the spec's seed and the index."""
    return np.random.default_rng([spec.seed, index])


def draw_run(spec: SweepSpec, index: int) -> DrawnRun:
    """Run ``index`` of ``spec``: its seed, values and scenario; Undrawable if none is valid."""
    rng = run_seed(spec, index)
    seed = int(rng.integers(2**32))
    problems: list[str] = []
    for _ in range(spec.max_redraws + 1):
        values = {vary.name: vary.draw(rng) for vary in spec.vary}
        data = _applied(spec, index, seed, values)
        source = f"{spec.source} run {index}"
        try:
            scenario = parse_scenario(copy.deepcopy(data), source=source)
        except UnknownKey as error:
            _refuse_unknown(spec, error)
            raise
        except ConfigError as error:
            problems.append(str(error).removeprefix(f"{source}: "))
            continue
        return DrawnRun(
            index=index,
            seed=scenario.seed,  # the drawn seed, unless an entry varies the seed itself
            values=values,
            redraws=len(problems),
            problems=tuple(problems),
            data=data,
            scenario=scenario,
        )
    raise Undrawable(
        f"{spec.source}: run {index}: no valid scenario in {spec.max_redraws + 1} draws; the "
        f"last was refused: {problems[-1]}",
        tuple(problems),
    )


def _applied(spec: SweepSpec, index: int, seed: int, values: dict[str, Any]) -> dict[str, Any]:
    data = copy.deepcopy(spec.base)
    data["name"] = f"{spec.name}_{index:05d}"
    data["seed"] = seed
    drops = []
    for vary in spec.vary:
        for key in vary.keys:
            if vary.kind != "keep":
                set_key(data, parse_key(key), copy.deepcopy(values[vary.name]))
            elif not values[vary.name]:
                drops.append(parse_key(key))
    # After every value is set (a dropped table's keys may be drawn too: players and a player's
    # place); the last items of an array first, so that dropping one does not renumber another.
    for path in sorted(drops, reverse=True):
        drop_key(data, path)
    return data


def _refuse_unknown(spec: SweepSpec, error: UnknownKey) -> None:
    """A varied key the scenario format lacks is the spec's error, not a draw to redo."""
    for index, vary in enumerate(spec.vary):
        for key in vary.keys:
            if (
                key == error.key
                or key.startswith(f"{error.key}.")
                or key.startswith(f"{error.key}[")
            ):
                raise ConfigError(
                    f"{spec.source}: key 'vary[{index}].key': {key!r} is not a scenario key: "
                    f"{error}"
                ) from None


def scenario_toml(spec: SweepSpec, run: DrawnRun) -> str:
    """Run ``run`` as a plain scenario file: a comment saying where it came from, then TOML."""
    import tomli_w  # noqa: PLC0415 - only writing scenarios out needs it

    drawn = "\n".join(f"#   {name} = {value!r}" for name, value in run.values.items())
    header = (
        f"# Run {run.index} of the sweep {spec.source} (seed {spec.seed}), base "
        f"{spec.base_source};\n# drawn after {run.redraws} refused draws:\n{drawn}\n\n"
    )
    return header + tomli_w.dumps(run.data)
